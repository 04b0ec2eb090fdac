# Karavas et al.'s (seed 001) tele-impedance: the equilibrium follows the estimated human torque
# through the dead-band integrator (eq. 14, a = 1 N m, k_f = 0.04), the impedance stiffness is the
# planner's STI mapping onto 0..200 N m/rad (its request, rendered by the torque loop; the
# CompAct-RS's own spring follows the same reference within its 200..800 N m/rad).
#   exoctl run deploy/sim-knee-tele-impedance.yaml --duration 10
name: sim-knee-tele-impedance
description: "simulated wearer with the CompAct-RS, tele-impedance (Karavas eq. 14, stiffness from the planner's STI mapping)"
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
      actuator: compact-rs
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
      actuator: compact-rs      # Karavas's actuator, as exo-sim's
      mapping: sti-interval     # Karavas Sec. V-B: STI onto the task's 0..200 N m/rad
      interval_sti_min_nm: 10   # this gain model's STI walking at 1 km/h (see sim-knee-vsa.yaml)
      interval_sti_max_nm: 24
      interval_k_min_nm_per_rad: 0
      interval_k_max_nm_per_rad: 200
  - name: controller
    executable: controller
    host: local
    dds: cyclone
    restart: on-failure
    restart_delay_s: 2
    params:
      mode: tele-impedance
      k_f: 0.04                 # Karavas Sec. V-B
      dead_band_nm: 1.0
  - name: safety-supervisor
    executable: safety-supervisor
    host: local
    dds: cyclone
    params:
      policy: safety-policy.yaml
      planner: stiffness-planner
