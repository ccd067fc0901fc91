#pragma once
/// @file client.hpp
/// The learner's half: connect to a server by name, read its spec, reset, submit groups and
/// collect them, reading and writing the shared arrays in place through GroupArrays.

#include <chrono>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/protocol/layout.hpp"
#include "navenv/protocol/segment.hpp"
#include "navenv/util/process_owner.hpp"

namespace navenv::protocol {

/// The server is gone, shut down, incompatible or did not answer in time. The text names the
/// server: "navenv server 'NAME' (pid 1234) died".
class ServerError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The server refused one request (bad action, bad group); the session goes on and the
/// group's outputs are unchanged.
class RequestError : public std::runtime_error {
 public:
  RequestError(const std::string& what, int group) : std::runtime_error(what), group_(group) {}
  int group() const { return group_; }

 private:
  int group_;
};

struct ClientOptions {
  /// Wait for the server to appear, and for a slot that a dead or departing client held to be
  /// freed (a live attached client is refused at once).
  std::chrono::milliseconds connect_timeout{5000};
  std::chrono::milliseconds request_timeout{30000};  ///< longest wait for one completion
  std::chrono::nanoseconds spin{std::chrono::microseconds(100)};  ///< busy-wait before sleeping
  /// Called in every wait (connecting, a full request ring, collect, close) at least every
  /// kSliceMs; it may throw to give the wait up (the Python bindings raise KeyboardInterrupt on
  /// Ctrl-C). The exception goes on to the caller, and the client is then treated as after a
  /// timeout: close() ends the session without waiting again.
  std::function<void()> interrupt;
};

class Client {
 public:
  /// Connects to server `name`. Throws ServerError if there is none within the timeout, it
  /// speaks another protocol version or layout (both named), it is dead, its segment is
  /// corrupt (every size and offset is checked against the segment's size), or another client
  /// is attached (naming its pid). A slot held by a dead client, or by a live pid that never
  /// announced itself (the server frees it after a second), is waited for.
  ///
  /// The session is the connecting process's. In a fork()ed child every request, collect and
  /// close throws std::logic_error (check_owner), and the destructor only unmaps the segment:
  /// the child neither writes to it nor ends the parent's session.
  explicit Client(const std::string& name, ClientOptions opts = {});
  ~Client();  ///< close() (in a forked child: only unmaps)
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  const std::string& name() const { return name_; }
  int server_pid() const { return server_pid_; }
  /// The server's spec: obs/action dims and bounds, field names, groups, dataset, config, seed.
  const nlohmann::json& spec() const { return spec_; }
  int num_envs() const { return num_envs_; }
  int num_groups() const { return static_cast<int>(views_.size()); }
  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }

  /// Views of group g's shared arrays. Write actions before submit_step; read outputs after
  /// the group's completion was collected.
  const GroupArrays& group(int g) const { return views_.at(static_cast<std::size_t>(g)); }

  /// Queues a step of group g with the actions in group(g).actions. One request per group in
  /// flight (std::logic_error otherwise).
  void submit_step(int g);
  /// Queues a reset of group g (new episodes in all its envs).
  void submit_reset(int g);
  /// Queues a seeded reset of group g: its envs get the task streams a server started with
  /// --seed `seed` gives them, then new episodes (protocol version 2).
  void submit_reset(int g, std::uint64_t seed);
  /// Queues a partial reset of group g (protocol version 3): its envs whose group(g).reset_op
  /// is ResetOp::reset get new episodes, those with ResetOp::reseed are reseeded from
  /// group(g).reset_seed first (VecEnv::seed_env), the rest keep running and their rows are
  /// not written.
  void submit_reset_some(int g);
  /// Waits for the next completed group and returns its index. Throws RequestError if the
  /// server refused that request, ServerError if the server died or timed out.
  int collect();
  /// Like collect() without waiting: nullopt when nothing has completed yet.
  std::optional<int> try_collect();
  bool in_flight(int g) const { return in_flight_.at(static_cast<std::size_t>(g)) != 0; }
  int pending() const { return pending_; }

  /// Resets every group and waits for all of them.
  void reset();
  /// Seeded resets of every group (submit_reset(g, seed)), waiting for all of them.
  void reset(std::uint64_t seed);
  /// submit_reset_some of every group with a nonzero reset_op (ops already written), waiting
  /// for all of them.
  void reset_some();
  /// Steps every group (actions already written) and waits for all of them.
  void step();

  /// Ends the session (the server then accepts the next client) and waits, up to the request
  /// timeout, for the server to free the slot; after a timed-out request it does not wait
  /// again. Idempotent.
  void close();

  /// Low level, for tests and tools: pushes a request without the checks of submit_*.
  void send_raw(const Request& r);

  /// Throws std::logic_error in a fork()ed child of the connecting process: "this client of
  /// navenv server 'NAME' was made by pid P; a forked child (pid C) cannot use it: ...". Call it
  /// before writing into group() arrays.
  void check_owner() const;

 private:
  void poll_interrupt();
  void collect_all();
  [[noreturn]] void fail(const std::string& what) const;
  void check_server() const;
  std::string check_layout();
  // Connecting: one attempt at a time, each step saying whether to attach, retry or fail.
  using clock_type = std::chrono::steady_clock;
  struct Attempt;
  Attempt try_attach(clock_type::time_point deadline, clock_type::time_point& first_mismatch);
  Attempt open_segment();
  Attempt check_created();
  Attempt check_version(clock_type::time_point deadline,
                        clock_type::time_point& first_mismatch) const;
  Attempt check_running(clock_type::time_point deadline) const;
  Attempt claim_slot();
  [[noreturn]] void give_up(const Attempt& last);
  void map_session();
  std::string who() const;
  void push(const Request& r);
  void submit(int g, RequestKind kind, std::uint64_t seed);
  int take(const Completion& c);

  std::string name_;
  ClientOptions opts_;
  std::optional<Segment> seg_;
  Layout layout_;  // checked against the segment's size at connect; the header is not re-read
  RequestRing* requests_ = nullptr;
  CompletionRing* completions_ = nullptr;
  nlohmann::json spec_;
  int server_pid_ = 0;
  std::uint64_t server_start_ = 0;
  int attached_pid_ = 0;  // this process's pid as written into the slot
  int num_envs_ = 0, obs_dim_ = 0, action_dim_ = 0;
  std::vector<GroupArrays> views_;
  std::vector<char> in_flight_;
  int pending_ = 0;
  std::uint64_t seq_ = 0;
  bool closed_ = false;
  bool unresponsive_ = false;  // a wait for the server timed out or was interrupted
  ProcessOwner owner_;
};

}  // namespace navenv::protocol
