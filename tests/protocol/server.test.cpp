// The server loop and the client library in one process (server on a thread, toy env):
// the message flow, double buffering, error completions and sessions.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "harness.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/wait.hpp"

using namespace navenv::protocol;
using Catch::Matchers::Contains;

namespace {

using testing::quick;

void fill_actions(const navenv::GroupArrays& v, float a0, float a1) {
  for (int i = 0; i < v.count; ++i) {
    v.action_row(i)[0] = a0;
    v.action_row(i)[1] = a1;
  }
}

}  // namespace

TEST_CASE("a client reads the spec and steps groups through the shared arrays", "[server]") {
  const std::string name = testing::unique_name("flow");
  testing::ThreadServer srv(name, 5, 2);
  Client c(name, quick());
  CHECK(c.num_envs() == 5);
  CHECK(c.num_groups() == 2);
  CHECK(c.obs_dim() == toy::kObsDim);
  CHECK(c.action_dim() == toy::kActionDim);
  CHECK(c.spec().at("env") == "toy");
  CHECK(c.spec().at("protocol_version") == kProtocolVersion);
  CHECK(c.spec().at("layout").at("groups").size() == 2);
  CHECK(c.group(0).first == 0);
  CHECK(c.group(0).count == 3);
  CHECK(c.group(1).first == 3);
  CHECK(c.group(1).count == 2);

  c.reset();
  for (int g = 0; g < 2; ++g) {
    const navenv::GroupArrays& v = c.group(g);
    for (int i = 0; i < v.count; ++i) {
      CHECK(v.out.env_id[static_cast<std::size_t>(i)] == v.first + i);
      CHECK(v.obs_row(i)[0] == static_cast<float>(v.first + i));
      CHECK(v.obs_row(i)[2] == 0.0f);
    }
  }

  SECTION("steps land in the rows of their envs, with same-step autoreset") {
    for (int t = 1; t <= 5; ++t) {
      fill_actions(c.group(0), 0.5f, 0.25f);
      fill_actions(c.group(1), -1.0f, 0.0f);
      c.step();
      const navenv::GroupArrays& v0 = c.group(0);
      const navenv::GroupArrays& v1 = c.group(1);
      CHECK(v0.out.reward[0] == 0.5f);
      CHECK(v0.out.cost[2] == 0.25f);
      CHECK(v1.out.reward[1] == -1.0f);
      CHECK(v1.out.env_id[1] == 4);
      if (t < 5) {
        CHECK(v0.obs_row(1)[1] == Approx(0.5 * t));
        CHECK(v0.out.elapsed_step[1] == t);
        CHECK(v0.out.truncated[1] == 0);
      } else {
        // Episode over: obs is the next episode's first, final_obs the last of this one.
        CHECK(v0.out.truncated[1] == 1);
        CHECK(v0.out.outcome[1] == 3);
        CHECK(v0.out.episode_length[1] == 5);
        CHECK(v0.final_obs_row(1)[1] == Approx(2.5));
        CHECK(v0.final_obs_row(1)[2] == 5.0f);
        CHECK(v0.obs_row(1)[1] == 0.0f);
        CHECK(v0.obs_row(1)[2] == 0.0f);
      }
    }
  }

  SECTION("two groups in flight: the learner works on one while the server steps the other") {
    for (int round = 0; round < 50; ++round) {
      fill_actions(c.group(0), 0.1f, 0.0f);
      c.submit_step(0);
      fill_actions(c.group(1), 0.2f, 0.0f);
      c.submit_step(1);
      CHECK(c.pending() == 2);
      CHECK(c.in_flight(0));
      const int first = c.collect();
      const int second = c.collect();
      CHECK(first == 0);  // completions come in request order
      CHECK(second == 1);
      CHECK(c.pending() == 0);
    }
    CHECK(c.group(1).out.reward[0] == 0.2f);
    CHECK_THROWS_AS(c.try_collect().value(), std::bad_optional_access);
  }

  SECTION("one group in flight at a time") {
    c.submit_step(0);
    CHECK_THROWS_AS(c.submit_step(0), std::logic_error);
    CHECK(c.collect() == 0);
    CHECK_THROWS_AS(c.submit_step(7), std::out_of_range);
  }
}

