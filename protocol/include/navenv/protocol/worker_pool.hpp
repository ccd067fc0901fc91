#pragma once
/// @file worker_pool.hpp
/// The server's thread pool: a group's step split in disjoint env ranges, one per thread.

#include <atomic>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace navenv::protocol {

/// Runs part(0..n-1) on n threads (the caller is thread 0) and waits for all. Workers spin
/// briefly, then sleep on an atomic (futex) until the next run.
class WorkerPool {
 public:
  /// Starts n - 1 worker threads; with first_cpu >= 0, worker i is pinned to CPU
  /// (first_cpu + i) modulo the machine's CPUs (the caller pins thread 0 itself).
  WorkerPool(int n, int first_cpu);
  /// Stops and joins the workers.
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Threads, the caller's included.
  int size() const { return static_cast<int>(threads_.size()) + 1; }

  /// Calls part(i) for every i in 0..size()-1, part(0) on the calling thread, and returns when
  /// all have returned. With one thread it is a plain call and exceptions pass through
  /// unchanged; otherwise every part runs to its end and the first part (by index) that threw
  /// std::exception is rethrown as std::invalid_argument with its what().
  template <class F>
  void run(F&& part) {
    if (threads_.empty()) return part(0);
    job_ = [&part](int i) { part(i); };
    remaining_.store(size() - 1, std::memory_order_relaxed);
    epoch_.fetch_add(1, std::memory_order_release);
    epoch_.notify_all();
    call(0);
    for (int spins = 0;; ++spins) {
      const int left = remaining_.load(std::memory_order_acquire);
      if (left == 0) break;
      if (spins > 4000) remaining_.wait(left, std::memory_order_acquire);
    }
    rethrow_first_error();
  }

 private:
  void call(int i);
  void work(int i);
  void rethrow_first_error();

  std::function<void(int)> job_;
  std::vector<std::string> errors_;
  std::vector<std::thread> threads_;
  std::atomic<std::uint32_t> epoch_{0};
  std::atomic<int> remaining_{0};
  std::atomic<bool> quit_{false};
};

}  // namespace navenv::protocol
