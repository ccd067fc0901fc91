#pragma once
/// @file server.hpp
/// The serving half of the protocol, independent of any environment: creates the segment,
/// accepts one client at a time, and hands each request to a Backend that writes its results
/// straight into the group's shared arrays. navenv-server plugs the vector env in.

#include <atomic>
#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/protocol/layout.hpp"
#include "navenv/protocol/segment.hpp"

namespace navenv::protocol {

/// What a server serves. Both calls run on the serving thread, one at a time.
class Backend {
 public:
  virtual ~Backend() = default;
  /// Starts new episodes in the group's envs and writes obs, env_id, task_id, ... into `g`.
  virtual void reset(const GroupArrays& g) = 0;
  /// Steps the group's envs with g.actions. Throws (std::exception) to refuse the request:
  /// the message goes to the client, and the backend must have changed nothing.
  virtual void step(const GroupArrays& g) = 0;
};

struct ServerOptions {
  std::string name;  ///< segment name (server NAME -> /dev/shm/navenv-NAME)
  int num_envs = 1;
  int num_groups = 1;
  int obs_dim = 0;
  int action_dim = 0;
  /// Env part of the spec (bounds, field names, dataset, config, seed, ...); the server adds
  /// protocol, num_envs, groups and layout.
  nlohmann::json env_spec = nlohmann::json::object();
  std::chrono::nanoseconds spin{std::chrono::microseconds(100)};  ///< busy-wait before sleeping
  /// One line per event (session begin/end, errors, reclaimed segment). Default: stderr.
  std::function<void(const std::string&)> log;
};

class Server {
 public:
  /// Creates the segment. A live server on the name is refused (std::runtime_error naming
  /// its pid); a stale segment of a dead server is removed and logged.
  explicit Server(ServerOptions opts);
  ~Server();  ///< marks the segment closed, wakes the client, removes the segment
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Serves clients until `stop` becomes true (checked at least every kSliceMs).
  void serve(Backend& backend, const std::atomic<bool>& stop);

  const std::string& name() const { return opts_.name; }
  int num_groups() const { return layout_.num_groups; }
  const GroupArrays& group(int g) const { return groups_[static_cast<std::size_t>(g)]; }
  const nlohmann::json& spec() const { return spec_; }
  std::uint64_t sessions() const;

 private:
  bool wait_for_client(const std::atomic<bool>& stop);
  void run_session(Backend& backend, const std::atomic<bool>& stop);
  void end_session(const std::string& line, bool client_dead);
  bool push_completion(const Completion& c, const std::atomic<bool>& stop);
  void log(const std::string& line) const;

  ServerOptions opts_;
  Layout layout_;
  nlohmann::json spec_;
  std::optional<Segment> seg_;
  std::vector<GroupArrays> groups_;
  std::vector<char> reset_done_;  // per group: reset in this session
  int client_pid_ = 0;
  std::uint64_t client_start_ = 0;
};

}  // namespace navenv::protocol
