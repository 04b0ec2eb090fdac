// Bounded text into fixed char arrays: no allocation, no locale, no printf; truncates, always
// terminates. Used for every string an event carries.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace exo::safety::detail {

class Text {
 public:
  template <std::size_t N>
  explicit Text(char (&buf)[N]) noexcept : buf_(buf), cap_(N) {
    static_assert(N > 0);
    buf_[0] = '\0';
  }

  Text& s(std::string_view v) noexcept {
    for (char c : v) put(c);
    return *this;
  }
  Text& u(uint64_t v) noexcept {
    char tmp[24];
    int n = 0;
    do {
      tmp[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0 && n < 24);
    while (n > 0) put(tmp[--n]);
    return *this;
  }
  Text& i(int64_t v) noexcept {
    if (v < 0) {
      put('-');
      return u(static_cast<uint64_t>(-(v + 1)) + 1u);  // safe for INT64_MIN
    }
    return u(static_cast<uint64_t>(v));
  }
  Text& hex(uint32_t v) noexcept {
    s("0x");
    for (int shift = 28; shift >= 0; shift -= 4) {
      const unsigned d = (v >> shift) & 0xFu;
      put(static_cast<char>(d < 10 ? '0' + d : 'a' + (d - 10)));
    }
    return *this;
  }
  // Fixed-point with `decimals` digits (0..3); "nan", "inf", "-inf"; magnitudes above 1e15 as ">1e15".
  Text& f(double v, int decimals = 1) noexcept {
    if (std::isnan(v)) return s("nan");
    if (std::isinf(v)) return s(v > 0 ? "inf" : "-inf");
    if (decimals < 0) decimals = 0;
    if (decimals > 3) decimals = 3;
    if (v < 0) {
      put('-');
      v = -v;
    }
    if (v > 1e15) return s(">1e15");
    int64_t scale = 1;
    for (int k = 0; k < decimals; ++k) scale *= 10;
    const auto scaled = static_cast<uint64_t>(std::llround(v * static_cast<double>(scale)));
    u(scaled / static_cast<uint64_t>(scale));
    if (decimals > 0) {
      put('.');
      uint64_t frac = scaled % static_cast<uint64_t>(scale);
      for (int64_t div = scale / 10; div > 0; div /= 10) {
        put(static_cast<char>('0' + (frac / static_cast<uint64_t>(div)) % 10));
      }
    }
    return *this;
  }
  // Nanoseconds as milliseconds with one decimal and the unit: "20.0 ms".
  Text& ms(int64_t ns) noexcept { return f(static_cast<double>(ns) / 1e6, 1).s(" ms"); }

  std::size_t size() const noexcept { return len_; }
  const char* c_str() const noexcept { return buf_; }

 private:
  void put(char c) noexcept {
    if (len_ + 1 < cap_) {
      buf_[len_++] = c;
      buf_[len_] = '\0';
    }
  }
  char* buf_;
  std::size_t cap_;
  std::size_t len_ = 0;
};

// Copies a C string into a fixed array (truncating).
template <std::size_t N>
inline void copy(char (&dst)[N], std::string_view src) noexcept {
  Text t(dst);
  t.s(src);
}

}  // namespace exo::safety::detail
