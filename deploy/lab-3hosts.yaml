# Three machines of a lab, one share of the stack each; start each share on its machine:
#   exoctl run deploy/lab-3hosts.yaml --host emg-pc       (on the EMG PC)
#   exoctl run deploy/lab-3hosts.yaml --host operator     (on the operator's laptop)
#   exoctl run deploy/lab-3hosts.yaml --host exo          (on the exoskeleton; its loop starts
#                                                          once every other service is active)
# The addresses are those of tests/integration/netns.py's namespaces; set your machines' own.
# The whole stack on one host with the default vendor (Cyclone DDS), on the simulated exoskeleton.
#   exoctl run deploy/sim-knee.yaml --duration 10 --report report.json
name: lab-3hosts
description: the sim-knee stack over three lab machines (device; EMG PC; controller and safety)
domain: 0
qos_profile: qos.yaml
# unicast: every host's address is a discovery peer (networks without multicast); multicast:
# the other hosts are found by multicast alone. `exoctl config deploy/lab-3hosts.yaml --host emg-pc` prints what each
# service's DDS vendor gets.
discovery: unicast
hosts:
  exo:                          # the exoskeleton's embedded computer (here: the simulator)
    address: 10.77.0.1
    interface: exo0
  emg-pc:                       # the EMG amplifier's PC
    address: 10.77.0.2
    interface: exo0
  operator:                     # the operator's laptop: control and safety
    address: 10.77.0.3
    interface: exo0
services:
  - name: exo-sim
    executable: exo-sim
    host: exo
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
    host: emg-pc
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
    host: operator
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
    host: operator
    dds: cyclone
    params:
      policy: safety-policy.yaml
