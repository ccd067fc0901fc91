#pragma once
// A second thread that runs one job at a time for its owner: start(), then wait(). The thread
// starts in the constructor, so it keeps the CPU mask its creator had then.

#include <condition_variable>
#include <mutex>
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
  std::mutex m_;
  std::condition_variable cv_;
  void (*job_)(void*) = nullptr;
  void* arg_ = nullptr;
  bool busy_ = false, quit_ = false;
  std::thread thread_;
};

}  // namespace navenv::agent
