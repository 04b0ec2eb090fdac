#include "exo/runtime/qos_profile.hpp"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace exo::rt {
namespace {

std::string where(const std::string& origin, const YAML::Node& n) {
  return origin + ":" + std::to_string(n.Mark().line + 1) + ": ";
}

void check_keys(const YAML::Node& map, const std::set<std::string>& allowed,
                const std::string& origin, const std::string& context,
                std::vector<std::string>& errors) {
  for (const auto& kv : map) {
    const auto key = kv.first.as<std::string>();
    if (!allowed.count(key))
      errors.push_back(where(origin, kv.first) + "unknown key '" + key + "' in " + context);
  }
}

template <class T>
bool get(const YAML::Node& map, const char* key, T& out, const std::string& origin,
         const std::string& context, std::vector<std::string>& errors, bool required) {
  const YAML::Node n = map[key];
  if (!n) {
    if (required) errors.push_back(where(origin, map) + context + ": missing '" + key + "'");
    return false;
  }
  try {
    out = n.as<T>();
    return true;
  } catch (const YAML::Exception&) {
    errors.push_back(where(origin, n) + context + "." + key + ": not a valid value");
    return false;
  }
}

}  // namespace

std::optional<QosProfile> QosProfile::load(const std::string& path,
                                           std::vector<std::string>& errors) {
  std::ifstream in(path);
  if (!in) {
    errors.push_back(path + ": cannot open the QoS profile");
    return std::nullopt;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path, errors);
}

std::optional<QosProfile> QosProfile::parse(const std::string& text, const std::string& origin,
                                            std::vector<std::string>& errors) {
  const size_t before = errors.size();
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    errors.push_back(origin + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
    return std::nullopt;
  }
  if (!root.IsMap()) {
    errors.push_back(origin + ": a QoS profile is a map with 'classes' and 'topics'");
    return std::nullopt;
  }
  check_keys(root, {"classes", "topics"}, origin, "the profile", errors);
  std::map<std::string, TopicQos> classes;
  const YAML::Node cls = root["classes"];
  if (!cls || !cls.IsMap()) errors.push_back(origin + ": missing map 'classes'");
  else
    for (const auto& kv : cls) {
      const auto name = kv.first.as<std::string>();
      const YAML::Node c = kv.second;
      const std::string ctx = "class " + name;
      if (!c.IsMap()) {
        errors.push_back(where(origin, c) + ctx + " is not a map");
        continue;
      }
      check_keys(c, {"reliability", "history", "durability", "deadline_ms", "liveliness",
                     "lease_ms", "period_ms"},
                 origin, ctx, errors);
      TopicQos q;
      std::string s;
      if (get(c, "reliability", s, origin, ctx, errors, true)) {
        if (s == "reliable") q.reliable = true;
        else if (s != "best_effort")
          errors.push_back(where(origin, c["reliability"]) + ctx +
                           ".reliability: expected reliable or best_effort, got '" + s + "'");
      }
      int depth = 1;
      if (get(c, "history", depth, origin, ctx, errors, true)) {
        if (depth < 1 || depth > 10000)
          errors.push_back(where(origin, c["history"]) + ctx + ".history: expected 1..10000");
        q.history_depth = depth;
      }
      if (get(c, "durability", s, origin, ctx, errors, true)) {
        if (s == "transient_local") q.transient_local = true;
        else if (s != "volatile")
          errors.push_back(where(origin, c["durability"]) + ctx +
                           ".durability: expected volatile or transient_local, got '" + s + "'");
      }
      double ms = 0;
      if (get(c, "deadline_ms", ms, origin, ctx, errors, false)) {
        if (!(ms > 0 && ms < 1e6))
          errors.push_back(where(origin, c["deadline_ms"]) + ctx + ".deadline_ms: expected > 0");
        q.deadline_ns = static_cast<int64_t>(ms * 1e6);
      }
      if (get(c, "liveliness", s, origin, ctx, errors, false)) {
        if (s == "manual_by_topic") q.liveliness_manual_by_topic = true;
        else if (s != "automatic")
          errors.push_back(where(origin, c["liveliness"]) + ctx +
                           ".liveliness: expected automatic or manual_by_topic");
      }
      if (get(c, "lease_ms", ms, origin, ctx, errors, false)) {
        if (!(ms > 0)) errors.push_back(where(origin, c["lease_ms"]) + ctx + ".lease_ms: expected > 0");
        q.liveliness_lease_ns = static_cast<int64_t>(ms * 1e6);
      }
      if (get(c, "period_ms", ms, origin, ctx, errors, false)) {
        if (!(ms > 0)) errors.push_back(where(origin, c["period_ms"]) + ctx + ".period_ms: expected > 0");
        q.period_ns = static_cast<int64_t>(ms * 1e6);
        q.cycle_monitor = true;
      }
      if (q.transient_local && !q.reliable)
        errors.push_back(where(origin, c) + ctx + ": transient_local needs reliable");
      classes[name] = q;
    }
  QosProfile profile;
  profile.source_ = origin;
  const YAML::Node tops = root["topics"];
  if (!tops || !tops.IsMap()) errors.push_back(origin + ": missing map 'topics'");
  else
    for (const auto& kv : tops) {
      TopicProfile t;
      t.name = kv.first.as<std::string>();
      const std::string ctx = "topic " + t.name;
      const YAML::Node n = kv.second;
      if (!n.IsMap()) {
        errors.push_back(where(origin, n) + ctx + " is not a map");
        continue;
      }
      check_keys(n, {"type", "class"}, origin, ctx, errors);
      get(n, "type", t.type_name, origin, ctx, errors, true);
      if (get(n, "class", t.qos_class, origin, ctx, errors, true)) {
        auto it = classes.find(t.qos_class);
        if (it == classes.end())
          errors.push_back(where(origin, n["class"]) + ctx + ": unknown class '" + t.qos_class + "'");
        else
          t.qos = it->second;
      }
      profile.topics_[t.name] = t;
    }
  if (errors.size() != before) return std::nullopt;
  return profile;
}

const TopicProfile& QosProfile::topic(const std::string& name) const {
  auto it = topics_.find(name);
  if (it == topics_.end())
    throw std::runtime_error(source_ + ": topic '" + name + "' is not declared in the QoS profile");
  return it->second;
}

void QosProfile::remove_stream_deadlines() {
  for (auto& [name, tp] : topics_)
    if (tp.qos.period_ns > 0) tp.qos.deadline_ns = 0;
}

}  // namespace exo::rt
