#include "helper_thread.hpp"

#include <cassert>
#include <chrono>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace navenv::agent {

namespace {
// Waits until `a` differs from `old`: spins up to about 200 us, then sleeps in atomic::wait.
std::uint64_t await_change(const std::atomic<std::uint64_t>& a, std::uint64_t old) {
  using Clock = std::chrono::steady_clock;
  const auto until = Clock::now() + std::chrono::microseconds(200);
  for (unsigned i = 1;; ++i) {
    const std::uint64_t v = a.load(std::memory_order_acquire);
    if (v != old) return v;
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();
#endif
    if (i % 64 == 0 && Clock::now() > until) break;
  }
  for (;;) {
    a.wait(old, std::memory_order_acquire);
    const std::uint64_t v = a.load(std::memory_order_acquire);
    if (v != old) return v;
  }
}
}  // namespace

HelperThread::HelperThread() {
  thread_ = std::thread([this] { loop(); });
}

HelperThread::~HelperThread() {
  quit_ = true;
  started_.fetch_add(1, std::memory_order_release);
  started_.notify_one();
  thread_.join();
}

void HelperThread::start(void (*job)(void*), void* arg) {
  assert(finished_.load(std::memory_order_acquire) == started_.load(std::memory_order_relaxed));
  job_ = job;
  arg_ = arg;
  started_.fetch_add(1, std::memory_order_release);
  started_.notify_one();
}

void HelperThread::wait() {
  const std::uint64_t want = started_.load(std::memory_order_relaxed);
  std::uint64_t done = finished_.load(std::memory_order_acquire);
  while (done != want) done = await_change(finished_, done);
}

void HelperThread::loop() {
  std::uint64_t seen = 0;
  for (;;) {
    seen = await_change(started_, seen);
    if (quit_) return;
    job_(arg_);
    finished_.store(seen, std::memory_order_release);
    finished_.notify_one();
  }
}

}  // namespace navenv::agent
