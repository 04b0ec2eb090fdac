// Application-level cycle monitoring, the same for both vendors: arrival gaps and sequence gaps on
// every 1 kHz reader, and fixed-bin histograms for latencies. One thread records (the middleware's
// receive thread, or the loop), any thread reads; nothing allocates or locks.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace exo::rt {

// Latency histogram with 1 us bins up to 2 ms, then 100 us bins up to 100 ms, then overflow.
class LatencyHistogram {
 public:
  static constexpr int kFineBins = 2000;
  static constexpr int kCoarseBins = 980;
  static constexpr int kBins = kFineBins + kCoarseBins + 1;

  void record_ns(int64_t ns) noexcept;
  uint64_t count() const noexcept { return count_.load(std::memory_order_relaxed); }
  int64_t max_ns() const noexcept { return max_ns_.load(std::memory_order_relaxed); }
  // Upper edge of the bin holding quantile q (0..1), in microseconds; 0 when empty.
  double quantile_us(double q) const noexcept;
  double mean_us() const noexcept;
  void reset() noexcept;
  // Adds another histogram's counts (for merging reports).
  void merge(const LatencyHistogram& other) noexcept;

 private:
  static int bin_of(int64_t ns) noexcept;
  static double upper_us(int bin) noexcept;
  std::array<std::atomic<uint64_t>, kBins> bins_{};
  std::atomic<uint64_t> count_{0};
  std::atomic<int64_t> max_ns_{0};
  std::atomic<int64_t> sum_ns_{0};
};

// Per-reader arrival statistics.
class CycleMonitor {
 public:
  // `period_ns` is the stream's nominal period; a gap above `late_factor * period` counts late.
  void configure(int64_t period_ns, int64_t deadline_ns) noexcept {
    period_ns_ = period_ns;
    deadline_ns_ = deadline_ns;
  }
  // Called for every sample, in arrival order. `seq` is the sample's source_seq (0 if none).
  void on_arrival(int64_t now_mono_ns, uint64_t seq) noexcept;

  uint64_t samples() const noexcept { return samples_.load(std::memory_order_relaxed); }
  uint64_t sequence_gaps() const noexcept { return seq_gaps_.load(std::memory_order_relaxed); }
  uint64_t late_arrivals() const noexcept { return late_.load(std::memory_order_relaxed); }
  int64_t last_arrival_ns() const noexcept { return last_ns_.load(std::memory_order_acquire); }
  uint64_t last_seq() const noexcept { return last_seq_.load(std::memory_order_relaxed); }
  int64_t max_gap_ns() const noexcept { return max_gap_ns_.load(std::memory_order_relaxed); }
  int64_t deadline_ns() const noexcept { return deadline_ns_; }
  const LatencyHistogram& gaps() const noexcept { return gaps_; }

 private:
  int64_t period_ns_ = 0;
  int64_t deadline_ns_ = 0;
  std::atomic<uint64_t> samples_{0};
  std::atomic<uint64_t> seq_gaps_{0};
  std::atomic<uint64_t> late_{0};
  std::atomic<int64_t> last_ns_{0};
  std::atomic<uint64_t> last_seq_{0};
  std::atomic<int64_t> max_gap_ns_{0};
  LatencyHistogram gaps_;
};

}  // namespace exo::rt
