# Zhu et al.'s (seed 002) voluntary assistance: the exoskeleton adds w times the estimated human
# torque, through a PID on the actuator's elastic torque.
#   exoctl run deploy/sim-knee-voluntary.yaml --duration 10
#   exoctl set controller w 0.3            (while it runs: Zhu tested w = 0, 0.1, 0.2, 0.3)
name: sim-knee-voluntary
description: "simulated wearer walking at 1 km/h, voluntary assistance (Zhu eq. 18-19: T_ref = w tau_joint)"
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
  - name: controller
    executable: controller
    host: local
    dds: cyclone
    restart: on-failure
    restart_delay_s: 2
    params:
      mode: voluntary
      w: 0.1                    # assistance ratio (Zhu Sec. IV-B: 0, 0.1, 0.2, 0.3)
  - name: safety-supervisor
    executable: safety-supervisor
    host: local
    dds: cyclone
    params:
      policy: safety-policy.yaml
