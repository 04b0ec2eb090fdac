// The QoS profile: deploy/qos.yaml parses into the documented QoS, and every malformed profile is
// refused with "file:line: what".
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "exo/runtime/qos_profile.hpp"

#ifndef EXO_QOS_PROFILE_FILE
#error "EXO_QOS_PROFILE_FILE must name deploy/qos.yaml"
#endif

namespace exo::rt {
namespace {

std::string joined(const std::vector<std::string>& errors) {
  std::string s;
  for (const auto& e : errors) s += e + "\n";
  return s;
}

// A small valid profile; the malformed cases below each break one thing of it.
const std::string kValid = R"(classes:
  fast:
    reliability: best_effort
    history: 1
    durability: volatile
    deadline_ms: 2
    period_ms: 1
  state:
    reliability: reliable
    history: 4
    durability: transient_local
topics:
  a/stream: {type: exo::JointState, class: fast}
  a/state: {type: exo::SafetyState, class: state}
)";

TEST(qos_profile, SmallValidProfileParses) {
  std::vector<std::string> errors;
  auto p = QosProfile::parse(kValid, "test.yaml", errors);
  ASSERT_TRUE(p.has_value()) << joined(errors);
  EXPECT_TRUE(errors.empty());
  EXPECT_EQ(p->topics().size(), 2u);
  EXPECT_EQ(p->source(), "test.yaml");
  EXPECT_EQ(p->topic("a/state").qos.history_depth, 4);
}

TEST(qos_profile, DeployedProfileParsesWithAllTenTopics) {
  std::vector<std::string> errors;
  auto p = QosProfile::load(EXO_QOS_PROFILE_FILE, errors);
  ASSERT_TRUE(p.has_value()) << joined(errors);
  EXPECT_TRUE(errors.empty()) << joined(errors);
  EXPECT_EQ(p->source(), EXO_QOS_PROFILE_FILE);
  for (const char* t : {"emg/raw", "exo/joint_state", "human/estimate", "exo/stiffness_setpoint",
                        "exo/actuator_command", "safety/state", "safety/events",
                        "operator/command", "operator/reply", "service/status"})
    EXPECT_EQ(p->topics().count(t), 1u) << t;
  EXPECT_EQ(p->topics().size(), 10u);
}

TEST(qos_profile, DeployedJointStateIsBestEffortDepth1VolatileWithDeadlineLeaseAndCycleMonitor) {
  std::vector<std::string> errors;
  auto p = QosProfile::load(EXO_QOS_PROFILE_FILE, errors);
  ASSERT_TRUE(p.has_value()) << joined(errors);
  const TopicProfile& t = p->topic("exo/joint_state");
  EXPECT_EQ(t.name, "exo/joint_state");
  EXPECT_EQ(t.type_name, "exo::JointState");
  EXPECT_EQ(t.qos_class, "stream_1khz");
  EXPECT_FALSE(t.qos.reliable);
  EXPECT_EQ(t.qos.history_depth, 1);
  EXPECT_FALSE(t.qos.transient_local);
  EXPECT_EQ(t.qos.deadline_ns, 2'000'000);
  EXPECT_EQ(t.qos.liveliness_lease_ns, 100'000'000);
  EXPECT_FALSE(t.qos.liveliness_manual_by_topic);
  EXPECT_TRUE(t.qos.cycle_monitor);
  EXPECT_EQ(t.qos.period_ns, 1'000'000);
}

TEST(qos_profile, DeployedSafetyStateIsReliableTransientLocal) {
  std::vector<std::string> errors;
  auto p = QosProfile::load(EXO_QOS_PROFILE_FILE, errors);
  ASSERT_TRUE(p.has_value()) << joined(errors);
  const TopicProfile& t = p->topic("safety/state");
  EXPECT_EQ(t.type_name, "exo::SafetyState");
  EXPECT_TRUE(t.qos.reliable);
  EXPECT_TRUE(t.qos.transient_local);
  EXPECT_EQ(t.qos.history_depth, 1);
  EXPECT_EQ(t.qos.deadline_ns, 50'000'000);
  EXPECT_EQ(t.qos.liveliness_lease_ns, 200'000'000);
  EXPECT_FALSE(t.qos.cycle_monitor);  // not a 1 kHz stream
  EXPECT_EQ(t.qos.period_ns, 0);
}

// Lock-step (--lockstep): the five 1 kHz streams lose their deadline and nothing else; the
// safety state, published on the supervisor's wall-clock tick, keeps its 50 ms.
TEST(qos_profile, LockstepRemovesTheDeadlineOfThePeriodicStreamsOnly) {
  std::vector<std::string> errors;
  auto p = QosProfile::load(EXO_QOS_PROFILE_FILE, errors);
  ASSERT_TRUE(p.has_value()) << joined(errors);
  const QosProfile before = *p;
  p->remove_stream_deadlines();
  int streams = 0;
  for (const auto& [name, t] : p->topics()) {
    const TopicQos& was = before.topic(name).qos;
    if (was.period_ns > 0) {
      ++streams;
      EXPECT_GT(was.deadline_ns, 0) << name;
      EXPECT_EQ(t.qos.deadline_ns, 0) << name;
    } else {
      EXPECT_EQ(t.qos.deadline_ns, was.deadline_ns) << name;
    }
    EXPECT_EQ(t.qos.reliable, was.reliable) << name;
    EXPECT_EQ(t.qos.history_depth, was.history_depth) << name;
    EXPECT_EQ(t.qos.liveliness_lease_ns, was.liveliness_lease_ns) << name;
    EXPECT_EQ(t.qos.period_ns, was.period_ns) << name;
    EXPECT_EQ(t.qos.cycle_monitor, was.cycle_monitor) << name;
  }
  EXPECT_EQ(streams, 5);
  EXPECT_EQ(p->topic("safety/state").qos.deadline_ns, 50'000'000);
}

TEST(qos_profile, MissingFileIsReportedWithItsPath) {
  std::vector<std::string> errors;
  EXPECT_FALSE(QosProfile::load("/nonexistent/qos.yaml", errors).has_value());
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("/nonexistent/qos.yaml"), std::string::npos) << errors[0];
}

