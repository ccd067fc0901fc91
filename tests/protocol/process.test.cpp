// The real processes: navenv-server and navenv-random-agent started from the test, killed and
// signalled; faults must be reported (naming the server) and never hang. Every bound like
// "within 2 s" is a client timeout that turns a missed detection into a different error, never
// a timing assertion.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "harness.hpp"
#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/vector_env.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/launch.hpp"
#include "navenv/protocol/wait.hpp"
#include "navenv/util/child_process.hpp"

using namespace navenv::protocol;
using Catch::Matchers::Contains;
using namespace std::chrono_literals;

namespace {

const std::string kDataset = std::string(NAVENV_SOURCE_DIR) + "/datasets/safety.json";

/// A child process whose stdout and stderr go to a log file; stopped if still running at the end.
class Proc {
 public:
  explicit Proc(std::vector<std::string> args) {
    static int counter = 0;
    log_ =
        "/tmp/navenv-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".log";
    navenv::SpawnOptions so;
    so.log_file = log_;
    so.truncate_log = true;
    child_ = navenv::ChildProcess::spawn(args[0], {args.begin() + 1, args.end()}, so);
  }
  ~Proc() { std::remove(log_.c_str()); }
  int pid() const { return static_cast<int>(child_.pid()); }
  void signal(int sig) const { child_.signal(sig); }
  /// Exit code (or 128 + signal); -1 if it is still running after `timeout`.
  int wait(std::chrono::milliseconds timeout = 20s) {
    const auto status = child_.wait_for(timeout);
    return status ? status->code() : -1;
  }
  std::string output() const {
    std::ifstream f(log_);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }
  /// Waits until the output contains `needle`.
  bool wait_output(const std::string& needle, std::chrono::milliseconds timeout = 20s) const {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      if (output().find(needle) != std::string::npos) return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }

 private:
  std::string log_;
  navenv::ChildProcess child_;
};

/// Removes the segment whatever happens (a killed server cannot).
struct SegmentGuard {
  std::string name;
  ~SegmentGuard() { Segment::remove(name); }
};

/// navenv-server and its flags, as launch.hpp builds them.
std::vector<std::string> server_command(const std::string& name, int envs, int groups, int seed = 7,
                                        int threads = 1) {
  ServerFlags f;
  f.name = name;
  f.dataset = kDataset;
  f.num_envs = envs;
  f.groups = groups;
  f.seed = static_cast<std::uint64_t>(seed);
  f.threads = threads;
  std::vector<std::string> cmd{NAVENV_SERVER_BIN};
  const std::vector<std::string> args = server_args(f);
  cmd.insert(cmd.end(), args.begin(), args.end());
  return cmd;
}

ClientOptions opts(std::chrono::milliseconds request_timeout = 2000ms) {
  ClientOptions o;
  o.connect_timeout = 20000ms;  // a sanitizer build loads the dataset slowly
  o.request_timeout = request_timeout;
  return o;
}

// Deterministic actions over (and a little beyond) the action box, so that over_speed and
// over_steer happen too.
void fill_actions(float* a, int count, std::uint64_t& state) {
  for (int i = 0; i < count; ++i) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const double u = static_cast<double>(state >> 11) * 0x1.0p-53;
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const double w = static_cast<double>(state >> 11) * 0x1.0p-53;
    a[2 * i] = static_cast<float>(-6.0 + 12.0 * u);
    a[2 * i + 1] = static_cast<float>(-0.3 + 0.6 * w);
  }
}

template <class T>
bool same_bytes(const T* shm, const std::vector<T>& local) {
  return std::memcmp(shm, local.data(), sizeof(T) * local.size()) == 0;
}

}  // namespace

