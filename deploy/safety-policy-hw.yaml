# Safety supervisor policy for the stack on the hardware (deploy/hw-knee.yaml): safety-policy.yaml
# with exo-gateway in place of exo-sim (producer of exo/joint_state and emg/raw, watched service);
# every limit is the same. Keep the two in step (diff them: only those three names differ).
# (Read by exo::safety::Policy::load_yaml.)
#
# Levels: ok -> warning -> controlled-stop -> e-stop. An e-stop is latched until an operator resets
# it with a name and a reason, and the reset is refused while any stop or e-stop cause persists.
# Every transition is an event on safety/events with cause, source (the producer, service or
# operator responsible) and time.
#
# The file is strict: every key below is required (except the per-stream and per-service
# overrides), unknown keys are errors, durations are in milliseconds. A value exactly at a limit
# is inside it; time thresholds fire when reached.
version: 1

supervisor:
  # A controlled stop (the controller ramps assistance to zero, the wearer is held, not dropped)
  # is latched like an e-stop: an exoskeleton that stopped must not start assisting again by
  # itself with a person in it. false = it clears after its cause has been gone for the hold.
  controlled_stop_requires_reset: true
  # Only used when controlled_stop_requires_reset is false.
  controlled_stop_clear_hold_ms: 500
  # A warning clears by itself once its cause has been gone this long: a value hovering around
  # a limit gives one warning, not an event a millisecond.
  warning_clear_hold_ms: 100

# The 1 kHz streams (QoS: best effort, keep last 1, deadline 1 ms, automatic liveliness).
# Each stream below may override any of these.
stream_defaults:
  # Expected sample period: one sensor set per millisecond.
  period_ms: 1
  # A single 1 ms miss is a scheduling stall on a non-RT kernel: counted, not escalated.
  # Three in a row (3 ms without data) is a real hiccup worth a warning, still no stop.
  consecutive_misses_warning: 3
  # 20 ms without data = 20 lost control cycles: the loop runs open, stop assisting in a
  # controlled way. Below a human's ~100 ms reaction and well inside the knee's dynamics
  # (at the 6 rad/s warning speed the knee moves ~7 deg in 20 ms).
  silence_controlled_stop_ms: 20
  # 50 ms without data: the controlled stop cannot be trusted to work (its input is gone),
  # cut torque. The actuator's own watchdog is the second, independent layer.
  silence_estop_ms: 50
  # A DDS deadline fires only after a first sample, so a writer that never starts is caught
  # here: no first sample within 5 s of the supervisor's start -> e-stop "never started".
  # 5 s covers process start, DDS discovery and model loading on the inference service.
  startup_timeout_ms: 5000
  # Liveliness lost (the writer is gone) is always an e-stop naming the producer.

streams:
  - topic: exo/joint_state
    producer: exo-gateway
  - topic: emg/raw
    producer: exo-gateway
  - topic: human/estimate
    producer: emg-inference
  - topic: exo/actuator_command
    producer: controller

# Heartbeats (status topics, 10 Hz). Each service below may override these.
service_defaults:
  # 500 ms = 5 missed heartbeats at 10 Hz: one or two late heartbeats on a loaded host are
  # normal, five are a dead or hung process -> e-stop "service <name> lost".
  # A heartbeat reporting the lifecycle error state -> controlled stop.
  heartbeat_timeout_ms: 500
  # No first heartbeat within 5 s of the supervisor's start -> e-stop "never started".
  startup_timeout_ms: 5000

services:
  - name: exo-gateway
  - name: emg-inference
  - name: controller

joint_state:
  topic: exo/joint_state
  # Knee range of motion 0 (extension) to 120 deg (flexion), with mechanical stops
  # (Chen et al., seed 000). Within 2 deg of a stop: warning (the controller should be
  # steering away).
  knee_soft_min_deg: 2
  knee_soft_max_deg: 118
  # More than 3 deg beyond the range of motion is past the mechanical stop plus encoder and
  # link compliance: the joint or its sensor is wrong -> e-stop.
  knee_hard_min_deg: -3
  knee_hard_max_deg: 123
  # |knee velocity|: 6 rad/s is fast for assisted sit-to-stand and slow walking -> warning;
  # 10 rad/s is beyond voluntary knee motion with an exoskeleton -> e-stop (runaway).
  knee_velocity_warning_rad_s: 6
  knee_velocity_estop_rad_s: 10
  # |spring (elastic) torque|: the SEA's maximum elastic torque is 80 Nm (Karavas et al.,
  # seed 001, Table I). Warning at 70 (12 % headroom), controlled stop at the rated 80, and
  # e-stop at 88 (10 % beyond the rating: spring over-deflected or torque sensing wrong).
  spring_torque_warning_nm: 70
  spring_torque_controlled_stop_nm: 80
  spring_torque_estop_nm: 88
  # Any non-finite field (NaN, inf) -> e-stop naming the topic and field.

estimate:
  topic: human/estimate
  # HumanEstimate.validity has a bit a problem (0 = valid): 1 non-finite, 2 saturation,
  # 4 electrode off, 8 not calibrated, 16 out of range. Any bit of this mask set = invalid;
  # all bits, so a problem bit added to the IDL later counts too.
  invalid_flags_mask: 0xffffffff
  # Invalid at once -> warning (the controller drops EMG-driven assistance by itself).
  # Invalid for 100 ms -> controlled stop: a motion artefact or a saturated burst lasts tens of
  # ms; 100 ms is a whole period of the EMG envelope's 10 Hz low-pass: the estimate is gone.
  invalid_controlled_stop_ms: 100

command:
  topic: exo/actuator_command
  # |torque reference| above the actuator's 80 Nm elastic limit, or non-finite -> e-stop: the
  # controller is broken, not the wearer.
  torque_ref_limit_nm: 80
  # While latched in e-stop, refuse a reset as long as the controller still commands motor on
  # (the reset would re-energise the motor at once with whatever the controller holds).
  refuse_reset_while_motor_on: true
