#include "navenv/train/ranks.hpp"

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <stdexcept>

namespace navenv::train {

namespace fs = std::filesystem;

std::string host_name() {
  char h[256] = {};
  if (::gethostname(h, sizeof h - 1) != 0) return "host";
  std::string s;
  for (char ch : std::string(h)) {
    const bool ok =
        std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-';
    s += ok ? ch : '_';
  }
  return s.empty() ? "host" : s.substr(0, 64);
}

std::string server_name_for_rank(const std::string& given, const agent::Collective& comm) {
  const std::string key = "{rank}";
  const auto at = given.find(key);
  if (at == std::string::npos) {
    if (comm.size() > 1)
      throw std::runtime_error("--server " + given + ": the " + std::to_string(comm.size()) +
                               " ranks need a server each; put {rank} in the name (--server " +
                               given + "-{rank} attaches rank r to " + given + "-r)");
    return given;
  }
  std::string name = given;
  name.replace(at, key.size(), std::to_string(comm.rank()));
  return name;
}

std::string spawned_server_name(const agent::Collective& comm) {
  if (comm.size() == 1) return "train-" + std::to_string(::getpid());
  return "train-" + host_name() + "-" + std::to_string(::getpid()) + "-r" +
         std::to_string(comm.rank());
}

fs::path rank_files_dir(const fs::path& out, const agent::Collective& comm) {
  if (comm.rank() == 0) return out;
  const char* tmp = std::getenv("TMPDIR");
  return fs::path(tmp && *tmp ? tmp : "/tmp") /
         ("navenv-train-" + host_name() + "-" + std::to_string(::getpid()) + "-r" +
          std::to_string(comm.rank()));
}

void merge_over_ranks(EpisodeStats& e, agent::Collective& comm, bool& stop) {
  if (comm.size() == 1) return;
  double v[] = {static_cast<double>(e.episodes),
                static_cast<double>(e.success),
                static_cast<double>(e.collision),
                static_cast<double>(e.timeout),
                e.ret,
                e.cost,
                e.length,
                e.min_clearance,
                e.success_min_clearance,
                stop ? 1.0 : 0.0};
  comm.sum(v, std::size(v));
  e.episodes = std::lround(v[0]);
  e.success = std::lround(v[1]);
  e.collision = std::lround(v[2]);
  e.timeout = std::lround(v[3]);
  e.ret = v[4];
  e.cost = v[5];
  e.length = v[6];
  e.min_clearance = v[7];
  e.success_min_clearance = v[8];
  stop = v[9] > 0;
}

}  // namespace navenv::train