TEST(qos_profile, UnknownKeyReportsFileLineAndKey) {
  std::string text = kValid;
  // A misspelt key on line 6, after "    durability: volatile" (line 5).
  const std::string anchor = "    durability: volatile\n";
  text.insert(text.find(anchor) + anchor.size(), "    dedline_ms: 2\n");
  std::vector<std::string> errors;
  EXPECT_FALSE(QosProfile::parse(text, "dir/profile.yaml", errors).has_value());
  ASSERT_EQ(errors.size(), 1u) << joined(errors);
  EXPECT_EQ(errors[0].rfind("dir/profile.yaml:6: ", 0), 0u) << errors[0];
  EXPECT_NE(errors[0].find("'dedline_ms'"), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("class fast"), std::string::npos) << errors[0];
}

TEST(qos_profile, UnknownTopLevelKeyIsRefused) {
  std::vector<std::string> errors;
  EXPECT_FALSE(QosProfile::parse(kValid + "extras: 1\n", "p.yaml", errors).has_value());
  ASSERT_EQ(errors.size(), 1u) << joined(errors);
  EXPECT_NE(errors[0].find("p.yaml:15: "), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("'extras'"), std::string::npos) << errors[0];
}

TEST(qos_profile, TransientLocalBestEffortClassIsRefused) {
  const std::string text = R"(classes:
  broken:
    reliability: best_effort
    history: 1
    durability: transient_local
topics:
  a/x: {type: exo::JointState, class: broken}
)";
  std::vector<std::string> errors;
  EXPECT_FALSE(QosProfile::parse(text, "p.yaml", errors).has_value());
  ASSERT_EQ(errors.size(), 1u) << joined(errors);
  EXPECT_NE(errors[0].find("p.yaml:3: "), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("class broken"), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("transient_local needs reliable"), std::string::npos) << errors[0];
}

TEST(qos_profile, UnknownClassNameInTopicIsRefusedWithTopicAndClass) {
  std::string text = kValid;
  const std::string from = "class: state}";
  text.replace(text.find(from), from.size(), "class: stat}");
  std::vector<std::string> errors;
  EXPECT_FALSE(QosProfile::parse(text, "p.yaml", errors).has_value());
  ASSERT_EQ(errors.size(), 1u) << joined(errors);
  EXPECT_NE(errors[0].find("p.yaml:14: "), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("topic a/state"), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("unknown class 'stat'"), std::string::npos) << errors[0];
}

TEST(qos_profile, MissingTopicsIsRefused) {
  const std::string text = kValid.substr(0, kValid.find("topics:"));
  std::vector<std::string> errors;
  EXPECT_FALSE(QosProfile::parse(text, "p.yaml", errors).has_value());
  ASSERT_EQ(errors.size(), 1u) << joined(errors);
  EXPECT_NE(errors[0].find("p.yaml"), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("missing map 'topics'"), std::string::npos) << errors[0];
}

TEST(qos_profile, BadEnumValuesAreRefusedWithTheValue) {
  std::string text = kValid;
  const std::string from = "reliability: reliable";
  text.replace(text.find(from), from.size(), "reliability: sometimes");
  std::vector<std::string> errors;
  EXPECT_FALSE(QosProfile::parse(text, "p.yaml", errors).has_value());
  ASSERT_FALSE(errors.empty());
  EXPECT_NE(joined(errors).find("p.yaml:9: "), std::string::npos) << joined(errors);
  EXPECT_NE(joined(errors).find("'sometimes'"), std::string::npos) << joined(errors);
}

TEST(qos_profile, YamlSyntaxErrorReportsFileAndLine) {
  std::vector<std::string> errors;
  EXPECT_FALSE(QosProfile::parse("classes:\n  a: [1, 2\ntopics: {}\n", "p.yaml", errors).has_value());
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].rfind("p.yaml:", 0), 0u) << errors[0];
}

TEST(qos_profile, UndeclaredTopicThrowsNamingTheTopic) {
  std::vector<std::string> errors;
  auto p = QosProfile::parse(kValid, "p.yaml", errors);
  ASSERT_TRUE(p.has_value()) << joined(errors);
  try {
    (void)p->topic("nope");
    FAIL() << "topic(\"nope\") did not throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'nope'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace exo::rt
