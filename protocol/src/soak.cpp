#include "navenv/protocol/soak.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <optional>
#include <stdexcept>

#include "navenv/env/episode_stats.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/launch.hpp"
#include "navenv/protocol/segment.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/util/load_average.hpp"
#include "navenv/util/process_stats.hpp"
#include "navenv/util/rng.hpp"

namespace navenv::protocol {

namespace {

namespace proto = navenv::protocol;
using clock_type = std::chrono::steady_clock;
using Options = SoakOptions;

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

/// A temporary file, removed with this object.
struct TempFile {
  std::string path;
  explicit TempFile(const char* prefix) {
    std::string t = std::string("/tmp/") + prefix + "XXXXXX";
    const int fd = ::mkstemp(t.data());
    if (fd < 0) throw std::runtime_error("cannot create a log file in /tmp");
    ::close(fd);
    path = t;
  }
  ~TempFile() { std::remove(path.c_str()); }
};

/// What the client counted: requests, sessions, steps and episodes (two ways each).
struct Accounts {
  long long steps = 0, requests_sent = 0, sessions = 0;
  // Episodes by the done flags, and (by_outcome) by the rows whose outcome field says one ended;
  // steps: the client's own count per env against each ended episode's episode_length.
  long long episodes_done = 0, length_mismatches = 0, env_id_mismatches = 0;
  long long steps_in_ended = 0, steps_abandoned = 0;
  navenv::EpisodeStats by_outcome;
  std::vector<long long> in_episode;  // steps of each env's running episode

  void account(const navenv::GroupArrays& v) {
    by_outcome.add(v);
    for (int i = 0; i < v.count; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const auto e = static_cast<std::size_t>(v.first + i);
      env_id_mismatches += v.out.env_id[u] != v.first + i;
      ++in_episode[e];
      if (!v.out.terminated[u] && !v.out.truncated[u]) continue;
      ++episodes_done;
      length_mismatches += v.out.episode_length[u] != in_episode[e];
      steps_in_ended += v.out.episode_length[u];
      in_episode[e] = 0;
    }
  }
  /// A reconnect abandons the running episodes.
  void abandon_episodes() {
    for (auto& c : in_episode) steps_abandoned += c, c = 0;
  }
};

/// The soak: a server child and one client at a time, sampled and accounted for.
class Soak {
 public:
  explicit Soak(const Options& o)
      : o_(o),
        log_("navenv-soak-server-"),
        server_(proto::server_binary(), flags(o),
                [&] {
                  navenv::SpawnOptions so;
                  so.log_file = log_.path;
                  return so;
                }()),
        rng_(o.seed, 0x50A6) {
    navenv::pin_this_thread(o.client_cpu);
    co_.connect_timeout = std::chrono::milliseconds(30000);
    co_.spin = std::chrono::microseconds(o.spin_us);
    client_.emplace(server_.name(), co_);
    // A second mapping of the segment, held for the whole run: the header's completed counter
    // survives the sessions.
    seg_ = proto::Segment::open(server_.name());
    if (!seg_) throw std::runtime_error("segment " + proto::shm_path(server_.name()) + " vanished");
    low_ = client_->spec().at("action_low").get<std::vector<double>>();
    high_ = client_->spec().at("action_high").get<std::vector<double>>();
    n_ = client_->num_envs();
    groups_ = client_->num_groups();
    adim_ = client_->action_dim();
    if (static_cast<int>(low_.size()) != adim_ || static_cast<int>(high_.size()) != adim_)
      throw std::runtime_error("server spec: action bounds do not have action_dim entries");
    acc_.in_episode.assign(static_cast<std::size_t>(n_), 0);
    sample_every_ = o.sample_every > 0 ? o.sample_every : std::max(1LL, o.steps / 50);
  }

  /// Sessions of reconnect_every steps until o.steps; then the server is stopped.
  void run() {
    t0_ = clock_type::now();
    completed0_ = seg_->header().completed.load(std::memory_order_acquire);
    sample(0);
    long long next_sample = sample_every_;
    while (true) {
      session(next_sample);
      client_->close();
      client_.reset();
      if (acc_.steps >= o_.steps) break;
      client_.emplace(server_.name(), co_);
    }
    acc_.abandon_episodes();
    seconds_ = std::chrono::duration<double>(clock_type::now() - t0_).count();
    completed_ = static_cast<long long>(seg_->header().completed.load(std::memory_order_acquire) -
                                        completed0_);
    if (samples_.back().steps != acc_.steps) sample(acc_.steps);
    seg_.reset();
    server_exit_ = server_.stop(std::chrono::seconds(10));
    for (long long r : session_requests(log_.path)) per_session_.push_back(r);
  }

