#include "helper_thread.hpp"

#include <cassert>

namespace navenv::agent {

HelperThread::HelperThread() {
  thread_ = std::thread([this] { loop(); });
}

HelperThread::~HelperThread() {
  {
    std::lock_guard<std::mutex> lk(m_);
    quit_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void HelperThread::start(void (*job)(void*), void* arg) {
  {
    std::lock_guard<std::mutex> lk(m_);
    assert(!busy_);
    job_ = job;
    arg_ = arg;
    busy_ = true;
  }
  cv_.notify_all();
}

void HelperThread::wait() {
  std::unique_lock<std::mutex> lk(m_);
  cv_.wait(lk, [this] { return !busy_; });
}

void HelperThread::loop() {
  std::unique_lock<std::mutex> lk(m_);
  for (;;) {
    cv_.wait(lk, [this] { return busy_ || quit_; });
    if (quit_) return;
    lk.unlock();
    job_(arg_);
    lk.lock();
    busy_ = false;
    cv_.notify_all();
  }
}

}  // namespace navenv::agent
