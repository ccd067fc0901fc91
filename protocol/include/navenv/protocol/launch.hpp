#pragma once
/// @file launch.hpp
/// Starting navenv-server as a child process: the one place that knows its command line. Used
/// by navenv-train, navenv-shm-bench, navenv-soak, the tests and Python's navenv.spawn_server.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "navenv/util/child_process.hpp"

namespace navenv::protocol {

/// navenv-server's flags. An unset optional leaves its flag out: the server's default applies
/// (navenv-server --help lists them).
struct ServerFlags {
  std::string name;     ///< --name (required)
  std::string dataset;  ///< --dataset (required)
  std::optional<std::string> split, order, autoreset;
  std::optional<int> num_envs, groups;
  std::optional<std::uint64_t> seed;
  std::optional<std::string> config;  ///< --config: an env config JSON file
  std::optional<int> threads, cpu, spin_us;
};

/// The command line after the program's name, flags in the order of ServerFlags.
/// Throws std::invalid_argument if name or dataset is empty.
std::vector<std::string> server_args(const ServerFlags& flags);

/// The navenv-server to run: `given` when not empty (it must exist; `flag` names it in the
/// error), else the one beside the running program.
std::string server_binary(const std::string& given = "", const std::string& flag = "--server-bin");

/// Starts `binary` with server_args(flags) as a child of the calling thread.
ChildProcess launch_server(const std::string& binary, const ServerFlags& flags,
                           const SpawnOptions& options = {});

/// A navenv-server child of this process, stopped when this is destroyed. A server that did not
/// exit cleanly may have left its segment; the segment is removed then (only if that server
/// created it: the name is ours).
class ServerChild {
 public:
  /// No server.
  ServerChild() = default;
  /// Starts `binary` with server_args(flags) as a child of the calling thread.
  ServerChild(const std::string& binary, const ServerFlags& flags,
              const SpawnOptions& options = {});
  ServerChild(ServerChild&&) noexcept = default;
  ServerChild& operator=(ServerChild&&) noexcept = default;
  /// stop(), its errors swallowed.
  ~ServerChild();

  bool started() const { return child_.pid() > 0; }
  const std::string& name() const { return name_; }
  pid_t pid() const { return child_.pid(); }
  ChildProcess& process() { return child_; }
  /// SIGCONT (a stopped server would not see the SIGTERM), then ChildProcess::stop(timeout);
  /// removes the segment unless the server exited with 0. At once if it had already ended.
  ExitStatus stop(std::chrono::milliseconds timeout = std::chrono::seconds(5));

 private:
  std::string name_;
  ChildProcess child_;
};

/// Calls `connect()` until it returns, while `child` (a server just launched) starts; throws
/// std::runtime_error naming `log` as soon as the child has exited, or with connect()'s last
/// error after `give_up_s` seconds. connect() should itself wait about a second per try.
template <class Connect>
auto connect_when_ready(ChildProcess& child, const std::string& log, double give_up_s,
                        Connect&& connect) -> decltype(connect()) {
  const auto t0 = std::chrono::steady_clock::now();
  while (true) {
    if (const auto status = child.try_wait())
      throw std::runtime_error("navenv-server " + status->text() +
                               " before accepting the client; see " + log);
    try {
      return connect();
    } catch (const std::exception& e) {
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >
          give_up_s) {
        char limit[32];
        std::snprintf(limit, sizeof limit, "%g", give_up_s);
        throw std::runtime_error(std::string("navenv-server did not accept the client within ") +
                                 limit + " s: " + e.what());
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
}

}  // namespace navenv::protocol