  /// The verdict and the figures: problems empty when nothing grew and nothing was lost.
  nlohmann::json report(std::vector<std::string>& problems) const;

 private:
  static proto::ServerFlags flags(const Options& o) {
    proto::ServerFlags f;
    f.name = "soak-" + std::to_string(::getpid());
    f.dataset = o.dataset;
    f.num_envs = o.num_envs;
    f.groups = o.groups;
    f.seed = o.seed;
    f.cpu = o.server_cpu;
    f.spin_us = o.spin_us;
    if (!o.config.empty()) f.config = o.config;
    return f;
  }

  void sample(long long steps) {
    const int me = static_cast<int>(::getpid()), server = static_cast<int>(server_.pid());
    samples_.push_back({steps, std::chrono::duration<double>(clock_type::now() - t0_).count(),
                        navenv::rss_kb(me), navenv::rss_kb(server), navenv::fd_count(me),
                        navenv::fd_count(server)});
    const Sample& s = samples_.back();
    std::fprintf(stderr,
                 "soak: %lld / %lld steps (%.0f steps/s); RSS client %lld kB, server %lld kB; "
                 "fds client %d, server %d\n",
                 s.steps, o_.steps, s.seconds > 0 ? static_cast<double>(s.steps) / s.seconds : 0.0,
                 s.client_rss_kb, s.server_rss_kb, s.client_fds, s.server_fds);
  }

  void fill(int g) {
    const navenv::GroupArrays& v = client_->group(g);
    for (int i = 0; i < v.count * adim_; ++i) {
      const auto k = static_cast<std::size_t>(i % adim_);
      v.actions[i] = static_cast<float>(rng_.uniform(low_[k], high_[k]));
    }
  }

  void submit(int g, long long& submitted) {
    fill(g);
    client_->submit_step(g);
    ++acc_.requests_sent;
    submitted += client_->group(g).count;
  }

  /// One client session: every group in flight until the session's steps are submitted.
  void session(long long& next_sample) {
    ++acc_.sessions;
    client_->reset();
    acc_.requests_sent += groups_;
    acc_.abandon_episodes();
    const long long session_end = std::min(o_.steps, acc_.steps + o_.reconnect_every);
    long long submitted = acc_.steps;
    for (int g = 0; g < groups_ && submitted < session_end; ++g) submit(g, submitted);
    while (client_->pending() > 0) {
      const int g = client_->collect();
      acc_.account(client_->group(g));
      acc_.steps += client_->group(g).count;
      if (acc_.steps >= next_sample) {
        sample(acc_.steps);
        next_sample += sample_every_;
      }
      if (submitted < session_end) submit(g, submitted);
    }
  }