TEST_CASE("malformed requests get an error completion and the session goes on",
          "[server][errors]") {
  const std::string name = testing::unique_name("errors");
  testing::ThreadServer srv(name, 4, 2);
  Client c(name, quick());

  SECTION("step before reset") {
    c.submit_step(0);
    CHECK_THROWS_WITH(c.collect(),
                      Contains("refused step of group 0") && Contains("before its first reset"));
  }

  c.reset();

  SECTION("a bad group index") {
    c.send_raw({static_cast<std::uint32_t>(RequestKind::step), 9, 1, 0});
    try {
      c.collect();
      FAIL("expected an error completion");
    } catch (const RequestError& e) {
      CHECK(e.group() == 9);
      CHECK_THAT(e.what(), Contains("bad group index 9") && Contains(name));
    }
  }

  SECTION("an unknown request kind") {
    c.send_raw({77u, 0, 1, 0});
    CHECK_THROWS_WITH(c.collect(), Contains("unknown request kind 77"));
  }

  SECTION("a seeded reset where the backend has no seeds (protocol v2)") {
    c.submit_reset(1, 5);
    CHECK_THROWS_WITH(
        c.collect(), Contains("refused seeded reset of group 1") && Contains("cannot be reseeded"));
    CHECK_THROWS_AS(c.submit_reset(2, 5), std::out_of_range);
  }

  SECTION("a non-finite action: refused, the group unchanged, the other group steps on") {
    fill_actions(c.group(0), 1.0f, 0.0f);
    fill_actions(c.group(1), 1.0f, 0.0f);
    c.step();
    const float before = c.group(1).obs_row(1)[1];
    c.group(1).action_row(1)[0] = std::numeric_limits<float>::quiet_NaN();
    c.submit_step(0);
    c.submit_step(1);
    CHECK(c.collect() == 0);
    try {
      c.collect();
      FAIL("expected an error completion");
    } catch (const RequestError& e) {
      CHECK(e.group() == 1);
      CHECK_THAT(e.what(),
                 Contains("env 3: non-finite action") && Contains("refused step of group 1"));
    }
    CHECK(c.group(1).obs_row(1)[1] == before);
    CHECK(c.group(0).obs_row(0)[1] == 2.0f);
    CHECK(srv.logged("refused step of group 1"));
    fill_actions(c.group(1), 1.0f, 0.0f);
    c.step();
    CHECK(c.group(1).obs_row(1)[1] == before + 1.0f);
  }
}

TEST_CASE("one client at a time; the next one starts a new session", "[server][sessions]") {
  const std::string name = testing::unique_name("sessions");
  testing::ThreadServer srv(name, 2, 1);
  {
    Client first(name, quick());
    first.reset();
    CHECK_THROWS_WITH(Client(name, quick()), Contains("already has a client attached (pid " +
                                                      std::to_string(::getpid()) + ")") &&
                                                 Contains("navenv server '" + name + "'"));
    first.close();
    CHECK_THROWS_AS(first.submit_reset(0), std::logic_error);
  }
  Client second(name, quick());
  // A new session: nothing carried over, the first request must be a reset.
  second.submit_step(0);
  CHECK_THROWS_WITH(second.collect(), Contains("before its first reset"));
  second.reset();
  second.step();
  CHECK(srv.server().sessions() == 2);
  CHECK(srv.logged("session 1 ended: closed by client"));
  CHECK(srv.logged("session 2: client pid"));
}

TEST_CASE("a client waiting on a server that shuts down gets an error naming it",
          "[server][faults]") {
  const std::string name = testing::unique_name("shutdown");
  auto srv = std::make_unique<testing::ThreadServer>(name, 2, 1);
  Client c(name, quick());
  c.reset();
  std::thread killer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    srv->shutdown();
  });
  // Nothing submitted: collect waits until the server is gone.
  CHECK_THROWS_WITH(c.collect(),
                    Contains("navenv server '" + name + "' (pid ") && Contains("shut down"));
  killer.join();
  CHECK_FALSE(testing::shm_exists(name));
}

