#pragma once
// Test helpers: unique segment names (with the test pid) and an in-process server thread
// serving the toy backend.

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "navenv/protocol/client.hpp"
#include "navenv/protocol/server.hpp"
#include "navenv/util/child_process.hpp"
#include "toy_backend.hpp"

namespace testing {

// Client options for tests: 3 s to connect, 10 s per request.
inline navenv::protocol::ClientOptions quick() {
  navenv::protocol::ClientOptions o;
  o.connect_timeout = std::chrono::milliseconds(3000);
  o.request_timeout = std::chrono::milliseconds(10000);
  return o;
}

inline std::string unique_name(const std::string& what) {
  static std::atomic<int> counter{0};
  return "test-" + what + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

inline bool shm_exists(const std::string& name) {
  return ::access(navenv::protocol::shm_path(name).c_str(), F_OK) == 0;
}

/// A pid that surely belongs to no process any more: a child that exited and was reaped.
inline int dead_pid() {
  navenv::ChildProcess child = navenv::ChildProcess::spawn("/bin/true", {});
  child.wait();
  return static_cast<int>(child.pid());
}

class ThreadServer {
 public:
  ThreadServer(const std::string& name, int num_envs, int num_groups, int episode_len = 5)
      : backend_(num_envs, episode_len) {
    navenv::protocol::ServerOptions o;
    o.name = name;
    o.num_envs = num_envs;
    o.num_groups = num_groups;
    o.obs_dim = toy::kObsDim;
    o.action_dim = toy::kActionDim;
    o.env_spec = {{"env", "toy"}, {"action_low", {-1.0, -1.0}}, {"action_high", {1.0, 1.0}}};
    o.log = [this](const std::string& s) {
      std::lock_guard<std::mutex> lock(mutex_);
      logs_.push_back(s);
    };
    server_ = std::make_unique<navenv::protocol::Server>(o);
    thread_ = std::thread([this] { server_->serve(backend_, stop_); });
  }
  ~ThreadServer() { shutdown(); }

  /// Stops serving and removes the segment.
  void shutdown() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    server_.reset();
  }

  std::vector<std::string> logs() {
    std::lock_guard<std::mutex> lock(mutex_);
    return logs_;
  }
  bool logged(const std::string& needle) {
    for (const auto& l : logs())
      if (l.find(needle) != std::string::npos) return true;
    return false;
  }
  navenv::protocol::Server& server() { return *server_; }
  /// The toy env; set its knobs before the request they affect (the ring orders the accesses).
  toy::Backend& backend() { return backend_; }

 private:
  toy::Backend backend_;
  std::atomic<bool> stop_{false};
  std::unique_ptr<navenv::protocol::Server> server_;
  std::thread thread_;
  std::mutex mutex_;
  std::vector<std::string> logs_;
};

}  // namespace testing