  const Options& o_;
  TempFile log_;
  proto::ServerChild server_;
  proto::ClientOptions co_;
  std::optional<proto::Client> client_;
  std::optional<proto::Segment> seg_;
  std::vector<double> low_, high_;
  int n_ = 0, groups_ = 0, adim_ = 0;
  navenv::Rng rng_;
  long long sample_every_ = 1;
  clock_type::time_point t0_;
  std::uint64_t completed0_ = 0;
  Accounts acc_;
  std::vector<Sample> samples_;
  double seconds_ = 0;
  long long completed_ = 0;
  navenv::ExitStatus server_exit_{};
  std::vector<long long> per_session_;
};

nlohmann::json Soak::report(std::vector<std::string>& problems) const {
  const Accounts& a = acc_;
  long long logged = 0;
  for (long long r : per_session_) logged += r;
  // Growth from the first sample after warm-up (buffers touched, pages faulted in) to the end.
  const Sample& base = samples_.size() > 1 ? samples_[1] : samples_[0];
  const Sample& last = samples_.back();
  long long client_max = 0, server_max = 0;
  for (const Sample& s : samples_) {
    client_max = std::max(client_max, s.client_rss_kb);
    server_max = std::max(server_max, s.server_rss_kb);
  }
  const long long client_growth = last.client_rss_kb - base.client_rss_kb;
  const long long server_growth = last.server_rss_kb - base.server_rss_kb;
  const int client_fd_growth = last.client_fds - samples_[0].client_fds;
  const int server_fd_growth = last.server_fds - samples_[0].server_fds;
  const long long lost = a.requests_sent - completed_;
  const long long bound_kb = static_cast<long long>(o_.max_rss_growth_mb * 1024.0);
  const navenv::EpisodeStats& ep = a.by_outcome;
  if (server_exit_.code() != 0) problems.push_back("navenv-server " + server_exit_.text());
  if (lost != 0) problems.push_back(std::to_string(lost) + " requests without a completion");
  if (static_cast<long long>(per_session_.size()) != a.sessions || logged != a.requests_sent)
    problems.push_back("the server logged " + std::to_string(per_session_.size()) +
                       " sessions with " + std::to_string(logged) + " requests, the client sent " +
                       std::to_string(a.requests_sent) + " in " + std::to_string(a.sessions));
  if (a.episodes_done != ep.episodes)
    problems.push_back(std::to_string(a.episodes_done) + " episodes ended by the done flags, " +
                       std::to_string(ep.episodes) + " by the outcome field");
  if (ep.success + ep.collision + ep.timeout != ep.episodes)
    problems.push_back(std::to_string(ep.episodes - ep.success - ep.collision - ep.timeout) +
                       " episodes with an outcome that is none of success, collision, timeout");
  if (a.length_mismatches != 0)
    problems.push_back(std::to_string(a.length_mismatches) +
                       " episodes whose episode_length differs from the steps the client counted");
  if (a.env_id_mismatches != 0)
    problems.push_back(std::to_string(a.env_id_mismatches) + " rows with a wrong env_id");
  if (a.steps_in_ended + a.steps_abandoned != a.steps)
    problems.push_back("steps in ended episodes (" + std::to_string(a.steps_in_ended) +
                       ") + abandoned at reconnects (" + std::to_string(a.steps_abandoned) +
                       ") != steps (" + std::to_string(a.steps) + ")");
  if (client_fd_growth != 0 || server_fd_growth != 0)
    problems.push_back("open fds grew by " + std::to_string(client_fd_growth) + " (client), " +
                       std::to_string(server_fd_growth) + " (server)");
  if (client_growth > bound_kb || server_growth > bound_kb)
    problems.push_back("RSS grew by " + std::to_string(client_growth) + " kB (client), " +
                       std::to_string(server_growth) + " kB (server), bound " +
                       std::to_string(bound_kb) + " kB");

  nlohmann::json js = nlohmann::json::array();
  for (const Sample& s : samples_)
    js.push_back({{"steps", s.steps},
                  {"seconds", s.seconds},
                  {"client_rss_kb", s.client_rss_kb},
                  {"server_rss_kb", s.server_rss_kb},
                  {"client_fds", s.client_fds},
                  {"server_fds", s.server_fds}});
  return {
      {"soak", "shm"},
      {"dataset", o_.dataset},
      {"num_envs", n_},
      {"groups", groups_},
      {"steps", a.steps},
      {"reconnect_every", o_.reconnect_every},
      {"sessions", a.sessions},
      {"seconds", seconds_},
      {"steps_per_second", static_cast<double>(a.steps) / seconds_},
      {"server_cpu", o_.server_cpu},
      {"client_cpu", o_.client_cpu},
      {"load_average", navenv::load_average()},
      {"requests_sent", a.requests_sent},
      {"requests_completed", completed_},
      {"requests_logged_by_server", logged},
      {"lost_completions", lost},
      {"episodes", a.episodes_done},
      {"episodes_by_outcome", ep.episodes},
      {"outcomes", {{"success", ep.success}, {"collision", ep.collision}, {"timeout", ep.timeout}}},
      {"episode_length_mismatches", a.length_mismatches},
      {"steps_in_ended_episodes", a.steps_in_ended},
      {"steps_abandoned_at_reconnect", a.steps_abandoned},
      {"rss_growth_kb", {{"client", client_growth}, {"server", server_growth}}},
      {"rss_max_kb", {{"client", client_max}, {"server", server_max}}},
      {"fd_growth", {{"client", client_fd_growth}, {"server", server_fd_growth}}},
      {"max_rss_growth_kb", bound_kb},
      {"server_exit", server_exit_.text()},
      {"ok", problems.empty()},
      {"problems", problems},
      {"samples", js}};
}

}  // namespace

nlohmann::json run_soak(const SoakOptions& o, std::vector<std::string>& problems) {
  Soak soak(o);
  soak.run();
  return soak.report(problems);
}

}  // namespace navenv::protocol