TEST_CASE("the server removes its segment when it stops", "[server]") {
  const std::string name = testing::unique_name("cleanup");
  {
    testing::ThreadServer srv(name, 1, 1);
    CHECK(testing::shm_exists(name));
  }
  CHECK_FALSE(testing::shm_exists(name));
  CHECK_THROWS_WITH(
      Client(name,
             ClientOptions{std::chrono::milliseconds(100), std::chrono::milliseconds(100), {}, {}}),
      Contains("not available after 0.1 s") && Contains("no segment"));
}

TEST_CASE("the spec's layout matches the binary header and group table", "[server][layout]") {
  const std::string name = testing::unique_name("layout");
  testing::ThreadServer srv(name, 7, 3);
  Client c(name, quick());
  auto seg = Segment::open(name);
  REQUIRE(seg);
  const Header& h = seg->header();
  const auto& spec = c.spec();
  CHECK(h.prefix.magic == kMagic);
  CHECK(h.prefix.version == spec.at("protocol_version"));
  CHECK(h.prefix.layout_hash == spec.at("layout_hash"));
  CHECK(h.prefix.server_pid == spec.at("server_pid"));
  CHECK(h.num_envs == 7);
  CHECK(h.num_groups == 3);
  CHECK(h.ring_capacity == kRingCapacity);
  CHECK(seg->size() >= h.total_bytes);
  const auto& layout = spec.at("layout");
  CHECK(layout.at("requests_offset") == h.requests_offset);
  CHECK(layout.at("completions_offset") == h.completions_offset);
  CHECK(layout.at("spec_offset") == h.spec_offset);
  const auto* table = seg->at<GroupDesc>(h.groups_offset);
  for (int g = 0; g < 3; ++g) {
    const auto& jg = layout.at("groups").at(static_cast<std::size_t>(g));
    CHECK(jg.at("first") == table[g].first);
    CHECK(jg.at("count") == table[g].count);
    for (int f = 0; f < kNumFields; ++f)
      CHECK(jg.at("offsets").at(std::string(kFields[f].name)) == table[g].offset[f]);
  }
  // The client's views are those offsets in its own mapping.
  c.reset();
  CHECK(seg->at<std::int32_t>(table[2].offset[f_env_id])[1] == c.group(2).out.env_id[1]);
  CHECK(seg->at<float>(table[1].offset[f_obs])[toy::kObsDim] == c.group(1).obs_row(1)[0]);
}

TEST_CASE("requests a client writes after its own close do not reach the next client's session",
          "[server][sessions]") {
  const std::string name = testing::unique_name("after-close");
  testing::ThreadServer srv(name, 4, 2);
  {
    Client bad(name, quick());
    bad.send_raw({static_cast<std::uint32_t>(RequestKind::close), -1, 1, 0});
    bad.send_raw({static_cast<std::uint32_t>(RequestKind::reset), 0, 2, 0});
    bad.send_raw({static_cast<std::uint32_t>(RequestKind::close), -1, 3, 0});
  }  // the server freed the slot at the first close: the rest waits in the ring
  Client good(name, quick());
  good.reset();
  good.step();
  CHECK(good.group(1).out.elapsed_step[0] == 1);
  good.close();
  CHECK(srv.logged("session 2 ended: closed by client"));
}

TEST_CASE("header bytes a client scribbles after its own close are repaired before they count",
          "[server][sessions]") {
  const std::string name = testing::unique_name("scribble-after-close");
  testing::ThreadServer srv(name, 4, 2);
  {
    Client bad(name, quick());
    bad.send_raw({static_cast<std::uint32_t>(RequestKind::close), -1, 1, 0});
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!srv.logged("session 1 ended") && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    REQUIRE(srv.logged("session 1 ended"));
    auto seg = Segment::open(name);
    REQUIRE(seg);
    seg->header().prefix.layout_hash ^= 0xFF;  // the slot is free: the next client may be here
    seg->header().groups_offset = 1ULL << 40;
  }
  Client good(name, quick());  // not "has layout ...", not "corrupt": the idle server repairs
  good.reset();
  good.step();
  good.close();
  CHECK(srv.logged("which a departed client had written to"));
}

