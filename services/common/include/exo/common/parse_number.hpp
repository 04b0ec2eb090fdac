// Reading numbers from configuration text (start-up only), shared by every library's
// params_from_config so that all of them accept and refuse the same spellings.
#pragma once

#include <charconv>
#include <cmath>
#include <optional>
#include <string_view>

namespace exo {

// Without surrounding blanks and tabs.
inline std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// The whole string (surrounding blanks and a leading '+' allowed) as a finite number, or
// nullopt: "12abc", "1e999", "nan" and "" are refused.
inline std::optional<double> parse_number(std::string_view text) {
  text = trim(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc{} || ptr != text.data() + text.size() || !std::isfinite(v))
    return std::nullopt;
  return v;
}

}  // namespace exo
