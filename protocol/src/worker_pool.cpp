#include "navenv/protocol/worker_pool.hpp"

#include <algorithm>

#include "navenv/util/affinity.hpp"

namespace navenv::protocol {

WorkerPool::WorkerPool(int n, int first_cpu) : errors_(static_cast<std::size_t>(n)) {
  const int ncpu = static_cast<int>(std::thread::hardware_concurrency());
  for (int i = 1; i < n; ++i)
    threads_.emplace_back([this, i, first_cpu, ncpu] {
      if (first_cpu >= 0) navenv::pin_this_thread((first_cpu + i) % std::max(1, ncpu));
      work(i);
    });
}

WorkerPool::~WorkerPool() {
  quit_.store(true, std::memory_order_relaxed);
  epoch_.fetch_add(1, std::memory_order_release);
  epoch_.notify_all();
  for (auto& t : threads_) t.join();
}

void WorkerPool::call(int i) {
  try {
    job_(i);
  } catch (const std::exception& ex) {
    errors_[static_cast<std::size_t>(i)] = ex.what();
  }
}

void WorkerPool::work(int i) {
  std::uint32_t seen = 0;
  while (true) {
    for (int spins = 0;; ++spins) {
      const std::uint32_t e = epoch_.load(std::memory_order_acquire);
      if (e != seen) {
        seen = e;
        break;
      }
      if (spins > 4000) epoch_.wait(e, std::memory_order_acquire);
    }
    if (quit_.load(std::memory_order_relaxed)) return;
    call(i);
    if (remaining_.fetch_sub(1, std::memory_order_acq_rel) == 1) remaining_.notify_one();
  }
}

void WorkerPool::rethrow_first_error() {
  for (auto& e : errors_)
    if (!e.empty()) {
      const std::string msg = e;
      for (auto& x : errors_) x.clear();
      throw std::invalid_argument(msg);
    }
}

}  // namespace navenv::protocol
