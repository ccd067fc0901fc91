#pragma once
/// @file server.hpp
/// The serving half of the protocol, independent of any environment: creates the segment,
/// accepts one client at a time, and hands each request to a Backend that writes its results
/// straight into the group's shared arrays. navenv-server plugs the vector env in.

#include <atomic>
#include <chrono>
#include <functional>
#include <stdexcept>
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
  /// Gives the group's envs the task streams of seed `seed` for their next reset (a
  /// reset_seeded request: reseed, then reset). Throws to refuse; the default refuses, for
  /// backends that have no seeds.
  virtual void reseed(const GroupArrays& g, std::uint64_t seed);
  /// A reset_some request: new episodes in the group's envs first + i whose ops[i] is
  /// ResetOp::reset, or ResetOp::reseed (reseeded from seeds[i] first); the other envs' rows
  /// are not written. ops and seeds are the server's own copies, checked (every op is a
  /// ResetOp). Throws to refuse, changing nothing; the default refuses.
  virtual void reset_some(const GroupArrays& g, const std::uint8_t* ops,
                          const std::uint64_t* seeds);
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

/// Exit status of a server whose segment was truncated under it (EX_IOERR of sysexits.h).
inline constexpr int kExitSegmentLost = 74;

/// The segment was truncated under the server: serve() cannot go on.
class SegmentLost : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Serves one segment. Nothing a client can write is trusted: the server keeps its own copy of
/// the header, group table and spec, and restores them (and empties the rings) before the next
/// session. A segment truncated under it is reported: SegmentLost from serve() when seen while
/// idle, otherwise a SIGBUS handler logs it to stderr and _exits with kExitSegmentLost.
class Server {
 public:
  /// Creates the segment. A live server on the name is refused (std::runtime_error naming
  /// its pid); a stale segment of a dead server is removed and logged.
  explicit Server(ServerOptions opts);
  /// Marks the segment closed, wakes the client, and removes the segment if the name still
  /// refers to it (a segment another server has put under the name stays); logs which.
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Serves clients until `stop` becomes true (checked at least every kSliceMs). Throws
  /// SegmentLost if the segment was truncated.
  void serve(Backend& backend, const std::atomic<bool>& stop);

  const std::string& name() const { return opts_.name; }
  int num_groups() const { return layout_.num_groups; }
  const GroupArrays& group(int g) const { return groups_[static_cast<std::size_t>(g)]; }
  const nlohmann::json& spec() const { return spec_; }
  std::uint64_t sessions() const;

 private:
  bool wait_for_client(const std::atomic<bool>& stop);
  void run_session(Backend& backend, const std::atomic<bool>& stop);
  Completion serve_request(Backend& backend, const Request& r);
  void end_session(const std::string& line, bool client_dead);
  bool push_completion(const Completion& c, const std::atomic<bool>& stop);
  void log(const std::string& line) const;
  bool restore_shared(bool log_repair);
  void idle_repair();
  void check_size() const;
  void reset_some(Backend& backend, std::size_t g);

  ServerOptions opts_;
  Layout layout_;
  nlohmann::json spec_;
  std::optional<Segment> seg_;
  std::vector<GroupArrays> groups_;
  std::vector<char> reset_done_;         // per group: reset in this session
  std::vector<std::uint8_t> reset_ops_;  // reset_some's private copy of a group's inputs
  std::vector<std::uint64_t> reset_seeds_;
  int client_pid_ = 0;
  std::uint64_t client_start_ = 0;
  // The server's own copies of what no client may change in the segment.
  int pid_ = 0;
  std::uint64_t start_time_ = 0;
  std::string spec_text_;
  // sessions() may be read from another thread (tests, a supervisor) while serve() runs.
  std::atomic<std::uint64_t> sessions_{0};
  std::uint64_t completed_ = 0;
  int bus_slot_ = -1;  // registration with the SIGBUS handler
};

}  // namespace navenv::protocol
