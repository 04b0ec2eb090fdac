// A bounded single-producer / single-consumer ring of trivially copyable samples.
//
// The recorder's DDS reader callback (the producer, on a middleware thread) copies each sample
// into the ring and returns; the writer thread (the consumer) drains the rings into HDF5. Storage
// is allocated once at construction, push and drain take no lock and never allocate, so a slow
// disk can never hold up the middleware's receive path: when the ring is full, try_push refuses
// the sample and the caller counts an overflow (sized so that this does not happen in practice).
//
// Correctness: only the producer writes head_, only the consumer writes tail_. The producer's
// release store of head_ publishes the slot it filled; the consumer's release store of tail_
// hands drained slots back. The producer keeps a cached copy of tail_, so a push reads no cache
// line the consumer writes unless the ring looks full; the consumer reads head_ once per batch.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <type_traits>

namespace exo::recording {

template <class T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "ring slots are copied with plain assignment");
  static_assert(std::is_default_constructible_v<T>);

 public:
  // `capacity` is rounded up to a power of two (index arithmetic by mask); at least 2.
  explicit SpscRing(size_t capacity)
      : mask_(round_up_pow2(capacity) - 1), slots_(new T[mask_ + 1]()) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  size_t capacity() const noexcept { return mask_ + 1; }

  // Producer only. Copies `value` in; false (ring unchanged) when full.
  bool try_push(const T& value) noexcept {
    const size_t head = head_.load(std::memory_order_relaxed);
    if (head - producer_tail_ > mask_) {
      producer_tail_ = tail_.load(std::memory_order_acquire);
      if (head - producer_tail_ > mask_) return false;
    }
    slots_[head & mask_] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer only. Calls `f(const T&)` on up to `max_items` samples in push order, in place
  // (no copy out), then hands their slots back to the producer. Returns how many it consumed.
  template <class F>
  size_t drain(F&& f, size_t max_items = SIZE_MAX) {
    const size_t tail = tail_.load(std::memory_order_relaxed);
    size_t n = head_.load(std::memory_order_acquire) - tail;  // once per batch, not per sample
    if (n > max_items) n = max_items;
    for (size_t i = 0; i < n; ++i) f(static_cast<const T&>(slots_[(tail + i) & mask_]));
    if (n) tail_.store(tail + n, std::memory_order_release);
    return n;
  }

  // Consumer only. Moves the oldest sample to `out`; false when empty.
  bool try_pop(T& out) noexcept {
    return drain([&out](const T& v) { out = v; }, 1) == 1;
  }

  // Samples waiting; exact from the consumer, an estimate from any other thread.
  size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }

 private:
  static size_t round_up_pow2(size_t n) {
    if (n > (SIZE_MAX >> 2)) throw std::invalid_argument("SpscRing: capacity too large");
    size_t c = 2;
    while (c < n) c <<= 1;
    return c;
  }

  // 64 = the cache line of the x86-64 and ARMv8 machines the stack runs on; separating the two
  // sides' indices avoids false sharing between the middleware thread and the writer thread.
  static constexpr size_t kCacheLine = 64;

  const size_t mask_;
  const std::unique_ptr<T[]> slots_;
  alignas(kCacheLine) std::atomic<size_t> head_{0};  // next slot to fill (written by the producer)
  size_t producer_tail_ = 0;                         // producer's cached tail_
  alignas(kCacheLine) std::atomic<size_t> tail_{0};  // next slot to drain (written by the consumer)
};

}  // namespace exo::recording
