# The simulated knee exoskeleton with a variable-stiffness actuator and the stiffness planner: the
# same as sim-knee.yaml plus stiffness-planner, with the actuator chosen in two places that must
# agree (exo-sim and the planner; the simulator refuses set points for another actuator).
#   exoctl run deploy/sim-knee-vsa.yaml --duration 10
#   exoctl run deploy/sim-knee-vsa.yaml --duration 10 --set exo-sim.actuator=nlvsa \
#       --set stiffness-planner.actuator=nlvsa --set stiffness-planner.mapping=human-stiffness
# Actuators: nlvsa (Chen), rvsa (Zhu), compact-rs (Karavas), maccepa (Vantilt); mappings:
# sti-interval (Karavas), sti-saturating (Zhu eq. 20), human-stiffness (Chen).
name: sim-knee-vsa
description: simulated knee exoskeleton with the RVSA of Zhu et al. and its stiffness planner (eq. 20), fixed admittance
domain: 0
qos_profile: qos.yaml
hosts:
  local:
    address: 127.0.0.1
    interface: lo
services:
  - name: exo-sim
    executable: exo-sim
    host: local
    dds: cyclone
    params:
      mode: realtime            # or lockstep
      speed_kmh: 1.0
      # body_mass_kg: 75, height_m: 1.75 are the default wearer's; subject: s1..s3 brings their
      # own body (set them to override it)
      seed: 1
      actuator: rvsa            # sea (fixed spring), nlvsa, rvsa, compact-rs, maccepa
      command_timeout_ms: 5     # actuator-side watchdog: torque off after 5 ms without a command
      supervisor_timeout_ms: 200
  - name: emg-inference
    executable: emg-inference
    host: local
    dds: cyclone
    params:
      model: gain               # or seed002-4muscle / seed001-6muscle with a subject_file
      chain: chen               # HP 20 Hz, rectify, LP 10 Hz (Chen Sec. V-A)
      # Gain model calibrated against the simulated wearer (sim/model: activation =
      # 0.05 + 0.95 |tau| / 100 Nm, 1 mV RMS at full activation, so the envelope at MVC is
      # sqrt(2/pi) mV and 2 * gain * 0.0095 = 1 gives gain 52.6 Nm per muscle).
      gain_vm: 52.6
      gain_vl: 52.6
      gain_bf: 52.6
      gain_st: 52.6
      mvc_vm: 0.798
      mvc_vl: 0.798
      mvc_bf: 0.798
      mvc_st: 0.798
  - name: stiffness-planner
    executable: stiffness-planner
    host: local
    dds: cyclone
    params:
      actuator: rvsa            # as exo-sim's
      mapping: sti-saturating   # Zhu eq. 20: STI onto 60..150 N m/rad
      # Zhu's STI_max "from repeated walking": this gain model's STI walking at 1 km/h is
      # 10..23 N m (1st..99th percentile of human/estimate.stiffness_index in a 6 s recording).
      saturating_sti_max_nm: 24
  - name: controller
    executable: controller
    host: local
    dds: cyclone
    restart: on-failure
    restart_delay_s: 2
    params:
      mode: admittance
      mass: 10                  # M_d, C_d, K_d: Chen Sec. VI
      damping: 35
      stiffness: 60
      reference_form: offset    # Chen eq. 21 read literally: q~ = q_d - q_a
  - name: safety-supervisor
    executable: safety-supervisor
    host: local
    dds: cyclone
    params:
      policy: safety-policy.yaml
      planner: stiffness-planner  # watch its set points too