TEST_CASE("a served rollout gives the same bytes as the in-process vector env",
          "[process][determinism]") {
  const int threads = GENERATE(1, 2);
  const std::string name = testing::unique_name("bytes");
  SegmentGuard guard{name};
  constexpr int kEnvs = 6, kGroups = 2, kSteps = 300, kSeed = 11;
  Proc server(server_command(name, kEnvs, kGroups, kSeed, threads));
  Client c(name, opts(10000ms));
  REQUIRE(c.spec().at("seed") == kSeed);
  REQUIRE(c.spec().at("dataset").at("name") == "safety");

  const navenv::Scenario sc(navenv::load_dataset(kDataset), navenv::EnvConfig{});
  navenv::VecEnv env(sc, {kEnvs, navenv::Split::train, navenv::TaskOrder::random, kSeed});
  std::vector<navenv::StepBuffers> local;
  for (int g = 0; g < kGroups; ++g) local.emplace_back(c.group(g).count, sc.obs_dim());

  c.reset();
  for (int g = 0; g < kGroups; ++g)
    env.reset(c.group(g).first, c.group(g).count, local[static_cast<std::size_t>(g)].view());
  std::uint64_t rng = 99;
  int mismatches = 0, episodes = 0;
  std::vector<float> actions;
  for (int t = 0; t <= kSteps; ++t) {
    for (int g = 0; g < kGroups; ++g) {
      const navenv::GroupArrays& v = c.group(g);
      auto& b = local[static_cast<std::size_t>(g)];
      if (t > 0) {
        actions.resize(static_cast<std::size_t>(v.count * v.action_dim));
        fill_actions(actions.data(), v.count, rng);
        std::memcpy(v.actions, actions.data(), sizeof(float) * actions.size());
        c.submit_step(g);
        REQUIRE(c.collect() == g);
        env.step(v.first, v.count, actions.data(), b.view());
      }
      bool same = true;
#define NAVENV_X(name, type, width, info, meaning) same = same && same_bytes(v.out.name, b.name);
      NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
      mismatches += !same;
      for (int i = 0; i < v.count; ++i) episodes += v.out.outcome[static_cast<std::size_t>(i)] != 0;
    }
  }
  CHECK(mismatches == 0);
  CHECK(episodes > 0);  // the rollout crossed episode ends (final_obs, autoreset, summaries)
  c.close();
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("a seeded reset gives the bytes of a vector env built with that seed (protocol v2)",
          "[process][determinism]") {
  const std::string name = testing::unique_name("reseed");
  SegmentGuard guard{name};
  constexpr int kEnvs = 5, kGroups = 2, kSteps = 300;
  Proc server(server_command(name, kEnvs, kGroups, 3));
  Client c(name, opts(10000ms));
  const navenv::Scenario sc(navenv::load_dataset(kDataset), navenv::EnvConfig{});
  std::uint64_t rng = 5;
  std::vector<float> actions(static_cast<std::size_t>(kEnvs) * 2);
  c.reset();
  for (int t = 0; t < 120; ++t) {  // some history under seed 3 first
    fill_actions(actions.data(), kEnvs, rng);
    for (int g = 0; g < kGroups; ++g)
      std::memcpy(c.group(g).actions, actions.data() + 2 * c.group(g).first,
                  sizeof(float) * 2 * static_cast<std::size_t>(c.group(g).count));
    c.step();
  }
  for (const std::uint64_t seed : {std::uint64_t{9}, std::uint64_t{3}}) {
    navenv::VecEnv env(sc, {kEnvs, navenv::Split::train, navenv::TaskOrder::random, seed});
    navenv::StepBuffers b(kEnvs, sc.obs_dim());
    c.reset(seed);
    env.reset(0, kEnvs, b.view());
    int mismatches = 0;
    for (int t = 0; t < kSteps; ++t) {
      for (int g = 0; g < kGroups; ++g) {
        const navenv::GroupArrays& v = c.group(g);
        const auto first = static_cast<std::size_t>(v.first);
        mismatches +=
            std::memcmp(v.out.obs, b.obs.data() + first * v.obs_dim,
                        sizeof(float) * static_cast<std::size_t>(v.count * v.obs_dim)) != 0;
        mismatches += std::memcmp(v.out.next_task_id, b.next_task_id.data() + first,
                                  sizeof(std::int32_t) * static_cast<std::size_t>(v.count)) != 0;
      }
      fill_actions(actions.data(), kEnvs, rng);
      for (int g = 0; g < kGroups; ++g)
        std::memcpy(c.group(g).actions, actions.data() + 2 * c.group(g).first,
                    sizeof(float) * 2 * static_cast<std::size_t>(c.group(g).count));
      c.step();
      env.step(0, kEnvs, actions.data(), b.view());
    }
    CHECK(mismatches == 0);
  }
  c.close();
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("server killed mid-step: the client fails naming it, a restart reclaims the segment",
          "[process][faults]") {
  const std::string name = testing::unique_name("kill-server");
  SegmentGuard guard{name};
  auto server = std::make_unique<Proc>(server_command(name, 256, 1));
  int pid = server->pid();
  {
    Client c(name, opts());
    c.reset();
    bool failed = false;
    for (int i = 0; i < 3 && !failed; ++i) {
      c.submit_step(0);
      if (i == 1) server->signal(SIGKILL);  // while the server steps (or just before)
      try {
        c.collect();
      } catch (const ServerError& e) {
        failed = true;
        CHECK_THAT(e.what(),
                   Contains("navenv server '" + name + "' (pid " + std::to_string(pid) + ") died"));
      }
    }
    CHECK(failed);
  }
  REQUIRE(server->wait() == 128 + SIGKILL);
  CHECK(testing::shm_exists(name));  // a killed server leaves its segment: stale
  server = std::make_unique<Proc>(server_command(name, 4, 1));
  Client c(name, opts());
  c.reset();
  CHECK(server->wait_output("reclaimed stale segment " + shm_path(name) + " of dead server pid " +
                            std::to_string(pid)));
  c.close();
  server->signal(SIGTERM);
  CHECK(server->wait() == 0);
  CHECK_FALSE(testing::shm_exists(name));
}

TEST_CASE("client killed mid-run: the server notices, cleans the session, serves the next client",
          "[process][faults]") {
  const std::string name = testing::unique_name("kill-client");
  SegmentGuard guard{name};
  Proc server(server_command(name, 8, 2));
  Proc agent({NAVENV_RANDOM_AGENT_BIN, "--name", name, "--steps", "100000000", "--quiet",
              "--connect-timeout", "20"});
  REQUIRE(server.wait_output("session 1: client pid " + std::to_string(agent.pid()) + " attached"));
  std::this_thread::sleep_for(100ms);  // let it step
  agent.signal(SIGKILL);
  CHECK(agent.wait() == 128 + SIGKILL);
  // The next client waits for the slot to be freed (connect timeout), then starts with a reset.
  ClientOptions o = opts();
  o.connect_timeout = 2000ms;
  Client c(name, o);
  CHECK(server.wait_output("session 1 ended: client died (client pid " +
                           std::to_string(agent.pid())));
  c.submit_step(0);
  CHECK_THROWS_WITH(c.collect(), Contains("before its first reset"));
  c.reset();
  c.step();
  CHECK(server.wait_output("session 2: client pid " + std::to_string(::getpid())));
  c.close();
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("a second server on a live name is refused naming the live pid", "[process][faults]") {
  const std::string name = testing::unique_name("second-server");
  SegmentGuard guard{name};
  Proc first(server_command(name, 2, 1));
  Client c(name, opts());  // the first one is up
  Proc second(server_command(name, 2, 1));
  CHECK(second.wait() == 1);
  CHECK_THAT(second.output(), Contains("navenv server '" + name + "' is already running (pid " +
                                       std::to_string(first.pid())));
  c.reset();  // the first one serves on
  c.step();
  c.close();
  first.signal(SIGTERM);
  CHECK(first.wait() == 0);
}

TEST_CASE("a second client is refused naming the attached one", "[process][faults]") {
  const std::string name = testing::unique_name("second-client");
  SegmentGuard guard{name};
  Proc server(server_command(name, 2, 1));
  Client c(name, opts());
  Proc agent({NAVENV_RANDOM_AGENT_BIN, "--name", name, "--steps", "10"});
  CHECK(agent.wait() == 1);
  CHECK_THAT(agent.output(),
             Contains("navenv server '" + name + "' (pid " + std::to_string(server.pid()) +
                      ") already has a client attached (pid " + std::to_string(::getpid()) + ")"));
  c.reset();
  c.close();
  // Once the first client left, the agent gets in.
  Proc again({NAVENV_RANDOM_AGENT_BIN, "--name", name, "--steps", "300"});
  CHECK(again.wait() == 0);
  CHECK_THAT(again.output(), Contains("300 steps per env, 2 envs"));
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("SIGINT and SIGTERM: the server removes its segment and exits 0", "[process][signals]") {
  const int sig = GENERATE(SIGINT, SIGTERM);
  const bool with_client = GENERATE(false, true);
  const std::string name = testing::unique_name("signal");
  SegmentGuard guard{name};
  Proc server(server_command(name, 4, 2));
  std::optional<Client> c;
  c.emplace(name, opts());
  c->reset();
  if (!with_client) c->close();
  server.signal(sig);
  CHECK(server.wait() == 0);
  CHECK_FALSE(testing::shm_exists(name));
  CHECK_THAT(server.output(), Contains("removed " + shm_path(name)));
  if (with_client)
    CHECK_THROWS_WITH(c->step(), Contains("navenv server '" + name + "' (pid " +
                                          std::to_string(server.pid()) + ")"));
}

TEST_CASE("a non-finite action is refused naming the env; the server and other envs go on",
          "[process][errors]") {
  const int threads = GENERATE(1, 2);
  const std::string name = testing::unique_name("nan");
  SegmentGuard guard{name};
  Proc server(server_command(name, 6, 2, 7, threads));
  Client c(name, opts(10000ms));
  c.reset();
  std::uint64_t rng = 5;
  for (int g = 0; g < 2; ++g) fill_actions(c.group(g).actions, c.group(g).count, rng);
  c.step();
  const navenv::GroupArrays& g1 = c.group(1);
  const std::vector<float> before(g1.out.obs, g1.out.obs + g1.count * g1.obs_dim);
  c.group(1).action_row(2)[1] = std::numeric_limits<float>::infinity();
  c.submit_step(0);
  c.submit_step(1);
  CHECK(c.collect() == 0);
  try {
    c.collect();
    FAIL("the step with a non-finite action was accepted");
  } catch (const RequestError& e) {
    CHECK(e.group() == 1);
    CHECK_THAT(e.what(),
               Contains("env 5: non-finite action") && Contains("refused step of group 1"));
  }
  CHECK(std::equal(before.begin(), before.end(), g1.out.obs));  // nothing changed
  CHECK(server.wait_output("refused step of group 1"));
  c.send_raw({static_cast<std::uint32_t>(RequestKind::reset), -3, 0, 0});
  CHECK_THROWS_WITH(c.collect(), Contains("bad group index -3"));
  fill_actions(c.group(1).actions, c.group(1).count, rng);
  c.step();  // both groups step on
  c.close();
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("the random agent exits non-zero naming its server when the server dies",
          "[process][faults]") {
  const std::string name = testing::unique_name("agent-orphan");
  SegmentGuard guard{name};
  Proc server(server_command(name, 8, 2));
  Proc agent({NAVENV_RANDOM_AGENT_BIN, "--name", name, "--steps", "100000000", "--quiet",
              "--connect-timeout", "20"});
  REQUIRE(server.wait_output("session 1: client pid"));
  server.signal(SIGKILL);
  CHECK(server.wait() == 128 + SIGKILL);
  CHECK(agent.wait() == 1);
  CHECK_THAT(agent.output(), Contains("navenv server '" + name + "' (pid " +
                                      std::to_string(server.pid()) + ") died"));
}

TEST_CASE("bad command lines are refused with a clear message", "[process]") {
  const std::string name = testing::unique_name("cli");
  SegmentGuard guard{name};
  Proc bad_groups(server_command(name, 2, 3));
  CHECK(bad_groups.wait() != 0);
  CHECK_THAT(bad_groups.output(), Contains("--groups 3 exceeds --num-envs 2"));
  Proc bad_name({NAVENV_SERVER_BIN, "--name", "a/b", "--dataset", kDataset});
  CHECK(bad_name.wait() == 1);
  CHECK_THAT(bad_name.output(), Contains("only letters, digits"));
  CHECK_FALSE(testing::shm_exists(name));
}

TEST_CASE("the validation split is served in order and the spec says so", "[process]") {
  const std::string name = testing::unique_name("val");
  SegmentGuard guard{name};
  Proc server({NAVENV_SERVER_BIN, "--name", name, "--dataset", kDataset, "--split", "val",
               "--num-envs", "4", "--groups", "2"});
  Client c(name, opts());
  CHECK(c.spec().at("split") == "val");
  CHECK(c.spec().at("order") == "ordered");
  CHECK(c.spec().at("autoreset") == "same-step");
  CHECK(c.spec().at("obs_fields").size() == static_cast<std::size_t>(c.obs_dim()));
  CHECK(c.spec().at("action_low").size() == 2);
  CHECK(c.spec().at("dataset").at("hash").get<std::string>().size() == 16);
  c.reset();
  for (int g = 0; g < 2; ++g)
    for (int i = 0; i < c.group(g).count; ++i)
      CHECK(c.group(g).out.task_id[static_cast<std::size_t>(i)] ==
            c.group(g).first + i);  // env i runs task i first
  c.close();
  server.signal(SIGINT);
  CHECK(server.wait() == 0);
}

TEST_CASE("a learner in another language: the Python client of scripts/ drives the server",
          "[process][python]") {
  const std::string name = testing::unique_name("python");
  SegmentGuard guard{name};
  Proc server(server_command(name, 6, 2));
  Client probe(name, opts());  // wait until the server is up, then make room
  probe.close();
  Proc py({"/usr/bin/python3", std::string(NAVENV_SOURCE_DIR) + "/protocol/python/navenv_client.py",
           "--name", name, "--steps", "300"});
  CHECK(py.wait(60s) == 0);
  CHECK_THAT(py.output(), Contains("300 steps per env, 6 envs"));
  CHECK(server.wait_output("session 2 ended: closed by client (client pid " +
                           std::to_string(py.pid()) + ", 602 requests)"));
  Client after(name, opts());  // the slot was released
  after.reset();
  after.close();
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

// ---- protocol v3: autoreset modes and reset_some ----------------------------------------------

namespace {

std::vector<std::string> with_autoreset(std::vector<std::string> args, const std::string& mode) {
  args.push_back("--autoreset");
  args.push_back(mode);
  return args;
}

/// Every step field of group v in the segment equals the local buffers' (all rows).
bool same_group(const navenv::GroupArrays& v, const navenv::StepBuffers& b) {
  bool same = true;
#define NAVENV_X(name, type, width, info, meaning) same = same && same_bytes(v.out.name, b.name);
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
  return same;
}

/// The request count of a session's end line ("... (client pid P, N requests)"), or -1.
long session_requests(const std::string& log, int session) {
  const std::string key = "session " + std::to_string(session) + " ended: ";
  const auto at = log.find(key);
  if (at == std::string::npos) return -1;
  const auto comma = log.find(", ", at);
  const auto end = log.find(" requests)", at);
  if (comma == std::string::npos || end == std::string::npos || end < comma) return -1;
  return std::stol(log.substr(comma + 2, end - comma - 2));
}

}  // namespace

TEST_CASE("next-step and disabled servers give the in-process bytes, with reset_some and reseeds",
          "[process][determinism][reset_some]") {
  const std::string mode = GENERATE("next-step", "disabled");
  const int threads = GENERATE(1, 2);
  CAPTURE(mode, threads);
  const bool disabled = mode == "disabled";
  const std::string name = testing::unique_name("autoreset");
  SegmentGuard guard{name};
  constexpr int kEnvs = 7, kGroups = 2, kSteps = 800, kSeed = 5;
  Proc server(with_autoreset(server_command(name, kEnvs, kGroups, kSeed, threads), mode));
  Client c(name, opts(10000ms));
  REQUIRE(c.spec().at("autoreset") == mode);
  REQUIRE(c.spec().at("obs_low").size() == static_cast<std::size_t>(c.obs_dim()));
  CHECK(server.wait_output("autoreset " + mode));

  const navenv::Scenario sc(navenv::load_dataset(kDataset), navenv::EnvConfig{});
  navenv::VecEnv env(sc, {kEnvs, navenv::Split::train, navenv::TaskOrder::random, kSeed,
                          navenv::parse_autoreset(mode)});
  std::vector<navenv::StepBuffers> local;
  for (int g = 0; g < kGroups; ++g) local.emplace_back(c.group(g).count, sc.obs_dim());

  // A partial reset cannot start a session.
  c.group(0).reset_op[0] = 1;
  for (int i = 1; i < c.group(0).count; ++i) c.group(0).reset_op[i] = 0;
  c.submit_reset_some(0);
  CHECK_THROWS_WITH(c.collect(), Contains("refused partial reset of group 0") &&
                                     Contains("group 0 reset in part before its first reset"));

  c.reset();
  for (int g = 0; g < kGroups; ++g)
    env.reset(c.group(g).first, c.group(g).count, local[static_cast<std::size_t>(g)].view());
  std::mt19937_64 pick(3);
  std::uint64_t rng = 41;
  int mismatches = 0, episodes = 0, resets = 0, reseeds = 0, refused_steps = 0;
  bool refused_op = false;
  std::vector<float> actions;
  std::vector<std::uint8_t> ops;
  std::vector<std::uint64_t> seeds;
  for (int t = 0; t < kSteps; ++t) {
    for (int g = 0; g < kGroups; ++g) {
      const navenv::GroupArrays& v = c.group(g);
      auto& b = local[static_cast<std::size_t>(g)];
      const auto n = static_cast<std::size_t>(v.count);
      bool any_ended = false;
      for (int i = 0; i < v.count; ++i) any_ended = any_ended || env.ended(v.first + i);
      if (disabled && any_ended && refused_steps < 3) {
        // Stepping an ended env is refused naming it; nothing changes (the bytes stay equal).
        int e = v.first;
        while (!env.ended(e)) ++e;
        c.submit_step(g);
        CHECK_THROWS_WITH(c.collect(),
                          Contains("refused step of group " + std::to_string(g)) &&
                              Contains("env " + std::to_string(e) +
                                       ": its episode has ended and autoreset is disabled"));
        CHECK_THROWS_AS(env.check_actions(v.first, v.count, v.actions), std::invalid_argument);
        mismatches += !same_group(v, b);
        ++refused_steps;
      }
      // Ended envs (disabled: all of them) and now and then a running one are reset or
      // reseeded; the others are kept.
      ops.assign(n, 0);
      seeds.assign(n, 0);
      for (std::size_t i = 0; i < n; ++i) {
        const bool ended = env.ended(v.first + static_cast<int>(i));
        if ((disabled && ended) || pick() % 50 == 0) {
          ops[i] = static_cast<std::uint8_t>(1 + pick() % 2);
          seeds[i] = pick() % 1000;
        }
      }
      if (g == 1 && t == 50) {  // one bad op: refused naming the env, nothing changes
        std::memcpy(v.reset_op, ops.data(), n);
        v.reset_op[n - 1] = 3;
        c.submit_reset_some(g);
        CHECK_THROWS_WITH(
            c.collect(), Contains("env " + std::to_string(v.first + v.count - 1) + ": reset_op 3"));
        mismatches += !same_group(v, b);
        refused_op = true;
      }
      if (std::any_of(ops.begin(), ops.end(), [](std::uint8_t op) { return op != 0; })) {
        std::memcpy(v.reset_op, ops.data(), n);
        std::memcpy(v.reset_seed, seeds.data(), n * sizeof(std::uint64_t));
        c.submit_reset_some(g);
        REQUIRE(c.collect() == g);
        env.reset_some(v.first, v.count, ops.data(), seeds.data(), b.view());
        mismatches += !same_group(v, b);
        for (std::uint8_t op : ops) {
          resets += op == 1;
          reseeds += op == 2;
        }
      }
      actions.resize(n * static_cast<std::size_t>(v.action_dim));
      fill_actions(actions.data(), v.count, rng);
      std::memcpy(v.actions, actions.data(), sizeof(float) * actions.size());
      c.submit_step(g);
      REQUIRE(c.collect() == g);
      env.step(v.first, v.count, actions.data(), b.view());
      mismatches += !same_group(v, b);
      for (std::size_t i = 0; i < n; ++i) episodes += v.out.outcome[i] != 0;
    }
  }
  CHECK(mismatches == 0);
  CHECK(episodes > 5);
  CHECK(resets > 5);
  CHECK(reseeds > 5);
  CHECK(refused_op);
  if (disabled) CHECK(refused_steps == 3);
  c.close();
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("navenv-server --autoreset takes same-step, next-step or disabled", "[process]") {
  const std::string name = testing::unique_name("autoreset-cli");
  SegmentGuard guard{name};
  for (const char* bad : {"next_step", "none", ""}) {
    CAPTURE(bad);
    Proc server(with_autoreset(server_command(name, 2, 1), bad));
    CHECK(server.wait() == 2);  // a usage error, as in every program
    CHECK_THAT(server.output(), Contains("--autoreset") && Contains("same-step") &&
                                    Contains("next-step") && Contains("disabled"));
  }
  CHECK_FALSE(testing::shm_exists(name));
  Proc help({NAVENV_SERVER_BIN, "--help"});
  CHECK(help.wait() == 0);
  CHECK_THAT(help.output(), Contains("--autoreset"));
}

TEST_CASE("navenv-random-agent drives next-step and disabled servers", "[process][reset_some]") {
  const std::string mode = GENERATE("next-step", "disabled");
  CAPTURE(mode);
  const std::string name = testing::unique_name("agent-autoreset");
  SegmentGuard guard{name};
  Proc server(with_autoreset(server_command(name, 4, 2), mode));
  { Client probe(name, opts()); }
  Proc agent({NAVENV_RANDOM_AGENT_BIN, "--name", name, "--steps", "300", "--quiet",
              "--connect-timeout", "20"});
  CHECK(agent.wait(60s) == 0);
  CHECK_THAT(agent.output(), Contains("300 steps per env, 4 envs: ") && !Contains(": 0 episodes"));
  REQUIRE(server.wait_output("session 2 ended: closed by client (client pid " +
                             std::to_string(agent.pid())));
  const long requests = session_requests(server.output(), 2);
  if (mode == "next-step")
    CHECK(requests == 602);
  else
    CHECK(requests > 602);  // a reset_some after each group step that ended an episode
  CHECK_THAT(server.output(), !Contains("refused"));
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("the Python client of scripts/ drives next-step and disabled servers",
          "[process][python][reset_some]") {
  const std::string mode = GENERATE("next-step", "disabled");
  CAPTURE(mode);
  const std::string name = testing::unique_name("python-autoreset");
  SegmentGuard guard{name};
  Proc server(with_autoreset(server_command(name, 6, 2), mode));
  Client probe(name, opts());
  probe.close();
  Proc py({"/usr/bin/python3", std::string(NAVENV_SOURCE_DIR) + "/protocol/python/navenv_client.py",
           "--name", name, "--steps", "300"});
  CHECK(py.wait(60s) == 0);
  const std::string out = py.output();
  CHECK_THAT(out, Contains("autoreset " + mode) && Contains("300 steps per env, 6 envs"));
  CHECK_THAT(out, !Contains(" 0 episodes"));  // every env ends at least once (250-step limit)
  REQUIRE(server.wait_output("session 2 ended: closed by client (client pid " +
                             std::to_string(py.pid())));
  const long requests = session_requests(server.output(), 2);
  // Two resets and 300 steps per group; with autoreset disabled, a reset_some per group step
  // that ended an episode on top.
  if (mode == "next-step")
    CHECK(requests == 602);
  else
    CHECK(requests > 602);
  CHECK_THAT(server.output(), !Contains("refused"));
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

// ---- faults: dead peers, killed trainers, stopped servers ---------------------------------------

namespace {

/// Runs `body` in a forked child (this test process has no other threads) and returns its exit
/// code; the child never returns into Catch.
template <class F>
int in_child(F&& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    int code = 0;
    try {
      code = body();
    } catch (...) {
      code = 99;
    }
    ::_exit(code);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// A well-behaved session: reset, a few steps with valid actions, every row where it belongs.
void check_served(const std::string& name, const nlohmann::json& spec) {
  Client c(name, opts());
  CHECK(c.spec() == spec);
  REQUIRE(c.num_groups() == 2);
  c.reset();
  for (int s = 0; s < 3; ++s) {
    for (int g = 0; g < 2; ++g) {
      const auto& v = c.group(g);
      for (int i = 0; i < v.count * v.action_dim; ++i) v.actions[i] = 0.1f;
    }
    c.step();
  }
  for (int g = 0; g < 2; ++g)
    for (int i = 0; i < c.group(g).count; ++i) {
      CHECK(c.group(g).out.env_id[static_cast<std::size_t>(i)] == c.group(g).first + i);
      CHECK(std::isfinite(c.group(g).out.obs[static_cast<std::size_t>(i) * 5]));
    }
  c.close();
}

}  // namespace

TEST_CASE("a client that scribbles over the segment and dies does not break the next client",
          "[process][faults][fuzz]") {
  const std::string name = testing::unique_name("scribble");
  SegmentGuard guard{name};
  Proc server(server_command(name, 6, 2));
  nlohmann::json spec;
  std::uint64_t groups_offset = 0, requests_offset = 0, completions_offset = 0;
  {
    Client probe(name, opts());
    spec = probe.spec();
    groups_offset = spec.at("layout").at("groups_offset").get<std::uint64_t>();
    requests_offset = spec.at("layout").at("requests_offset").get<std::uint64_t>();
    completions_offset = spec.at("layout").at("completions_offset").get<std::uint64_t>();
  }
  // What a client can write: the header after its stable prefix, the group table, both rings'
  // indices and caches, and (everything) the stable prefix itself.
  struct Part {
    std::uint64_t at, bytes;
  };
  const std::vector<Part> parts{{0, 40},
                                {40, 88},
                                {128, sizeof(Header) - 128},
                                {groups_offset, 2 * sizeof(GroupDesc)},
                                {requests_offset, 128},
                                {completions_offset, 128},
                                {64, 16}};  // spec_offset, spec_bytes
  std::uint64_t sessions = 1;
  for (int round = 0; round < 24; ++round) {
    CAPTURE(round);
    const int code = in_child([&] {
      Client bad(name, opts());
      bad.reset();
      std::mt19937_64 rng(static_cast<std::uint64_t>(round) * 7919 + 1);
      // One part, or (every 4th round) all of them, overwritten with random bytes.
      for (std::size_t k = 0; k < parts.size(); ++k) {
        if (round % 4 != 3 && k != static_cast<std::size_t>(round) % parts.size()) continue;
        auto seg = Segment::open(name);
        if (!seg) return 3;
        for (std::uint64_t b = 0; b < parts[k].bytes; ++b)
          reinterpret_cast<unsigned char*>(seg->base())[parts[k].at + b] =
              static_cast<unsigned char>(rng());
      }
      return 0;  // dies without closing
    });
    REQUIRE(code == 0);
    ++sessions;
    // The server notices the death, restores what the client may have changed, frees the slot.
    REQUIRE(server.wait_output("session " + std::to_string(sessions) + " ended"));
    check_served(name, spec);
    ++sessions;
  }
  CHECK(server.wait_output("restored the segment's header, group table and spec"));
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("one timeout means one wait: a stopped server costs one request timeout",
          "[process][faults]") {
  const std::string name = testing::unique_name("stopped");
  SegmentGuard guard{name};
  Proc server(server_command(name, 4, 1));
  auto c = std::make_unique<Client>(name, opts(4000ms));
  c->reset();
  server.signal(SIGSTOP);
  c->submit_step(0);
  CHECK_THROWS_WITH(c->collect(), Contains("did not answer within 4 s"));
  // The close of the destructor must not wait a second request timeout: it returns at once
  // (bounded generously here at half a timeout).
  auto closing = std::async(std::launch::async, [&] { c.reset(); });
  const bool closed_at_once = closing.wait_for(2s) == std::future_status::ready;
  server.signal(SIGCONT);
  closing.wait();
  CHECK(closed_at_once);
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("a segment truncated under the server is logged and the server exits 74",
          "[process][faults]") {
  const std::string name = testing::unique_name("truncate");
  SegmentGuard guard{name};
  SECTION("while idle") {
    Proc server(server_command(name, 4, 1));
    { Client probe(name, opts()); }
    REQUIRE(::truncate(shm_path(name).c_str(), 0) == 0);
    CHECK(server.wait() == 74);
    CHECK_THAT(server.output(), Contains("segment " + shm_path(name) +
                                         " was truncated under the "
                                         "server"));
    CHECK_FALSE(testing::shm_exists(name));
  }
  SECTION("in a session: the array it steps is gone") {
    Proc server(server_command(name, 4, 1));
    Client c(name, opts());
    c.reset();
    for (int i = 0; i < 4 * 2; ++i) c.group(0).actions[i] = 0.1f;
    // Keep the header and rings (this client still reads them), drop the group's arrays.
    const auto arrays = c.spec().at("layout").at("groups")[0].at("offsets").at("obs").get<long>();
    REQUIRE(::truncate(shm_path(name).c_str(), arrays / 4096 * 4096) == 0);
    c.submit_step(0);
    CHECK_THROWS_WITH(c.collect(), Contains("died"));
    CHECK(server.wait() == 74);
    CHECK_THAT(server.output(), Contains("was truncated under the server; exiting with status 74 "
                                         "(bus error at byte "));
    CHECK_FALSE(testing::shm_exists(name));
  }
}

TEST_CASE("--connect-timeout must be a finite positive number of seconds", "[process]") {
  for (const char* bad : {"nan", "inf", "-1", "0", "1e300"}) {
    CAPTURE(bad);
    Proc agent({NAVENV_RANDOM_AGENT_BIN, "--name", "x", "--connect-timeout", bad});
    CHECK(agent.wait() != 0);
    CHECK_THAT(agent.output(),
               Contains("--connect-timeout must be a number of seconds in (0, 1e6]"));
  }
}

TEST_CASE("the Python client waits for a slot held by a dead client, as docs/protocol.md says",
          "[process][python]") {
  const std::string name = testing::unique_name("python-dead");
  SegmentGuard guard{name};
  Proc server(server_command(name, 4, 2));
  { Client probe(name, opts()); }
  // Stopped, the server cannot free the slot: the client must wait, not refuse.
  server.signal(SIGSTOP);
  const int dead = testing::dead_pid();
  {
    auto seg = Segment::open(name);
    REQUIRE(seg);
    seg->header().client_pid.store(dead);
  }
  Proc py({"/usr/bin/python3", std::string(NAVENV_SOURCE_DIR) + "/protocol/python/navenv_client.py",
           "--name", name, "--steps", "20", "--connect-timeout", "60"});
  const bool waited = py.wait_output("held by dead client pid " + std::to_string(dead));
  server.signal(SIGCONT);
  CHECK(waited);
  CHECK(py.wait(60s) == 0);
  CHECK_THAT(py.output(), Contains("20 steps per env, 4 envs"));
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

#ifdef NAVENV_TRAIN_BIN
namespace {

/// A navenv-train run with a spawned server that trains far longer than the test lasts.
struct TrainRun {
  std::filesystem::path dir;
  std::unique_ptr<Proc> train;
  std::string segment;  // the spawned server's name
  int server_pid = 0;

  TrainRun() {
    dir = std::filesystem::temp_directory_path() /
          ("navenv-train-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter()++));
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "long.json")
        << R"({"num_envs": 4, "groups": 2, "rollout_steps": 32, "num_minibatches": 2, )"
        << R"("update_epochs": 1, "total_steps": 100000000, "checkpoint_every": 1000, "env": {}})";
    train = std::make_unique<Proc>(
        std::vector<std::string>{NAVENV_TRAIN_BIN, "--config", (dir / "long.json").string(),
                                 "--spawn-server", "--server-bin", NAVENV_SERVER_BIN, "--dataset",
                                 kDataset, "--out", (dir / "run").string(), "--quiet"});
    segment = "train-" + std::to_string(train->pid());
    // The server is up once its segment is ready; its pid is in the header.
    const auto end = std::chrono::steady_clock::now() + 60s;
    while (std::chrono::steady_clock::now() < end && server_pid == 0) {
      if (auto seg = Segment::open(segment);
          seg && seg->size() >= sizeof(Header) && seg->header().prefix.state.load() == kReady)
        server_pid = seg->header().prefix.server_pid;
      std::this_thread::sleep_for(10ms);
    }
  }
  ~TrainRun() {
    train.reset();
    Segment::remove(segment);
    std::filesystem::remove_all(dir);
  }
  static int& counter() {
    static int n = 0;
    return n;
  }
};

bool gone_within(const std::function<bool()>& gone, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (gone()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return gone();
}

}  // namespace

TEST_CASE("navenv-train's spawned server killed: the trainer fails naming it, no segment is left",
          "[process][faults][train]") {
  TrainRun run;
  REQUIRE(run.server_pid > 0);
  ::kill(run.server_pid, SIGKILL);
  CHECK(run.train->wait(60s) == 1);
  CHECK_THAT(run.train->output(), Contains("navenv server '" + run.segment + "' (pid " +
                                           std::to_string(run.server_pid) + ") died"));
  CHECK_FALSE(testing::shm_exists(run.segment));
}

TEST_CASE("navenv-train refuses a server whose autoreset is not same-step", "[process][train]") {
  const std::string mode = GENERATE("next-step", "disabled");
  const std::string name = testing::unique_name("train-autoreset");
  SegmentGuard guard{name};
  Proc server(with_autoreset(server_command(name, 4, 2), mode));
  { Client probe(name, opts()); }
  const auto dir = std::filesystem::temp_directory_path() /
                   ("navenv-train-autoreset-" + std::to_string(::getpid()) + "-" + mode);
  Proc train({NAVENV_TRAIN_BIN, "--config",
              std::string(NAVENV_SOURCE_DIR) + "/agent/configs/ppo.json", "--server", name, "--out",
              (dir / "run").string(), "--quiet"});
  CHECK(train.wait(60s) == 1);
  CHECK_THAT(train.output(), Contains("navenv server '" + name + "': autoreset " + mode +
                                      "; this learner needs same-step"));
  std::filesystem::remove_all(dir);
  server.signal(SIGTERM);
  CHECK(server.wait() == 0);
}

TEST_CASE("navenv-train killed: its spawned server ends and its segment goes",
          "[process][faults][train]") {
  TrainRun run;
  REQUIRE(run.server_pid > 0);
  run.train->signal(SIGKILL);
  CHECK(run.train->wait() == 128 + SIGKILL);
  CHECK(gone_within([&] { return !process_alive(run.server_pid, 0); }, 10s));
  CHECK(gone_within([&] { return !testing::shm_exists(run.segment); }, 10s));
}
#endif
