# QoS profile of the stack: every topic, its message type and its QoS class, declared once.
# Services look topics up here by name; nothing else sets QoS.
#
# Classes (DESIGN.md, "QoS contract"):
#  - stream_1khz: the 1 kHz chain. Best effort keep-last-1: a late sample is worth nothing.
#    deadline_ms 2: with a 1 ms deadline on a 1 ms stream this non-real-time VM reports tens of
#    false misses in seconds (DDS-FACTS: 24-71 in 4 s at 1 ms, 4 at 2 ms); the supervisor's
#    escalation policy, not this number, decides when silence becomes a stop. Fast DDS readers
#    get the runtime's watchdog instead of a native deadline below 10 ms. In a lock-step run
#    (exoctl passes --lockstep to every service) the streams carry no deadline: the plant waits
#    for every process, so a period of the wall clock means nothing there.
#    lease_ms 100: a killed writer is declared not alive within 100 ms.
#  - safety: reliable, transient local so a late joiner gets the current state and recent events.
#  - operator: reliable, volatile: a command is meant for whoever listens now.
#  - status: one heartbeat per service (keyed by name), transient local.
classes:
  stream_1khz:
    reliability: best_effort
    history: 1
    durability: volatile
    deadline_ms: 2
    liveliness: automatic
    lease_ms: 100
    period_ms: 1
  safety_state:
    reliability: reliable
    history: 1
    durability: transient_local
    deadline_ms: 50
    liveliness: automatic
    lease_ms: 200
  safety_events:
    reliability: reliable
    history: 64
    durability: transient_local
    liveliness: automatic
  operator:
    reliability: reliable
    history: 16
    durability: volatile
    liveliness: automatic
  status:
    reliability: reliable
    history: 1
    durability: transient_local
    liveliness: automatic

topics:
  emg/raw:                {type: exo::EmgFrame,          class: stream_1khz}
  exo/joint_state:        {type: exo::JointState,        class: stream_1khz}
  human/estimate:         {type: exo::HumanEstimate,     class: stream_1khz}
  exo/stiffness_setpoint: {type: exo::StiffnessSetpoint, class: stream_1khz}
  exo/actuator_command:   {type: exo::ActuatorCommand,   class: stream_1khz}
  safety/state:           {type: exo::SafetyState,       class: safety_state}
  safety/events:          {type: exo::SafetyEvent,       class: safety_events}
  operator/command:       {type: exo::OperatorCommand,   class: operator}
  operator/reply:         {type: exo::CommandReply,      class: operator}
  service/status:         {type: exo::ServiceStatus,     class: status}
