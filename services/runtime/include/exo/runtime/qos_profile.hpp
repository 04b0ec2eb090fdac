// The QoS profile (deploy/qos.yaml): every topic, its message type and its QoS, declared once.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "exo/runtime/dds.hpp"

namespace exo::rt {

struct TopicProfile {
  std::string name;
  std::string type_name;  // e.g. exo::JointState
  std::string qos_class;
  TopicQos qos;
};

class QosProfile {
 public:
  // Parses the profile; on failure returns nullopt and appends "file:line: what" messages.
  static std::optional<QosProfile> load(const std::string& path, std::vector<std::string>& errors);
  static std::optional<QosProfile> parse(const std::string& text, const std::string& origin,
                                         std::vector<std::string>& errors);
  // The topic's profile; throws std::runtime_error naming the topic if it is not declared.
  const TopicProfile& topic(const std::string& name) const;
  const std::map<std::string, TopicProfile>& topics() const { return topics_; }
  const std::string& source() const { return source_; }
  // For a lock-step run: the periodic topics (the 1 kHz streams) without their deadline. In
  // lock-step a period of the wall clock means nothing, and the deadline's timer costs every
  // reader and writer a wake-up every period.
  void remove_stream_deadlines();

 private:
  std::map<std::string, TopicProfile> topics_;
  std::string source_;
};

}  // namespace exo::rt
