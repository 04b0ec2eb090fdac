# The whole stack on one host, mixing vendors: emg-inference and the supervisor on Fast DDS.
#   exoctl run deploy/sim-knee-mixed.yaml --duration 10 --report report.json
name: sim-knee-mixed
description: as sim-knee, with emg-inference and safety-supervisor on Fast DDS and the rest on Cyclone DDS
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
      command_timeout_ms: 5     # actuator-side watchdog: torque off after 5 ms without a command
      supervisor_timeout_ms: 200
  - name: emg-inference
    executable: emg-inference
    host: local
    dds: fastdds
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
    dds: fastdds
    params:
      policy: safety-policy.yaml
