// The policy file loader (format and reasons: deploy/safety-policy.yaml). Strict: unknown keys,
// duplicate keys, missing fields, quoted numbers and out-of-range values are errors, each as
// "origin:line:column: field.path: what was expected, got what". Runs once at start-up, so it
// may allocate and uses yaml-cpp's exceptions internally; it never lets one out.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "exo/safety/supervisor.hpp"

namespace exo::safety {

namespace {

struct Where {
  YAML::Mark mark;
  bool inherited = false;  // value taken from stream_defaults / service_defaults
};

class Ctx {
 public:
  Ctx(const std::string& origin, std::vector<std::string>& errors) : origin_(origin), errors_(errors) {}

  void error(const YAML::Mark& m, const std::string& path, const std::string& what) {
    std::string s = origin_;
    if (!m.is_null()) s += ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
    s += ": ";
    if (!path.empty()) s += path + ": ";
    s += what;
    errors_.push_back(std::move(s));
    ++count_;
  }
  int count() const { return count_; }
  void record(const std::string& path, const YAML::Mark& m, bool inherited = false) { where_[path] = {m, inherited}; }
  // Where a validate() message "a.b[1].c: ..." points: the longest recorded prefix of its path.
  const Where* find(std::string path) const {
    while (!path.empty()) {
      if (auto it = where_.find(path); it != where_.end()) return &it->second;
      const std::size_t cut = path.find_last_of(".[");
      if (cut == std::string::npos) break;
      path.resize(cut);
    }
    return nullptr;
  }

 private:
  const std::string& origin_;
  std::vector<std::string>& errors_;
  std::map<std::string, Where> where_;
  int count_ = 0;
};

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing (null)";
  if (n.IsSequence()) return "a sequence";
  if (n.IsMap()) return "a map";
  if (n.Tag() == "!") return "the quoted string \"" + n.Scalar() + "\"";
  return "'" + n.Scalar() + "'";
}

std::string join(const std::vector<std::string>& keys) {
  std::string s;
  for (const auto& k : keys) s += (s.empty() ? "" : ", ") + k;
  return s;
}

// A YAML map checked against the keys it may hold.
class Map {
 public:
  Map(Ctx& ctx, const YAML::Node& node, std::string path, std::vector<std::string> allowed)
      : ctx_(ctx), node_(node), path_(std::move(path)), allowed_(std::move(allowed)) {
    ctx_.record(path_, node_.Mark());
    if (!node_.IsMap()) {
      ctx_.error(node_.Mark(), path_, "expected a map with keys " + join(allowed_) + ", got " + describe(node_));
      return;
    }
    ok_ = true;
    std::set<std::string> seen;
    for (const auto& kv : node_) {
      const YAML::Node& key = kv.first;
      if (!key.IsScalar()) {
        ctx_.error(key.Mark(), path_, "expected a plain key, got " + describe(key));
        continue;
      }
      const std::string k = key.Scalar();
      bool known = false;
      for (const auto& a : allowed_) known = known || a == k;
      if (!known) {
        ctx_.error(key.Mark(), child(k), "unknown key (expected one of: " + join(allowed_) + ")");
        continue;
      }
      if (!seen.insert(k).second) {
        ctx_.error(key.Mark(), child(k), "duplicate key");
        continue;
      }
      entries_.emplace_back(k, kv.second);
    }
  }

