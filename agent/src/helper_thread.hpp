#pragma once
// A second thread that runs one job at a time for its owner: start(), then wait(). The thread
// starts in the constructor, so it keeps the CPU mask its creator had then. A minibatch hands
// it several short jobs, so both sides spin briefly before they sleep: a futex wake-up costs
// tens of microseconds on a VM, as much as a small network's half of a phase.

#include <atomic>
#include <cstdint>
#include <thread>

namespace navenv::agent {

class HelperThread {
 public:
  HelperThread();
  HelperThread(const HelperThread&) = delete;
  HelperThread& operator=(const HelperThread&) = delete;
  ~HelperThread();
  void start(void (*job)(void*), void* arg);
  void wait();

 private:
  void loop();
  void (*job_)(void*) = nullptr;
  void* arg_ = nullptr;
  std::atomic<std::uint64_t> started_{0};   // jobs handed over (the job, or quit, is published)
  std::atomic<std::uint64_t> finished_{0};  // jobs done
  bool quit_ = false;                       // published by started_
  std::thread thread_;
};

}  // namespace navenv::agent
