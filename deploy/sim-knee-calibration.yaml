# A musculoskeletal calibration session on a simulated subject (Karavas Sec. IV-A's protocol on
# Zhu's rig, sim/model/include/exo/sim/scenarios.hpp): two MVCs, then the standing flexion and the
# seated extension tasks, the rig's stiffness stepped 0..200 N m/rad in 40 N m/rad steps, two
# trials each. Lock-step, so it runs as fast as the processes can; the simulator ends the run when
# the protocol is done. The exoskeleton is transparent (torque 0) while the rig loads the knee.
#   exoctl experiment calibration --subject s1 --seed 1 --record s1.h5     (runs this manifest)
#   exoctl calibrate s1.h5 --out s1.yaml                                    (fits the subject file)
name: sim-knee-calibration
description: calibration session of a simulated subject (seed 001 protocol, seed 002 rig), lock-step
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
      mode: lockstep
      subject: s1               # s1, s2, s3: Zhu et al.'s three subjects, with their own muscles
      scenario: calibration
      calibration_cycle_s: 10   # one slow flexion-extension cycle per trial
      seed: 1                   # EMG noise
      command_timeout_ms: 5
      supervisor_timeout_ms: 200
  - name: emg-inference
    executable: emg-inference
    host: local
    dds: cyclone
    params:
      model: gain               # the session's estimate is not used; the recording's EMG is
      chain: chen
      gain_vm: 52.6             # as sim-knee.yaml: a valid estimate keeps the supervisor quiet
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
    params:
      mode: transparent         # the exoskeleton follows; the rig is the load
  - name: safety-supervisor
    executable: safety-supervisor
    host: local
    dds: cyclone
    params:
      policy: safety-policy.yaml
      # In lock-step the supervisor stretches its silence thresholds tenfold by itself (a host
      # stall pauses the plant with the rest): controlled stop after 200 ms, e-stop after 500 ms.