  bool ok() const { return ok_; }
  std::string child(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  // The value of `key`, or an undefined node (with an error if required).
  YAML::Node get(const std::string& key, bool required) const {
    for (const auto& [k, v] : entries_) {
      if (k == key) {
        ctx_.record(child(key), v.Mark());
        return v;
      }
    }
    if (required && ok_) {
      ctx_.error(node_.Mark(), path_.empty() ? std::string("(top level)") : path_,
                 "missing required field '" + key + "'");
    }
    return YAML::Node(YAML::NodeType::Undefined);
  }

  Ctx& ctx() const { return ctx_; }

 private:
  Ctx& ctx_;
  YAML::Node node_;
  std::string path_;
  std::vector<std::string> allowed_;
  std::vector<std::pair<std::string, YAML::Node>> entries_;
  bool ok_ = false;
};

// Scalars. Each returns false (after an error) if the value is present but unusable, and leaves
// `out` alone if the key is absent.

bool plain_scalar(const Map& m, const std::string& key, const YAML::Node& n, const char* expected) {
  if (!n.IsScalar() || n.Tag() == "!") {
    m.ctx().error(n.Mark(), m.child(key), std::string("expected ") + expected + ", got " + describe(n));
    return false;
  }
  return true;
}

bool read_string(const Map& m, const std::string& key, bool required, std::string& out) {
  const YAML::Node n = m.get(key, required);
  if (!n.IsDefined()) return !required;
  if (!n.IsScalar() || n.Scalar().empty()) {
    m.ctx().error(n.Mark(), m.child(key), "expected a non-empty string, got " + describe(n));
    return false;
  }
  out = n.Scalar();
  return true;
}

bool parse_double(const std::string& text, double& out) {
  const char* b = text.data();
  const char* e = b + text.size();
  if (b != e && *b == '+') ++b;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e && b != e;
}

bool read_double(const Map& m, const std::string& key, bool required, const char* expected, double& out) {
  const YAML::Node n = m.get(key, required);
  if (!n.IsDefined()) return !required;
  if (!plain_scalar(m, key, n, expected)) return false;
  double v = 0.0;
  if (!parse_double(n.Scalar(), v) || !std::isfinite(v)) {
    m.ctx().error(n.Mark(), m.child(key), std::string("expected ") + expected + ", got " + describe(n));
    return false;
  }
  out = v;
  return true;
}

// Durations are written in milliseconds (decimals allowed) and kept in nanoseconds.
bool read_ms(const Map& m, const std::string& key, bool required, int64_t& out_ns) {
  const YAML::Node n = m.get(key, required);
  if (!n.IsDefined()) return !required;
  static constexpr const char* kExpected = "a duration in milliseconds (a number, |value| <= 1e9)";
  if (!plain_scalar(m, key, n, kExpected)) return false;
  double v = 0.0;
  if (!parse_double(n.Scalar(), v) || !std::isfinite(v) || std::fabs(v) > 1e9) {
    m.ctx().error(n.Mark(), m.child(key), std::string("expected ") + kExpected + ", got " + describe(n));
    return false;
  }
  out_ns = static_cast<int64_t>(std::llround(v * 1e6));
  return true;
}

bool read_uint(const Map& m, const std::string& key, bool required, uint64_t max, uint64_t& out) {
  const YAML::Node n = m.get(key, required);
  if (!n.IsDefined()) return !required;
  const std::string expected = "an integer from 0 to " + std::to_string(max) + " (0x... allowed)";
  if (!plain_scalar(m, key, n, expected.c_str())) return false;
  const std::string& t = n.Scalar();
  int base = 10;
  std::size_t skip = 0;
  if (t.size() > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X')) {
    base = 16;
    skip = 2;
  }
  uint64_t v = 0;
  const char* b = t.data() + skip;
  const char* e = t.data() + t.size();
  const auto r = std::from_chars(b, e, v, base);
  if (r.ec != std::errc() || r.ptr != e || b == e || v > max) {
    m.ctx().error(n.Mark(), m.child(key), "expected " + expected + ", got " + describe(n));
    return false;
  }
  out = v;
  return true;
}

bool read_bool(const Map& m, const std::string& key, bool required, bool& out) {
  const YAML::Node n = m.get(key, required);
  if (!n.IsDefined()) return !required;
  if (!plain_scalar(m, key, n, "true or false")) return false;
  const std::string& t = n.Scalar();
  if (t == "true" || t == "True" || t == "TRUE") {
    out = true;
  } else if (t == "false" || t == "False" || t == "FALSE") {
    out = false;
  } else {
    m.ctx().error(n.Mark(), m.child(key), "expected true or false, got " + describe(n));
    return false;
  }
  return true;
}

bool read_u32(const Map& m, const std::string& key, bool required, uint32_t& out) {
  uint64_t v = out;
  if (!read_uint(m, key, required, UINT32_MAX, v)) return false;
  out = static_cast<uint32_t>(v);
  return true;
}

const std::vector<std::string> kStreamTimingKeys = {"period_ms", "consecutive_misses_warning",
                                                    "silence_controlled_stop_ms", "silence_estop_ms",
                                                    "startup_timeout_ms"};
const std::vector<std::string> kServiceTimingKeys = {"heartbeat_timeout_ms", "startup_timeout_ms"};

void read_stream_timing(const Map& m, bool required, StreamPolicy& s) {
  read_ms(m, "period_ms", required, s.period_ns);
  read_u32(m, "consecutive_misses_warning", required, s.consecutive_misses_warning);
  read_ms(m, "silence_controlled_stop_ms", required, s.silence_controlled_stop_ns);
  read_ms(m, "silence_estop_ms", required, s.silence_estop_ns);
  read_ms(m, "startup_timeout_ms", required, s.startup_timeout_ns);
}

void read_service_timing(const Map& m, bool required, ServicePolicy& s) {
  read_ms(m, "heartbeat_timeout_ms", required, s.heartbeat_timeout_ns);
  read_ms(m, "startup_timeout_ms", required, s.startup_timeout_ns);
}

std::vector<std::string> with(std::vector<std::string> keys, const std::vector<std::string>& more) {
  keys.insert(keys.end(), more.begin(), more.end());
  return keys;
}

void parse_document(Ctx& ctx, const YAML::Node& root, Policy& p) {
  const Map top(ctx, root, "",
                {"version", "supervisor", "stream_defaults", "streams", "service_defaults", "services", "joint_state",
                 "estimate", "command"});
  if (!top.ok()) return;

  uint64_t version = 0;
  if (read_uint(top, "version", true, UINT32_MAX, version) && top.get("version", false).IsDefined() && version != 1) {
    ctx.error(top.get("version", false).Mark(), "version", "expected 1, got " + std::to_string(version));
  }

  if (const YAML::Node n = top.get("supervisor", true); n.IsDefined()) {
    const Map m(ctx, n, "supervisor",
                {"controlled_stop_requires_reset", "controlled_stop_clear_hold_ms", "warning_clear_hold_ms"});
    if (m.ok()) {
      read_bool(m, "controlled_stop_requires_reset", true, p.controlled_stop_requires_reset);
      read_ms(m, "controlled_stop_clear_hold_ms", true, p.controlled_stop_clear_hold_ns);
      read_ms(m, "warning_clear_hold_ms", true, p.warning_clear_hold_ns);
    }
  }

  StreamPolicy stream_defaults;
  std::vector<std::pair<std::string, YAML::Mark>> stream_default_marks;
  if (const YAML::Node n = top.get("stream_defaults", true); n.IsDefined()) {
    const Map m(ctx, n, "stream_defaults", kStreamTimingKeys);
    if (m.ok()) {
      read_stream_timing(m, true, stream_defaults);
      for (const auto& k : kStreamTimingKeys) {
        if (const YAML::Node v = m.get(k, false); v.IsDefined()) stream_default_marks.emplace_back(k, v.Mark());
      }
    }
  }
  if (const YAML::Node n = top.get("streams", true); n.IsDefined()) {
    if (!n.IsSequence()) {
      ctx.error(n.Mark(), "streams", "expected a sequence of streams (- topic: ...), got " + describe(n));
    } else {
      for (std::size_t i = 0; i < n.size(); ++i) {
        const std::string path = "streams[" + std::to_string(i) + "]";
        const Map m(ctx, n[i], path, with({"topic", "producer"}, kStreamTimingKeys));
        if (!m.ok()) continue;
        StreamPolicy s = stream_defaults;
        read_string(m, "topic", true, s.topic);
        read_string(m, "producer", true, s.producer);
        read_stream_timing(m, false, s);
        for (const auto& [k, mark] : stream_default_marks) {
          if (!m.get(k, false).IsDefined()) ctx.record(path + "." + k, mark, true);
        }
        p.streams.push_back(std::move(s));
      }
    }
  }

  ServicePolicy service_defaults;
  std::vector<std::pair<std::string, YAML::Mark>> service_default_marks;
  if (const YAML::Node n = top.get("service_defaults", true); n.IsDefined()) {
    const Map m(ctx, n, "service_defaults", kServiceTimingKeys);
    if (m.ok()) {
      read_service_timing(m, true, service_defaults);
      for (const auto& k : kServiceTimingKeys) {
        if (const YAML::Node v = m.get(k, false); v.IsDefined()) service_default_marks.emplace_back(k, v.Mark());
      }
    }
  }
  if (const YAML::Node n = top.get("services", true); n.IsDefined()) {
    if (!n.IsSequence()) {
      ctx.error(n.Mark(), "services", "expected a sequence of services (- name: ...), got " + describe(n));
    } else {
      for (std::size_t i = 0; i < n.size(); ++i) {
        const std::string path = "services[" + std::to_string(i) + "]";
        const Map m(ctx, n[i], path, with({"name"}, kServiceTimingKeys));
        if (!m.ok()) continue;
        ServicePolicy s = service_defaults;
        read_string(m, "name", true, s.name);
        read_service_timing(m, false, s);
        for (const auto& [k, mark] : service_default_marks) {
          if (!m.get(k, false).IsDefined()) ctx.record(path + "." + k, mark, true);
        }
        p.services.push_back(std::move(s));
      }
    }
  }

  if (const YAML::Node n = top.get("joint_state", true); n.IsDefined()) {
    const Map m(ctx, n, "joint_state",
                {"topic", "knee_soft_min_deg", "knee_soft_max_deg", "knee_hard_min_deg", "knee_hard_max_deg",
                 "knee_velocity_warning_rad_s", "knee_velocity_estop_rad_s", "spring_torque_warning_nm",
                 "spring_torque_controlled_stop_nm", "spring_torque_estop_nm"});
    if (m.ok()) {
      JointStateChecks& j = p.joint_state;
      read_string(m, "topic", true, j.topic);
      read_double(m, "knee_soft_min_deg", true, "an angle in degrees", j.knee_soft_min_deg);
      read_double(m, "knee_soft_max_deg", true, "an angle in degrees", j.knee_soft_max_deg);
      read_double(m, "knee_hard_min_deg", true, "an angle in degrees", j.knee_hard_min_deg);
      read_double(m, "knee_hard_max_deg", true, "an angle in degrees", j.knee_hard_max_deg);
      read_double(m, "knee_velocity_warning_rad_s", true, "a speed in rad/s", j.knee_velocity_warning_rad_s);
      read_double(m, "knee_velocity_estop_rad_s", true, "a speed in rad/s", j.knee_velocity_estop_rad_s);
      read_double(m, "spring_torque_warning_nm", true, "a torque in Nm", j.spring_torque_warning_nm);
      read_double(m, "spring_torque_controlled_stop_nm", true, "a torque in Nm", j.spring_torque_controlled_stop_nm);
      read_double(m, "spring_torque_estop_nm", true, "a torque in Nm", j.spring_torque_estop_nm);
    }
  }
  if (const YAML::Node n = top.get("estimate", true); n.IsDefined()) {
    const Map m(ctx, n, "estimate", {"topic", "invalid_flags_mask", "invalid_controlled_stop_ms"});
    if (m.ok()) {
      read_string(m, "topic", true, p.estimate.topic);
      read_u32(m, "invalid_flags_mask", true, p.estimate.invalid_flags_mask);
      read_ms(m, "invalid_controlled_stop_ms", true, p.estimate.invalid_controlled_stop_ns);
    }
  }
  if (const YAML::Node n = top.get("command", true); n.IsDefined()) {
    const Map m(ctx, n, "command", {"topic", "torque_ref_limit_nm", "refuse_reset_while_motor_on"});
    if (m.ok()) {
      read_string(m, "topic", true, p.command.topic);
      read_double(m, "torque_ref_limit_nm", true, "a torque in Nm", p.command.torque_ref_limit_nm);
      read_bool(m, "refuse_reset_while_motor_on", true, p.command.refuse_reset_while_motor_on);
    }
  }
}

}  // namespace

std::optional<Policy> Policy::parse_yaml(const std::string& text, const std::string& origin_for_messages,
                                         std::vector<std::string>& errors) {
  Ctx ctx(origin_for_messages, errors);
  try {
    const YAML::Node root = YAML::Load(text);
    Policy p;
    p.streams.clear();
    p.services.clear();
    parse_document(ctx, root, p);
    if (ctx.count() > 0) return std::nullopt;
    for (const std::string& msg : p.validate()) {
      const std::string path = msg.substr(0, msg.find(": "));
      const Where* w = ctx.find(path);
      std::string what = msg.substr(std::min(msg.size(), path.size() + 2));
      if (w != nullptr && w->inherited) what += " (value inherited from the defaults section)";
      ctx.error(w != nullptr ? w->mark : YAML::Mark::null_mark(), path, what);
    }
    if (ctx.count() > 0) return std::nullopt;
    return p;
  } catch (const YAML::Exception& e) {
    ctx.error(e.mark, "", "YAML syntax error: " + e.msg);
  } catch (const std::exception& e) {
    ctx.error(YAML::Mark::null_mark(), "", std::string("cannot read the policy: ") + e.what());
  }
  return std::nullopt;
}

std::optional<Policy> Policy::load_yaml(const std::string& path, std::vector<std::string>& errors) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    errors.push_back(path + ": cannot open the safety policy file");
    return std::nullopt;
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    errors.push_back(path + ": cannot read the safety policy file");
    return std::nullopt;
  }
  return parse_yaml(text.str(), path, errors);
}

}  // namespace exo::safety