TEST_CASE("a client that writes garbage ring indices loses its session; the server still stops",
          "[server][sessions]") {
  // Found by fuzz_server: with a write index far ahead of the read index the ring looked full
  // of requests forever, and the server, busy refusing them, never saw its stop flag.
  const std::string name = testing::unique_name("garbage-indices");
  auto srv = std::make_unique<testing::ThreadServer>(name, 4, 2);
  {
    Client bad(name, quick());
    bad.reset();
    auto seg = Segment::open(name);
    REQUIRE(seg);
    const auto requests = bad.spec().at("layout").at("requests_offset").get<std::uint64_t>();
    seg->at<RequestRing>(requests)->write_idx.store(0x4040404040404040ULL);
    ring_bell_always(seg->header().server_bell);
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!srv->logged("session 1 ended") && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    CHECK(srv->logged("session 1 ended: client corrupted the request ring (write index " +
                      std::to_string(0x4040404040404040ULL)));
  }
  Client good(name, quick());
  good.reset();
  good.step();
  CHECK(good.group(0).out.elapsed_step[0] == 1);
  good.close();
  srv.reset();  // joins the server thread: it must stop
}

TEST_CASE("a live pid written into the slot without an attach is released, then repaired",
          "[server][sessions]") {
  // Found by fuzz_server: a client whose session had ended wrote 1 into client_pid (init, which
  // is always alive) and garbage into the offsets; the slot then looked like an attach in
  // progress for ever, so the server never repaired the header and no client could connect.
  const std::string name = testing::unique_name("live-squatter");
  testing::ThreadServer srv(name, 4, 2);
  {
    auto seg = Segment::open(name);
    REQUIRE(seg);
    seg->header().client_pid.store(1);
    seg->header().groups_offset = 1ULL << 40;
  }
  {
    Client good(name, quick());  // a live holder that never attached is waited for
    good.reset();
  }
  {
    auto seg = Segment::open(name);
    REQUIRE(seg);
    seg->header().client_pid.store(1);  // and again, without a corrupt header this time
  }
  Client good(name, quick());  // waits about a second for the release and the repair
  good.reset();
  good.step();
  CHECK(good.group(1).out.elapsed_step[0] == 1);
  CHECK(srv.logged("released the slot of client pid 1 that held it for 1000 ms without attaching"));
  CHECK(srv.logged("which a departed client had written to"));
}

TEST_CASE("an attach with no live process behind it is ignored", "[server][sessions]") {
  // client_ready set by bytes, not by a client: pid 1 is alive but its start time is not 0.
  const std::string name = testing::unique_name("forged-attach");
  testing::ThreadServer srv(name, 4, 2);
  {
    auto seg = Segment::open(name);
    REQUIRE(seg);
    Header& h = seg->header();
    h.client_pid.store(1);
    h.client_start_time.store(0);
    h.client_ready.store(1);
    ring_bell_always(h.server_bell);
  }
  // Until the server has looked, the slot reads as a live attached client (a client refuses).
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!srv.logged("ignored an attach") && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  CHECK(srv.logged("ignored an attach by client pid 1 with start time 0"));
  Client good(name, quick());
  good.reset();
  good.close();
  CHECK(srv.logged("session 1: client pid " + std::to_string(::getpid()) + " attached"));
}

TEST_CASE("a client whose session the server ended is told so at once", "[server][sessions]") {
  const std::string name = testing::unique_name("ended-session");
  testing::ThreadServer srv(name, 4, 2);
  Client bad(name, quick());  // a timeout (10 s) would say "did not answer within"
  auto seg = Segment::open(name);
  REQUIRE(seg);
  const auto requests = bad.spec().at("layout").at("requests_offset").get<std::uint64_t>();
  seg->at<RequestRing>(requests)->write_idx.store(0x4040404040404040ULL);
  ring_bell_always(seg->header().server_bell);
  CHECK_THROWS_WITH(bad.collect(), Contains("ended this client's session"));
}

// ---- reset_some (protocol v3) ----------------------------------------------------------------

