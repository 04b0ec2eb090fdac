#include "exo/runtime/cycle_monitor.hpp"

#include <algorithm>
#include <limits>
#include <cmath>

namespace exo::rt {

int LatencyHistogram::bin_of(int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  const int64_t us = ns / 1000;
  if (us < kFineBins) return static_cast<int>(us);
  const int64_t coarse = (us - kFineBins) / 100;
  if (coarse < kCoarseBins) return kFineBins + static_cast<int>(coarse);
  return kBins - 1;
}

double LatencyHistogram::upper_us(int bin) noexcept {
  if (bin < kFineBins) return bin + 1.0;
  if (bin < kFineBins + kCoarseBins) return kFineBins + (bin - kFineBins + 1) * 100.0;
  return std::numeric_limits<double>::infinity();
}

void LatencyHistogram::record_ns(int64_t ns) noexcept {
  bins_[static_cast<size_t>(bin_of(ns))].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(ns, std::memory_order_relaxed);
  int64_t prev = max_ns_.load(std::memory_order_relaxed);
  while (ns > prev && !max_ns_.compare_exchange_weak(prev, ns, std::memory_order_relaxed)) {
  }
}

double LatencyHistogram::quantile_us(double q) const noexcept {
  const uint64_t n = count();
  if (n == 0) return 0.0;
  const auto target = static_cast<uint64_t>(std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(n)));
  uint64_t seen = 0;
  for (int b = 0; b < kBins; ++b) {
    seen += bins_[static_cast<size_t>(b)].load(std::memory_order_relaxed);
    if (seen >= std::max<uint64_t>(target, 1)) {
      // The top bin is open-ended: the maximum is the honest answer there.
      return b == kBins - 1 ? static_cast<double>(max_ns()) / 1000.0
                            : std::min(upper_us(b), static_cast<double>(max_ns()) / 1000.0);
    }
  }
  return static_cast<double>(max_ns()) / 1000.0;
}

double LatencyHistogram::mean_us() const noexcept {
  const uint64_t n = count();
  return n == 0 ? 0.0
                : static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) / 1000.0 /
                      static_cast<double>(n);
}

void LatencyHistogram::reset() noexcept {
  for (auto& b : bins_) b.store(0, std::memory_order_relaxed);
  count_.store(0);
  max_ns_.store(0);
  sum_ns_.store(0);
}

void LatencyHistogram::merge(const LatencyHistogram& other) noexcept {
  for (size_t b = 0; b < bins_.size(); ++b)
    bins_[b].fetch_add(other.bins_[b].load(std::memory_order_relaxed), std::memory_order_relaxed);
  count_.fetch_add(other.count());
  sum_ns_.fetch_add(other.sum_ns_.load());
  int64_t prev = max_ns_.load();
  const int64_t m = other.max_ns();
  while (m > prev && !max_ns_.compare_exchange_weak(prev, m)) {
  }
}

void CycleMonitor::on_arrival(int64_t now_mono_ns, uint64_t seq) noexcept {
  const int64_t last = last_ns_.load(std::memory_order_relaxed);
  const uint64_t prev_seq = last_seq_.load(std::memory_order_relaxed);
  if (last != 0) {
    const int64_t gap = now_mono_ns - last;
    gaps_.record_ns(gap);
    if (gap > max_gap_ns_.load(std::memory_order_relaxed))
      max_gap_ns_.store(gap, std::memory_order_relaxed);
    if (deadline_ns_ > 0 && gap > deadline_ns_) late_.fetch_add(1, std::memory_order_relaxed);
  }
  // A sequence restart (a restarted writer) is not a gap; only forward jumps are.
  if (prev_seq != 0 && seq > prev_seq + 1)
    seq_gaps_.fetch_add(seq - prev_seq - 1, std::memory_order_relaxed);
  last_seq_.store(seq, std::memory_order_relaxed);
  samples_.fetch_add(1, std::memory_order_relaxed);
  last_ns_.store(now_mono_ns, std::memory_order_release);
}

}  // namespace exo::rt
