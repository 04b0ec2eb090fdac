// A single-writer, many-reader slot holding the latest value of a trivially copyable type.
// A sequence lock: the writer never waits, a reader retries while a write is in progress. Used to
// hand samples from a middleware thread to the loop without a lock shared with anything slow.
#pragma once

#include <atomic>
#include <cstring>
#include <type_traits>

namespace exo::rt {

template <class T>
class Latest {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  void store(const T& value) noexcept {
    const uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    copy_in(value);
    std::atomic_thread_fence(std::memory_order_release);
    seq_.store(s + 2, std::memory_order_release);
  }
  // Returns false if nothing was stored yet.
  bool load(T& out) const noexcept {
    for (;;) {
      const uint64_t s1 = seq_.load(std::memory_order_acquire);
      if (s1 == 0) return false;
      if (s1 & 1U) continue;
      copy_out(out);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == s1) return true;
    }
  }
  // Number of stores so far.
  uint64_t version() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  static constexpr size_t kWords = (sizeof(T) + 7) / 8;
  // Word-wise relaxed atomics keep the racy copy well-defined (and lock-free).
  void copy_in(const T& v) noexcept {
    uint64_t buf[kWords] = {};
    std::memcpy(buf, &v, sizeof(T));
    for (size_t i = 0; i < kWords; ++i) words_[i].store(buf[i], std::memory_order_relaxed);
  }
  void copy_out(T& v) const noexcept {
    uint64_t buf[kWords];
    for (size_t i = 0; i < kWords; ++i) buf[i] = words_[i].load(std::memory_order_relaxed);
    std::memcpy(&v, buf, sizeof(T));
  }
  std::atomic<uint64_t> seq_{0};
  std::atomic<uint64_t> words_[kWords]{};
};

}  // namespace exo::rt
