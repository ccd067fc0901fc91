#include "navenv/protocol/launch.hpp"

#include <signal.h>

#include <filesystem>

#include "navenv/protocol/segment.hpp"

namespace navenv::protocol {

std::vector<std::string> server_args(const ServerFlags& f) {
  if (f.name.empty()) throw std::invalid_argument("navenv-server needs a --name");
  if (f.dataset.empty()) throw std::invalid_argument("navenv-server needs a --dataset");
  std::vector<std::string> a{"--name", f.name, "--dataset", f.dataset};
  auto text = [&a](const char* flag, const std::optional<std::string>& v) {
    if (v) a.insert(a.end(), {flag, *v});
  };
  auto number = [&a](const char* flag, const auto& v) {
    if (v) a.insert(a.end(), {flag, std::to_string(*v)});
  };
  text("--split", f.split);
  text("--order", f.order);
  text("--autoreset", f.autoreset);
  number("--num-envs", f.num_envs);
  number("--groups", f.groups);
  number("--seed", f.seed);
  text("--config", f.config);
  number("--threads", f.threads);
  number("--cpu", f.cpu);
  number("--spin-us", f.spin_us);
  return a;
}

std::string server_binary(const std::string& given, const std::string& flag) {
  namespace fs = std::filesystem;
  if (!given.empty()) {
    if (!fs::exists(given)) throw std::runtime_error(flag + " " + given + ": no such file");
    return given;
  }
  const fs::path p = fs::path(program_dir()) / "navenv-server";
  if (fs::exists(p)) return fs::canonical(p).string();
  throw std::runtime_error("navenv-server not found in " + program_dir() + " (build it, or give " +
                           flag + ")");
}

ChildProcess launch_server(const std::string& binary, const ServerFlags& flags,
                           const SpawnOptions& options) {
  return ChildProcess::spawn(binary, server_args(flags), options);
}

ServerChild::ServerChild(const std::string& binary, const ServerFlags& flags,
                         const SpawnOptions& options)
    : name_(flags.name), child_(launch_server(binary, flags, options)) {}

ServerChild::~ServerChild() {
  try {
    if (started() && child_.owned()) stop();
  } catch (...) {  // a destructor cannot report; the server was at least signalled
  }
}

ExitStatus ServerChild::stop(std::chrono::milliseconds timeout) {
  child_.signal(SIGCONT);
  const ExitStatus status = child_.stop(timeout);
  if (!status.exited() || status.exit_status() != 0)
    Segment::remove_if_server(name_, static_cast<int>(child_.pid()));
  return status;
}

}  // namespace navenv::protocol
