// The message types of idl/exo.idl (idlc's C structs) bound to their type descriptors.
#pragma once

#include <type_traits>

#include "exo.h"
#include "exo/runtime/dds.hpp"

namespace exo::rt {

#define EXO_MESSAGE_TYPE(T)                                                            \
  static_assert(std::is_trivially_copyable_v<exo_##T>, "messages must be fixed-size"); \
  template <>                                                                          \
  struct MessageType<exo_##T> {                                                        \
    static const dds_topic_descriptor_t& descriptor() { return exo_##T##_desc; }       \
  };

EXO_MESSAGE_TYPE(EmgFrame)
EXO_MESSAGE_TYPE(JointState)
EXO_MESSAGE_TYPE(HumanEstimate)
EXO_MESSAGE_TYPE(StiffnessSetpoint)
EXO_MESSAGE_TYPE(ActuatorCommand)
EXO_MESSAGE_TYPE(SafetyState)
EXO_MESSAGE_TYPE(SafetyEvent)
EXO_MESSAGE_TYPE(OperatorCommand)
EXO_MESSAGE_TYPE(CommandReply)
EXO_MESSAGE_TYPE(ServiceStatus)

#undef EXO_MESSAGE_TYPE

// Topic names, as declared in deploy/qos.yaml.
namespace topics {
inline constexpr const char* kEmgRaw = "emg/raw";
inline constexpr const char* kJointState = "exo/joint_state";
inline constexpr const char* kHumanEstimate = "human/estimate";
inline constexpr const char* kStiffnessSetpoint = "exo/stiffness_setpoint";
inline constexpr const char* kActuatorCommand = "exo/actuator_command";
inline constexpr const char* kSafetyState = "safety/state";
inline constexpr const char* kSafetyEvents = "safety/events";
inline constexpr const char* kOperatorCommand = "operator/command";
inline constexpr const char* kOperatorReply = "operator/reply";
inline constexpr const char* kServiceStatus = "service/status";
}  // namespace topics

// Copies a string into a bounded IDL string (char[N]), always terminated.
template <size_t N>
void set_string(char (&dst)[N], std::string_view src) noexcept {
  const size_t n = src.size() < N - 1 ? src.size() : N - 1;
  for (size_t i = 0; i < n; ++i) dst[i] = src[i];
  dst[n] = '\0';
}

}  // namespace exo::rt
