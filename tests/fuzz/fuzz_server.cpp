// libFuzzer target: the server's handling of requests and of header bytes a client can write.
// One input is a misbehaving session followed by a well-behaved one, on a fresh in-process
// server (toy backend). The misbehaving client sends raw requests (any kind, group, seq),
// collects or not, and overwrites bytes of the header, group table and ring indices. Whatever
// it did, once its session has ended the next client must connect, reset and step correctly;
// anything else aborts (and AddressSanitizer catches reads and writes outside the mapping).
//
// Input: a sequence of 4-byte ops {op, a, b, c}:
//   op % 8 == 0: request {kind = a % 5, group = (int8_t)b, seed = c} (send_raw)
//   op % 8 == 4: a reset_some request (kind 5) of group (int8_t)b; where that is a group, its
//                reset_op first gets 2 bits of c per env (0 keep, 1 reset, 2 reseed, 3 refused)
//                and its reset_seed c + env
//   op % 4 == 1: write byte c at offset (a | b << 8) % region of the client-writable parts
//   op % 4 == 2: collect one completion (or give up after a 20 ms request timeout)
//   op % 4 == 3: write 8 bytes of c at a ring index (op / 4 picks which)
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include "../protocol/toy_backend.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/server.hpp"
#include "navenv/protocol/wait.hpp"

namespace {

namespace proto = navenv::protocol;
using namespace std::chrono_literals;

constexpr int kEnvs = 4, kGroups = 2;

[[noreturn]] void die(const std::string& what) {
  std::fprintf(stderr, "fuzz_server: %s\n", what.c_str());
  std::abort();
}

struct ServedSegment {
  std::string name = "fuzz-server-" + std::to_string(::getpid());
  toy::Backend backend{kEnvs};
  std::atomic<bool> stop{false};
  std::atomic<int> sessions_ended{0};
  std::unique_ptr<proto::Server> server;
  std::thread thread;

  ServedSegment() {
    proto::ServerOptions o;
    o.name = name;
    o.num_envs = kEnvs;
    o.num_groups = kGroups;
    o.obs_dim = toy::kObsDim;
    o.action_dim = toy::kActionDim;
    o.env_spec = {{"env", "toy"}};
    o.spin = 0ns;
    o.log = [this](const std::string& line) {
      if (line.find(" ended: ") != std::string::npos) ++sessions_ended;
    };
    server = std::make_unique<proto::Server>(o);
    thread = std::thread([this] { server->serve(backend, stop); });
  }
  ~ServedSegment() {
    stop = true;
    if (auto seg = proto::Segment::open(name)) proto::ring_bell_always(seg->header().server_bell);
    thread.join();
  }
};

proto::ClientOptions quick(std::chrono::milliseconds request_timeout) {
  proto::ClientOptions o;
  o.connect_timeout = 2000ms;
  o.request_timeout = request_timeout;
  o.spin = 0ns;
  return o;
}

void misbehave(const std::string& name, const std::uint8_t* data, std::size_t size) {
  proto::Client bad(name, quick(20ms));  // it often waits for what never comes
  auto seg = proto::Segment::open(name);
  if (!seg) die("segment vanished");
  const nlohmann::json& layout = bad.spec().at("layout");
  const auto groups = layout.at("groups_offset").get<std::uint64_t>();
  const auto requests = layout.at("requests_offset").get<std::uint64_t>();
  const auto completions = layout.at("completions_offset").get<std::uint64_t>();
  // The writable parts, concatenated: the whole header, and the group table.
  const std::uint64_t header_part = sizeof(proto::Header);
  const std::uint64_t table_part = kGroups * sizeof(proto::GroupDesc);
  const std::uint64_t index_at[4] = {requests, requests + 64, completions, completions + 64};
  auto* base = reinterpret_cast<unsigned char*>(seg->base());
  for (std::size_t i = 0; i + 4 <= size; i += 4) {
    const std::uint8_t op = data[i], a = data[i + 1], b = data[i + 2], c = data[i + 3];
    try {
      switch (op % 4) {
        case 0: {
          const int group = static_cast<std::int8_t>(b);
          if ((op & 4) == 0) {
            bad.send_raw({static_cast<std::uint32_t>(a % 5), group, c, c});
            break;
          }
          if (group >= 0 && group < kGroups) {
            const navenv::GroupArrays& v = bad.group(group);
            for (int k = 0; k < v.count; ++k) {
              v.reset_op[k] = static_cast<std::uint8_t>((c >> (2 * (k % 4))) & 3);
              v.reset_seed[k] = static_cast<std::uint64_t>(c) + static_cast<std::uint64_t>(k);
            }
          }
          bad.send_raw({static_cast<std::uint32_t>(proto::RequestKind::reset_some), group, a, 0});
          break;
        }
        case 1: {
          const std::uint64_t off =
              (a | static_cast<std::uint64_t>(b) << 8) % (header_part + table_part);
          base[off < header_part ? off : groups + (off - header_part)] = c;
          break;
        }
        case 2: bad.collect(); break;
        case 3: {
          const std::uint64_t v = 0x0101010101010101ULL * c;
          std::memcpy(base + index_at[(op / 4) % 4], &v, sizeof v);
          break;
        }
      }
    } catch (const std::exception&) {
      // Refused requests, timeouts: expected from a misbehaving session.
    }
  }
  try {
    bad.close();
  } catch (const std::exception&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ServedSegment served;
  try {
    misbehave(served.name, data, size);
  } catch (const std::exception&) {
    return 0;  // e.g. the connect itself
  }
  // The session ended if the server could read the close; a live client that wedged its own
  // session (garbage ring indices) may do so, and then there is nothing more to check.
  const auto end = std::chrono::steady_clock::now() + 100ms;  // a readable close takes microseconds
  while (std::chrono::steady_clock::now() < end && served.sessions_ended.load() == 0)
    std::this_thread::sleep_for(1ms);
  if (served.sessions_ended.load() == 0) return 0;
  // The next, well-behaved client is served correctly.
  try {
    proto::Client good(served.name, quick(2000ms));
    if (good.num_envs() != kEnvs || good.num_groups() != kGroups) die("wrong shape");
    good.reset();
    for (int g = 0; g < kGroups; ++g) {
      const auto& v = good.group(g);
      for (int k = 0; k < v.count * v.action_dim; ++k) v.actions[k] = 0.5f;
    }
    good.step();
    for (int g = 0; g < kGroups; ++g) {
      const auto& v = good.group(g);
      for (int k = 0; k < v.count; ++k)
        if (v.out.env_id[k] != v.first + k || v.out.elapsed_step[k] != 1)
          die("group " + std::to_string(g) + " row " + std::to_string(k) + " is wrong");
    }
    // A partial reset (whatever the misbehaving client left in reset_op): env 0 of each group
    // starts over, the others run on.
    for (int g = 0; g < kGroups; ++g) {
      const auto& v = good.group(g);
      for (int k = 0; k < v.count; ++k) v.reset_op[k] = k == 0 ? 1 : 0;
    }
    good.reset_some();
    for (int g = 0; g < kGroups; ++g) {
      const auto& v = good.group(g);
      for (int k = 0; k < v.count; ++k)
        if (v.out.elapsed_step[k] != (k == 0 ? 0 : 1))
          die("group " + std::to_string(g) + " row " + std::to_string(k) +
              " is wrong after reset_some");
    }
    good.close();
  } catch (const std::exception& e) {
    die(std::string("the next client was not served: ") + e.what());
  }
  return 0;
}