namespace {

void set_ops(const navenv::GroupArrays& v, std::initializer_list<int> ops,
             std::initializer_list<std::uint64_t> seeds = {}) {
  int i = 0;
  for (int op : ops) v.reset_op[i++] = static_cast<std::uint8_t>(op);
  i = 0;
  for (std::uint64_t s : seeds) v.reset_seed[i++] = s;
}

}  // namespace

TEST_CASE("reset_some resets the envs whose op says so; the other rows are not written",
          "[server][reset_some]") {
  const std::string name = testing::unique_name("reset-some");
  testing::ThreadServer srv(name, 5, 2);  // groups [0, 3) and [3, 5)
  Client c(name, quick());
  c.reset();
  for (int t = 0; t < 2; ++t) {
    fill_actions(c.group(0), 1.0f, 0.0f);
    fill_actions(c.group(1), 1.0f, 0.0f);
    c.step();
  }
  const navenv::GroupArrays& v = c.group(0);
  CHECK(v.obs_row(1)[2] == 2.0f);
  v.out.reward[0] = v.out.reward[1] = v.out.reward[2] = 55.0f;  // sentinels the server keeps
  set_ops(v, {0, 1, 2}, {0, 0, 123});
  c.submit_reset_some(0);
  CHECK(c.collect() == 0);
  CHECK(v.obs_row(0)[2] == 2.0f);  // kept: its episode runs on, its row untouched
  CHECK(v.out.reward[0] == 55.0f);
  CHECK(v.obs_row(1)[2] == 0.0f);  // reset
  CHECK(v.out.reward[1] == 0.0f);
  CHECK(v.obs_row(2)[2] == 0.0f);  // reseeded (the toy reports the seed as its task)
  CHECK(v.out.task_id[2] == 123);
  CHECK(c.group(1).obs_row(0)[2] == 2.0f);  // the other group: untouched
  fill_actions(c.group(0), 1.0f, 0.0f);
  fill_actions(c.group(1), 1.0f, 0.0f);
  c.step();
  CHECK(v.out.elapsed_step[0] == 3);
  CHECK(v.out.elapsed_step[1] == 1);

  SECTION("all keep: accepted, nothing happens") {
    set_ops(c.group(1), {0, 0});
    const int served = srv.backend().partial_resets_served;
    c.submit_reset_some(1);
    CHECK(c.collect() == 1);
    CHECK(srv.backend().partial_resets_served == served);
    CHECK(c.group(1).out.elapsed_step[0] == 3);
  }
  SECTION("Client::reset_some submits only the groups with an op") {
    set_ops(c.group(0), {0, 0, 0});
    set_ops(c.group(1), {1, 0});
    const int served = srv.backend().partial_resets_served;
    c.reset_some();
    CHECK(srv.backend().partial_resets_served == served + 1);
    CHECK(c.group(1).out.elapsed_step[0] == 0);
    CHECK(c.group(1).out.elapsed_step[1] == 3);
  }
}

