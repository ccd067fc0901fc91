// navenv-soak: a long run of navenv-server and one client, to show that nothing leaks or is
// lost. It starts a server child, drives it with uniform random actions for --steps env steps
// (autoresets, a fresh client every --reconnect-every steps), samples both processes' RSS and
// open fds, and accounts for every request (the header's completed counter and the server's own
// per-session counts) and every episode (outcome field, done flags, episode lengths).
#include <dirent.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "navenv/env/episode_stats.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/launch.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/util/child_process.hpp"
#include "navenv/util/cli.hpp"
#include "navenv/util/load_average.hpp"
#include "navenv/util/rng.hpp"

namespace {

namespace proto = navenv::protocol;
using clock_type = std::chrono::steady_clock;

struct Options {
  std::string dataset, config;
  long long steps = 100'000'000;
  long long reconnect_every = 10'000'000;
  long long sample_every = 0;  // 0: steps / 50
  int num_envs = 64, groups = 2, server_cpu = -1, client_cpu = -1, spin_us = 100;
  std::uint64_t seed = 0;
  double max_rss_growth_mb = 20.0;
  bool json = false;
};

// VmRSS of a process [kB]; -1 if it cannot be read.
long long rss_kb(int pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stoll(line.substr(6));
  return -1;
}

// Open fds of a process; -1 if /proc/PID/fd cannot be listed. Our own listing's fd is not
// counted.
int fd_count(int pid) {
  DIR* d = ::opendir(("/proc/" + std::to_string(pid) + "/fd").c_str());
  if (!d) return -1;
  int n = 0;
  while (const dirent* e = ::readdir(d))
    if (e->d_name[0] != '.') ++n;
  ::closedir(d);
  return pid == static_cast<int>(::getpid()) ? n - 1 : n;
}

struct Sample {
  long long steps;
  double seconds;
  long long client_rss_kb, server_rss_kb;
  int client_fds, server_fds;
};

// Per-session request counts from the server's log lines "session N ended: ... (client pid P,
// R requests)".
std::vector<long long> session_requests(const std::string& log) {
  std::ifstream f(log);
  std::vector<long long> out;
  std::string line;
  while (std::getline(f, line)) {
    const std::size_t pid = line.rfind("(client pid ");
    if (line.find(": session ") == std::string::npos ||
        line.find(" ended: ") == std::string::npos || pid == std::string::npos)
      continue;
    const std::size_t comma = line.find(", ", pid);
    const std::size_t end = line.find(" requests)", pid);
    if (comma == std::string::npos || end == std::string::npos || end <= comma + 2) continue;
    out.push_back(std::stoll(line.substr(comma + 2, end - comma - 2)));
  }
  return out;
}

int run(const Options& o) {
  const std::string name = "soak-" + std::to_string(::getpid());
  char log_template[] = "/tmp/navenv-soak-server-XXXXXX";
  const int log_fd = ::mkstemp(log_template);
  if (log_fd < 0) throw std::runtime_error("cannot create a log file in /tmp");
  ::close(log_fd);
  const std::string log = log_template;
  struct RemoveOnExit {
    std::string path;
    ~RemoveOnExit() { std::remove(path.c_str()); }
  } remove_log{log};
  proto::ServerFlags flags;
  flags.name = name;
  flags.dataset = o.dataset;
  flags.num_envs = o.num_envs;
  flags.groups = o.groups;
  flags.seed = o.seed;
  flags.cpu = o.server_cpu;
  flags.spin_us = o.spin_us;
  if (!o.config.empty()) flags.config = o.config;
  navenv::SpawnOptions so;
  so.log_file = log;
  navenv::ChildProcess server = proto::launch_server(proto::server_binary(), flags, so);
  const int server_pid = static_cast<int>(server.pid());
  navenv::pin_this_thread(o.client_cpu);

  proto::ClientOptions co;
  co.connect_timeout = std::chrono::milliseconds(30000);
  co.spin = std::chrono::microseconds(o.spin_us);
  // A second mapping of the segment, held for the whole run: the header's completed counter
  // survives the sessions.
  std::optional<proto::Segment> seg;
  std::optional<proto::Client> client;
  client.emplace(name, co);
  seg = proto::Segment::open(name);
  if (!seg) throw std::runtime_error("segment " + proto::shm_path(name) + " vanished");
  const std::vector<double> low = client->spec().at("action_low").get<std::vector<double>>();
  const std::vector<double> high = client->spec().at("action_high").get<std::vector<double>>();
  const int n = client->num_envs(), groups = client->num_groups(), adim = client->action_dim();
  if (static_cast<int>(low.size()) != adim || static_cast<int>(high.size()) != adim)
    throw std::runtime_error("server spec: action bounds do not have action_dim entries");

  navenv::Rng rng(o.seed, 0x50A6);
  const long long sample_every = o.sample_every > 0 ? o.sample_every : std::max(1LL, o.steps / 50);
  const auto t0 = clock_type::now();
  std::vector<Sample> samples;
  auto sample = [&](long long steps) {
    samples.push_back({steps, std::chrono::duration<double>(clock_type::now() - t0).count(),
                       rss_kb(static_cast<int>(::getpid())), rss_kb(server_pid),
                       fd_count(static_cast<int>(::getpid())), fd_count(server_pid)});
    const Sample& s = samples.back();
    std::fprintf(stderr,
                 "soak: %lld / %lld steps (%.0f steps/s); RSS client %lld kB, server %lld kB; "
                 "fds client %d, server %d\n",
                 s.steps, o.steps, s.seconds > 0 ? static_cast<double>(s.steps) / s.seconds : 0.0,
                 s.client_rss_kb, s.server_rss_kb, s.client_fds, s.server_fds);
  };

  // Accounting. Requests: sent by us, completed per the header, completed per the server's log.
  long long steps = 0, requests_sent = 0, sessions = 0;
  const std::uint64_t completed0 = seg->header().completed.load(std::memory_order_acquire);
  // Episodes, counted two ways: rows with done flags and rows with an outcome; and steps, the
  // client's own count per env against the env's episode_length of every episode that ended.
  long long episodes_done = 0, length_mismatches = 0, env_id_mismatches = 0;
  long long steps_in_ended = 0, steps_abandoned = 0;
  navenv::EpisodeStats by_outcome;  // the rows whose outcome field says an episode ended
  std::vector<long long> in_episode(static_cast<std::size_t>(n), 0);
  long long next_sample = sample_every;

  auto fill = [&](int g) {
    const navenv::GroupArrays& v = client->group(g);
    for (int i = 0; i < v.count * adim; ++i) {
      const auto k = static_cast<std::size_t>(i % adim);
      v.actions[i] = static_cast<float>(rng.uniform(low[k], high[k]));
    }
  };
  auto account = [&](int g) {
    const navenv::GroupArrays& v = client->group(g);
    by_outcome.add(v);
    for (int i = 0; i < v.count; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const auto e = static_cast<std::size_t>(v.first + i);
      env_id_mismatches += v.out.env_id[u] != v.first + i;
      ++in_episode[e];
      const bool done = v.out.terminated[u] || v.out.truncated[u];
      if (!done) continue;
      ++episodes_done;
      length_mismatches += v.out.episode_length[u] != in_episode[e];
      steps_in_ended += v.out.episode_length[u];
      in_episode[e] = 0;
    }
  };

  sample(0);
  while (true) {
    ++sessions;
    client->reset();
    requests_sent += groups;
    for (auto& c : in_episode) steps_abandoned += c, c = 0;
    const long long session_end = std::min(o.steps, steps + o.reconnect_every);
    long long submitted = steps;
    for (int g = 0; g < groups && submitted < session_end; ++g) {
      fill(g);
      client->submit_step(g);
      ++requests_sent;
      submitted += client->group(g).count;
    }
    while (client->pending() > 0) {
      const int g = client->collect();
      account(g);
      steps += client->group(g).count;
      if (steps >= next_sample) {
        sample(steps);
        next_sample += sample_every;
      }
      if (submitted < session_end) {
        fill(g);
        client->submit_step(g);
        ++requests_sent;
        submitted += client->group(g).count;
      }
    }
    client->close();
    client.reset();
    if (steps >= o.steps) break;
    client.emplace(name, co);
  }
  for (auto& c : in_episode) steps_abandoned += c, c = 0;
  const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
  const auto completed =
      static_cast<long long>(seg->header().completed.load(std::memory_order_acquire) - completed0);
  if (samples.back().steps != steps) sample(steps);
  seg.reset();

  const navenv::ExitStatus st = server.stop(std::chrono::seconds(10));
  // A killed server leaves its segment; only its own is removed.
  if (st.signaled() && st.signal() == SIGKILL) proto::Segment::remove_if_server(name, server_pid);
  const std::vector<long long> per_session = session_requests(log);
  long long logged = 0;
  for (long long r : per_session) logged += r;

  // Growth from the first sample after warm-up (buffers touched, pages faulted in) to the end.
  const Sample& base = samples.size() > 1 ? samples[1] : samples[0];
  const Sample& last = samples.back();
  long long client_max = 0, server_max = 0;
  for (const Sample& s : samples) {
    client_max = std::max(client_max, s.client_rss_kb);
    server_max = std::max(server_max, s.server_rss_kb);
  }
  const long long client_growth = last.client_rss_kb - base.client_rss_kb;
  const long long server_growth = last.server_rss_kb - base.server_rss_kb;
  const int client_fd_growth = last.client_fds - samples[0].client_fds;
  const int server_fd_growth = last.server_fds - samples[0].server_fds;
  const long long lost = requests_sent - completed;
  const long long bound_kb = static_cast<long long>(o.max_rss_growth_mb * 1024.0);
  std::vector<std::string> problems;
  if (st.code() != 0) problems.push_back("navenv-server " + st.text());
  if (lost != 0) problems.push_back(std::to_string(lost) + " requests without a completion");
  if (static_cast<long long>(per_session.size()) != sessions || logged != requests_sent)
    problems.push_back("the server logged " + std::to_string(per_session.size()) +
                       " sessions with " + std::to_string(logged) + " requests, the client sent " +
                       std::to_string(requests_sent) + " in " + std::to_string(sessions));
  if (episodes_done != by_outcome.episodes)
    problems.push_back(std::to_string(episodes_done) + " episodes ended by the done flags, " +
                       std::to_string(by_outcome.episodes) + " by the outcome field");
  if (by_outcome.success + by_outcome.collision + by_outcome.timeout != by_outcome.episodes)
    problems.push_back(std::to_string(by_outcome.episodes - by_outcome.success -
                                      by_outcome.collision - by_outcome.timeout) +
                       " episodes with an outcome that is none of success, collision, timeout");
  if (length_mismatches != 0)
    problems.push_back(std::to_string(length_mismatches) +
                       " episodes whose episode_length differs from the steps the client counted");
  if (env_id_mismatches != 0)
    problems.push_back(std::to_string(env_id_mismatches) + " rows with a wrong env_id");
  if (steps_in_ended + steps_abandoned != steps)
    problems.push_back("steps in ended episodes (" + std::to_string(steps_in_ended) +
                       ") + abandoned at reconnects (" + std::to_string(steps_abandoned) +
                       ") != steps (" + std::to_string(steps) + ")");
  if (client_fd_growth != 0 || server_fd_growth != 0)
    problems.push_back("open fds grew by " + std::to_string(client_fd_growth) + " (client), " +
                       std::to_string(server_fd_growth) + " (server)");
  if (client_growth > bound_kb || server_growth > bound_kb)
    problems.push_back("RSS grew by " + std::to_string(client_growth) + " kB (client), " +
                       std::to_string(server_growth) + " kB (server), bound " +
                       std::to_string(bound_kb) + " kB");

  nlohmann::json js = nlohmann::json::array();
  for (const Sample& s : samples)
    js.push_back({{"steps", s.steps},
                  {"seconds", s.seconds},
                  {"client_rss_kb", s.client_rss_kb},
                  {"server_rss_kb", s.server_rss_kb},
                  {"client_fds", s.client_fds},
                  {"server_fds", s.server_fds}});
  const nlohmann::json j{
      {"soak", "shm"},
      {"dataset", o.dataset},
      {"num_envs", n},
      {"groups", groups},
      {"steps", steps},
      {"reconnect_every", o.reconnect_every},
      {"sessions", sessions},
      {"seconds", seconds},
      {"steps_per_second", static_cast<double>(steps) / seconds},
      {"server_cpu", o.server_cpu},
      {"client_cpu", o.client_cpu},
      {"load_average", navenv::load_average()},
      {"requests_sent", requests_sent},
      {"requests_completed", completed},
      {"requests_logged_by_server", logged},
      {"lost_completions", lost},
      {"episodes", episodes_done},
      {"episodes_by_outcome", by_outcome.episodes},
      {"outcomes",
       {{"success", by_outcome.success},
        {"collision", by_outcome.collision},
        {"timeout", by_outcome.timeout}}},
      {"episode_length_mismatches", length_mismatches},
      {"steps_in_ended_episodes", steps_in_ended},
      {"steps_abandoned_at_reconnect", steps_abandoned},
      {"rss_growth_kb", {{"client", client_growth}, {"server", server_growth}}},
      {"rss_max_kb", {{"client", client_max}, {"server", server_max}}},
      {"fd_growth", {{"client", client_fd_growth}, {"server", server_fd_growth}}},
      {"max_rss_growth_kb", bound_kb},
      {"server_exit", st.text()},
      {"ok", problems.empty()},
      {"problems", problems},
      {"samples", js}};
  if (o.json) std::cout << j.dump() << '\n';
  std::fprintf(stderr,
               "soak: %lld steps in %lld sessions, %.0f s (%.0f steps/s): %lld requests, %lld "
               "completed; %lld episodes (%lld success, %lld collision, %lld timeout); RSS growth "
               "client %lld kB, server %lld kB; fd growth client %d, server %d: %s\n",
               steps, sessions, seconds, static_cast<double>(steps) / seconds, requests_sent,
               completed, episodes_done, static_cast<long long>(by_outcome.success),
               static_cast<long long>(by_outcome.collision),
               static_cast<long long>(by_outcome.timeout), client_growth, server_growth,
               client_fd_growth, server_fd_growth, problems.empty() ? "OK" : "FAILED");
  for (const std::string& p : problems) std::fprintf(stderr, "soak: FAILED: %s\n", p.c_str());
  return problems.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "navenv-soak: runs navenv-server and one client with random actions for many steps, with "
      "autoresets and periodic reconnects; samples both processes' RSS and open fds, accounts "
      "for every completion and episode, and exits 1 if anything grew or was lost"};
  Options o;
  app.add_option("--dataset", o.dataset, "dataset JSON (e.g. datasets/safety.json)")
      ->required()
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--config", o.config, "env config JSON")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--steps", o.steps, "env steps in total")
      ->check(navenv::cli::integer(1LL, 1LL << 50))
      ->capture_default_str();
  app.add_option("--reconnect-every", o.reconnect_every,
                 "env steps per client session (a new client connects after each)")
      ->check(navenv::cli::integer(1LL, 1LL << 50))
      ->capture_default_str();
  app.add_option("--sample-every", o.sample_every, "env steps between RSS/fd samples (0: steps/50)")
      ->check(navenv::cli::integer(0LL, 1LL << 50))
      ->capture_default_str();
  app.add_option("--num-envs", o.num_envs, "envs served")
      ->check(navenv::cli::integer(1, 1 << 16))
      ->capture_default_str();
  app.add_option("--groups", o.groups, "groups in flight")
      ->check(navenv::cli::integer(1, proto::kMaxGroups))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the envs and the actions")
      ->check(navenv::cli::unsigned_integer())
      ->capture_default_str();
  app.add_option("--server-cpu", o.server_cpu, "pin the server to this CPU (-1: no pinning)")
      ->check(navenv::cli::cpu(true))
      ->capture_default_str();
  app.add_option("--client-cpu", o.client_cpu, "pin the client to this CPU (-1: no pinning)")
      ->check(navenv::cli::cpu(true))
      ->capture_default_str();
  app.add_option("--spin-us", o.spin_us, "busy-wait of server and client before sleeping")
      ->check(navenv::cli::integer(0, 1000000))
      ->capture_default_str();
  app.add_option("--max-rss-growth-mb", o.max_rss_growth_mb,
                 "largest RSS growth of either process that passes [MB]")
      ->check(navenv::cli::range(0.0, 1e6))
      ->capture_default_str();
  app.add_flag("--json", o.json, "print one JSON object (samples and verdict) on stdout");
  if (const auto code = navenv::cli::parse(app, argc, argv)) return *code;
  try {
    if (o.groups > o.num_envs)
      throw std::invalid_argument("--groups " + std::to_string(o.groups) + " exceeds --num-envs " +
                                  std::to_string(o.num_envs));
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-soak: %s\n", e.what());
    return 1;
  }
}
