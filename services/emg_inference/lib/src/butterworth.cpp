// Biquads (Direct Form II transposed) and Butterworth design by the prewarped bilinear transform.
//
// Analog Butterworth prototype of order N (cutoff 1 rad/s): poles
//   p_k = -sin(theta_k) + j cos(theta_k),  theta_k = (2k + 1) pi / (2N),  k = 0..N-1.
// The bilinear transform s = (1 - z^-1) / (1 + z^-1) maps the analog frequency W = tan(w / 2)
// (w in rad/sample) onto the digital one, so prewarping a cutoff f_c gives W_c = tan(pi f_c / fs)
// and the digital response is exactly -3 dB at f_c.
#include <cmath>
#include <numbers>

#include "exo/emg/emg.hpp"

namespace exo::emg {

namespace {

using cplx = std::complex<double>;

bool order_ok(int order, int max_order) {
  return order >= 1 && order <= max_order;
}

bool freq_ok(double f_hz, double fs_hz) {
  return std::isfinite(f_hz) && std::isfinite(fs_hz) && fs_hz > 0.0 && f_hz > 0.0 &&
         f_hz < 0.5 * fs_hz;
}

// Second-order low/high pass section for an analog pole pair of quality Q, K = tan(pi fc / fs):
//   LP: H(s) = 1 / (s^2/Wc^2 + s/(Q Wc) + 1),  HP: H(s) = (s/Wc)^2 / (same).
// Bilinear transform gives, with n = 1 / (1 + K/Q + K^2):
//   LP: b = K^2 n [1, 2, 1];  HP: b = n [1, -2, 1];  a = [1, 2 (K^2 - 1) n, (1 - K/Q + K^2) n].
Biquad second_order(double k, double q, bool highpass) {
  const double n = 1.0 / (1.0 + k / q + k * k);
  Biquad s;
  if (highpass) {
    s.b0 = n;
    s.b1 = -2.0 * n;
    s.b2 = n;
  } else {
    s.b0 = k * k * n;
    s.b1 = 2.0 * s.b0;
    s.b2 = s.b0;
  }
  s.a1 = 2.0 * (k * k - 1.0) * n;
  s.a2 = (1.0 - k / q + k * k) * n;
  return s;
}

// First-order section for the real pole of an odd order: LP H(s) = 1 / (s/Wc + 1),
// HP H(s) = (s/Wc) / (s/Wc + 1):  LP b = K/(1+K) [1, 1], HP b = 1/(1+K) [1, -1],
// a = [1, (K - 1)/(K + 1)].
Biquad first_order(double k, bool highpass) {
  Biquad s;
  if (highpass) {
    s.b0 = 1.0 / (1.0 + k);
    s.b1 = -s.b0;
  } else {
    s.b0 = k / (1.0 + k);
    s.b1 = s.b0;
  }
  s.a1 = (k - 1.0) / (k + 1.0);
  return s;
}

std::optional<SosCascade> design_lp_hp(int order, double cutoff_hz, double fs_hz, bool highpass) {
  if (!order_ok(order, static_cast<int>(2 * kMaxSections)) || !freq_ok(cutoff_hz, fs_hz)) {
    return std::nullopt;
  }
  const double k = std::tan(std::numbers::pi * cutoff_hz / fs_hz);
  SosCascade c;
  for (int i = 0; i < order / 2; ++i) {
    const double theta = (2.0 * i + 1.0) * std::numbers::pi / (2.0 * order);
    const double q = 1.0 / (2.0 * std::sin(theta));  // pole pair s^2 + 2 sin(theta) s + 1
    c.sections[c.count++] = second_order(k, q, highpass);
  }
  if (order % 2 == 1) c.sections[c.count++] = first_order(k, highpass);
  return c;
}

cplx bilinear(cplx s) {
  return (1.0 + s) / (1.0 - s);
}

}  // namespace

double process(const Biquad& q, double x, BiquadState& st) noexcept {
  const double y = q.b0 * x + st.z1;
  st.z1 = q.b1 * x - q.a1 * y + st.z2;
  st.z2 = q.b2 * x - q.a2 * y;
  return y;
}

std::complex<double> response(const Biquad& q, double freq_hz, double fs_hz) noexcept {
  const double w = 2.0 * std::numbers::pi * freq_hz / fs_hz;
  const cplx z1 = std::polar(1.0, -w);  // z^-1
  const cplx z2 = z1 * z1;
  return (q.b0 + q.b1 * z1 + q.b2 * z2) / (1.0 + q.a1 * z1 + q.a2 * z2);
}

double process(const SosCascade& c, double x, CascadeState& st) noexcept {
  for (std::size_t i = 0; i < c.count; ++i) x = process(c.sections[i], x, st[i]);
  return x;
}

std::complex<double> response(const SosCascade& c, double freq_hz, double fs_hz) noexcept {
  cplx h = 1.0;
  for (std::size_t i = 0; i < c.count; ++i) h *= response(c.sections[i], freq_hz, fs_hz);
  return h;
}

std::optional<SosCascade> design_butterworth_lowpass(int order, double cutoff_hz, double fs_hz) {
  return design_lp_hp(order, cutoff_hz, fs_hz, false);
}

std::optional<SosCascade> design_butterworth_highpass(int order, double cutoff_hz, double fs_hz) {
  return design_lp_hp(order, cutoff_hz, fs_hz, true);
}

// Low pass -> band pass: s -> (s^2 + W0^2) / (B s), W0 = sqrt(W1 W2), B = W2 - W1 (prewarped
// edges). Each prototype pole p gives the two poles s = (p B +- sqrt(p^2 B^2 - 4 W0^2)) / 2; the
// N zeros at s = 0 and N at infinity become z = +1 and z = -1, one of each per section, so every
// section has the numerator g (1 - z^-2). Each section's gain g makes |H| = 1 at the centre
// w0 = 2 atan(W0), so the product is the Butterworth band pass with unity centre gain.
std::optional<SosCascade> design_butterworth_bandpass(int order, double lo_hz, double hi_hz,
                                                      double fs_hz) {
  if (!order_ok(order, static_cast<int>(kMaxSections)) || !freq_ok(lo_hz, fs_hz) ||
      !freq_ok(hi_hz, fs_hz) || !(lo_hz < hi_hz)) {
    return std::nullopt;
  }
  const double w1 = std::tan(std::numbers::pi * lo_hz / fs_hz);
  const double w2 = std::tan(std::numbers::pi * hi_hz / fs_hz);
  const double w0 = std::sqrt(w1 * w2);
  const double bw = w2 - w1;
  const double centre_hz = fs_hz * std::atan(w0) / std::numbers::pi;

  SosCascade c;
  auto add_section = [&](cplx za, cplx zb) {
    Biquad s;
    s.a1 = -(za + zb).real();
    s.a2 = (za * zb).real();
    s.b0 = 1.0;
    s.b1 = 0.0;
    s.b2 = -1.0;
    const double g = 1.0 / std::abs(response(s, centre_hz, fs_hz));
    s.b0 = g;
    s.b2 = -g;
    c.sections[c.count++] = s;
  };

  for (int k = 0; k < (order + 1) / 2; ++k) {
    const double theta = (2.0 * k + 1.0) * std::numbers::pi / (2.0 * order);
    const cplx p(-std::sin(theta), std::cos(theta));
    const cplx root = std::sqrt(p * p * bw * bw - 4.0 * w0 * w0);
    const cplx s1 = 0.5 * (p * bw + root);
    const cplx s2 = 0.5 * (p * bw - root);
    if (2 * k + 1 == order) {
      // Real prototype pole (odd order): s1, s2 are a conjugate (or real) pair: one section.
      add_section(bilinear(s1), bilinear(s2));
    } else {
      // Complex prototype pole: its conjugate gives conj(s1), conj(s2): two sections.
      add_section(bilinear(s1), std::conj(bilinear(s1)));
      add_section(bilinear(s2), std::conj(bilinear(s2)));
    }
  }
  return c;
}

}  // namespace exo::emg