TEST_CASE("reset_some is refused whole: a bad op, a partial reset before the first reset",
          "[server][reset_some][errors]") {
  const std::string name = testing::unique_name("reset-some-errors");
  testing::ThreadServer srv(name, 5, 2);
  Client c(name, quick());

  SECTION("a partial reset before the group's first reset of the session") {
    set_ops(c.group(1), {1, 0});
    c.submit_reset_some(1);
    try {
      c.collect();
      FAIL("expected an error completion");
    } catch (const RequestError& e) {
      CHECK(e.group() == 1);
      CHECK_THAT(e.what(), Contains("refused partial reset of group 1") &&
                               Contains("group 1 reset in part before its first reset"));
    }
    CHECK(srv.backend().partial_resets_served == 0);
    CHECK(srv.logged("refused partial reset of group 1"));
    c.submit_step(1);  // still not reset
    CHECK_THROWS_WITH(c.collect(), Contains("before its first reset"));
    // Every env reset (with a reseed among them) is a full reset: stepping may follow.
    set_ops(c.group(1), {2, 1}, {9, 0});
    c.submit_reset_some(1);
    CHECK(c.collect() == 1);
    c.submit_step(1);
    CHECK(c.collect() == 1);
    CHECK(c.group(1).out.elapsed_step[0] == 1);
    c.submit_step(0);  // group 0 was never reset
    CHECK_THROWS_WITH(c.collect(), Contains("group 0 stepped before its first reset"));
  }

  SECTION("an op above 2 refuses the request, naming the env; nothing changes") {
    c.reset();
    fill_actions(c.group(1), 1.0f, 0.0f);
    c.submit_step(1);
    c.collect();
    const navenv::GroupArrays& v = c.group(1);
    const std::vector<float> before(v.out.obs, v.out.obs + v.count * v.obs_dim);
    set_ops(v, {1, 3});
    c.submit_reset_some(1);
    try {
      c.collect();
      FAIL("expected an error completion");
    } catch (const RequestError& e) {
      CHECK(e.group() == 1);
      CHECK_THAT(e.what(), Contains("refused partial reset of group 1") &&
                               Contains("env 4: reset_op 3 is not 0 (keep), 1 (reset) or 2"));
    }
    CHECK(srv.backend().partial_resets_served == 0);  // the backend never saw it
    CHECK(std::equal(before.begin(), before.end(), v.out.obs));
    set_ops(v, {200, 0});
    c.submit_reset_some(1);
    CHECK_THROWS_WITH(c.collect(), Contains("env 3: reset_op 200"));
    c.submit_step(1);  // the session goes on, the envs where they were
    CHECK(c.collect() == 1);
    CHECK(v.out.elapsed_step[0] == 2);
  }

  SECTION("a backend without partial resets refuses them") {
    c.reset();
    srv.backend().partial_resets = false;
    set_ops(c.group(0), {1, 1, 1});
    c.submit_reset_some(0);
    CHECK_THROWS_WITH(c.collect(), Contains("refused partial reset of group 0") &&
                                       Contains("cannot be reset one by one"));
  }
}

TEST_CASE("reset_some reads the client's arrays once: rewriting them meanwhile changes nothing",
          "[server][reset_some]") {
  // The backend runs while the request is in flight; here it rewrites the segment's reset_op
  // and reset_seed itself (as a racing client would) before it acts. It must be handed the
  // server's copies, taken and checked before, so op 3 never reaches it.
  const std::string name = testing::unique_name("reset-some-copy");
  testing::ThreadServer srv(name, 4, 1);
  Client c(name, quick());
  c.reset();
  const navenv::GroupArrays& v = c.group(0);
  bool copies = false;
  std::vector<int> ops_seen;
  std::vector<std::uint64_t> seeds_seen;
  std::unique_lock<std::mutex> hook(srv.backend().hook_mutex);
  srv.backend().on_reset_some = [&](const navenv::GroupArrays& g, const std::uint8_t* ops,
                                    const std::uint64_t* seeds) {
    copies = ops != g.reset_op && seeds != g.reset_seed;
    for (int i = 0; i < g.count; ++i) {
      g.reset_op[i] = 3;
      g.reset_seed[i] = 1000 + static_cast<std::uint64_t>(i);
    }
    ops_seen.assign(ops, ops + g.count);
    seeds_seen.assign(seeds, seeds + g.count);
  };
  hook.unlock();
  fill_actions(v, 1.0f, 0.0f);
  c.step();
  set_ops(v, {2, 0, 1, 2}, {7, 0, 0, 8});
  c.submit_reset_some(0);
  CHECK(c.collect() == 0);
  hook.lock();
  CHECK(copies);
  CHECK(ops_seen == std::vector<int>{2, 0, 1, 2});
  CHECK(seeds_seen[0] == 7);
  CHECK(seeds_seen[3] == 8);
  CHECK(v.out.task_id[0] == 7);  // the toy: a reseeded env reports its seed
  CHECK(v.out.task_id[3] == 8);
  CHECK(v.out.elapsed_step[1] == 1);  // kept
  CHECK(v.obs_row(2)[2] == 0.0f);
  CHECK(v.reset_op[0] == 3);  // what the "racing client" left behind
  srv.backend().on_reset_some = nullptr;
  hook.unlock();
  c.submit_reset_some(0);  // now read: refused
  CHECK_THROWS_WITH(c.collect(), Contains("env 0: reset_op 3"));
}
