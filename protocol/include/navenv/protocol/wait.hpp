#pragma once
/// @file wait.hpp
/// Waiting on a peer process: spin briefly, then sleep on a process-shared futex in slices of
/// at most kSliceMs, calling back after each slice so the caller can check that its peer is
/// alive (pid and start time, against pid reuse) and that its own deadline has not passed.

#include <atomic>
#include <chrono>
#include <cstdint>

#include "navenv/protocol/layout.hpp"

namespace navenv::protocol {

/// Longest sleep between two liveness checks.
inline constexpr int kSliceMs = 50;

/// Start time of a process (field 22 of /proc/<pid>/stat, clock ticks since boot); 0 when
/// the process does not exist.
std::uint64_t process_start_time(int pid);

/// True when `pid` runs (not a zombie) and, if start_time != 0, is the same process that had
/// that start time (not a reused pid).
bool process_alive(int pid, std::uint64_t start_time);

/// FUTEX_WAIT (shared: no FUTEX_PRIVATE_FLAG) on `word` while it equals `expected`, at most
/// `timeout`. Returns on wake, timeout, signal or value change; callers re-check.
void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected,
                std::chrono::nanoseconds timeout);
void futex_wake_all(std::atomic<std::uint32_t>& word);

/// Producer side, after publishing (e.g. a ring push): wakes the peer if it may be asleep.
/// Costs one fence and one load when the peer is spinning or busy.
inline void ring_bell(Doorbell& bell) {
  // A read-modify-write, not a load: it reads the latest count, and a waiter whose increment
  // comes later in the count's order synchronizes with it and so sees what was published.
  // (No std::atomic_thread_fence: ThreadSanitizer does not model fences.)
  if (bell.sleepers.fetch_add(0, std::memory_order_seq_cst) != 0) {
    bell.seq.fetch_add(1, std::memory_order_release);
    futex_wake_all(bell.seq);
  }
}

/// Wakes the peer unconditionally (shutdown, attach).
inline void ring_bell_always(Doorbell& bell) {
  bell.seq.fetch_add(1, std::memory_order_release);
  futex_wake_all(bell.seq);
}

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

/// Waits until ready() is true: spins for `spin`, then sleeps on `bell` in slices of at most
/// kSliceMs, calling on_slice() after each one; on_slice returns false to give up (then
/// wait_on returns false) or throws. The waiter announces itself in bell.sleepers before its
/// last check, so a producer that publishes and then calls ring_bell never leaves it asleep
/// (a Dekker handshake through read-modify-writes on bell.sleepers).
template <class Ready, class OnSlice>
bool wait_on(Doorbell& bell, Ready&& ready, OnSlice&& on_slice, std::chrono::nanoseconds spin) {
  using clock = std::chrono::steady_clock;
  if (ready()) return true;
  if (spin.count() > 0) {
    const auto spin_end = clock::now() + spin;
    int n = 0;
    while (true) {
      for (int i = 0; i < 64; ++i) {
        if (ready()) return true;
        cpu_relax();
      }
      if ((++n & 3) == 0 && clock::now() >= spin_end) break;
    }
  }
  while (true) {
    bell.sleepers.fetch_add(1, std::memory_order_seq_cst);
    const std::uint32_t seq = bell.seq.load(std::memory_order_acquire);
    if (ready()) {
      bell.sleepers.fetch_sub(1, std::memory_order_relaxed);
      return true;
    }
    futex_wait(bell.seq, seq, std::chrono::milliseconds(kSliceMs));
    bell.sleepers.fetch_sub(1, std::memory_order_relaxed);
    if (ready()) return true;
    if (!on_slice()) return false;
  }
}

}  // namespace navenv::protocol
