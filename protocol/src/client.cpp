#include "navenv/protocol/client.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <thread>

#include "navenv/protocol/wait.hpp"
#include "navenv/util/json_file.hpp"

namespace navenv::protocol {

namespace {

using namespace std::chrono_literals;
using clock_type = std::chrono::steady_clock;

std::string hex(std::uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%016llx", static_cast<unsigned long long>(v));
  return b;
}

std::string seconds(std::chrono::milliseconds d) {
  char b[32];
  std::snprintf(b, sizeof b, "%g s", static_cast<double>(d.count()) / 1000.0);
  return b;
}

}  // namespace

std::string Client::who() const {
  return "navenv server '" + name_ + "'" +
         (server_pid_ ? " (pid " + std::to_string(server_pid_) + ")" : "");
}

void Client::fail(const std::string& what) const { throw ServerError(who() + " " + what); }

void Client::check_owner() const {
  owner_.check("this client of " + who(), "connect a new client in the child");
}

// A wait the caller gives up (Ctrl-C) counts as a timed-out one: close() does not wait again.
void Client::poll_interrupt() {
  if (!opts_.interrupt) return;
  try {
    opts_.interrupt();
  } catch (...) {
    unresponsive_ = true;
    throw;
  }
}

// Checks every size and offset of the header and the group table against the segment's size
// and against the layout both sides compute from the dims, so that a segment a misbehaving
// client scribbled over cannot make this one read or write outside the mapping.
std::string Client::check_layout() {
  const Header& h = seg_->header();
  const std::size_t size = seg_->size();
  std::string problem;
  auto bad = [&](const std::string& what) {
    if (problem.empty()) problem = "segment " + shm_path(name_) + " is corrupt: " + what;
  };
  if (h.prefix.header_bytes != sizeof(Header))
    bad("header_bytes " + std::to_string(h.prefix.header_bytes) + ", expected " +
        std::to_string(sizeof(Header)));
  if (h.total_bytes > size)
    bad("total_bytes " + std::to_string(h.total_bytes) + " but the segment has " +
        std::to_string(size) + " bytes (truncated?)");
  if (!problem.empty()) return problem;
  if (h.ring_capacity != kRingCapacity || h.num_fields != kNumFields)
    bad("ring_capacity " + std::to_string(h.ring_capacity) + ", num_fields " +
        std::to_string(h.num_fields) + ", expected " + std::to_string(kRingCapacity) + ", " +
        std::to_string(kNumFields));
  // Bounded before compute_layout multiplies them; every array needs at least a byte per env.
  const std::uint64_t envs = h.num_envs, obs = h.obs_dim, act = h.action_dim;
  if (envs < 1 || envs > size || h.num_groups < 1 || h.num_groups > kMaxGroups ||
      h.num_groups > envs || obs < 1 || act < 1 || obs > size / (4 * envs) ||
      act > size / (4 * envs) || h.spec_bytes > size)
    bad("num_envs " + std::to_string(envs) + ", num_groups " + std::to_string(h.num_groups) +
        ", obs_dim " + std::to_string(obs) + ", action_dim " + std::to_string(act) +
        ", spec_bytes " + std::to_string(h.spec_bytes) + " do not fit in " + std::to_string(size) +
        " bytes");
  if (!problem.empty()) return problem;
  Layout l;
  try {
    l = compute_layout(static_cast<int>(envs), static_cast<int>(h.num_groups),
                       static_cast<int>(obs), static_cast<int>(act),
                       static_cast<std::size_t>(h.spec_bytes));
  } catch (const std::exception& e) {
    bad(e.what());
    return problem;
  }
  if (l.total_bytes > size || l.total_bytes != h.total_bytes || l.spec_offset != h.spec_offset ||
      l.groups_offset != h.groups_offset || l.requests_offset != h.requests_offset ||
      l.completions_offset != h.completions_offset)
    bad("offsets or total_bytes differ from the layout of " + std::to_string(envs) + " envs in " +
        std::to_string(h.num_groups) + " groups");
  if (!problem.empty()) return problem;
  const auto* table = seg_->at<GroupDesc>(l.groups_offset);
  for (int g = 0; g < l.num_groups; ++g)
    if (std::memcmp(&table[g], &l.groups[static_cast<std::size_t>(g)], sizeof(GroupDesc)) != 0)
      bad("group table entry " + std::to_string(g) + " differs from the layout");
  if (problem.empty()) layout_ = l;
  return problem;
}

void Client::check_server() const {
  const Header& h = seg_->header();
  if (h.prefix.state.load(std::memory_order_acquire) == kClosed) fail("shut down");
  if (!process_alive(server_pid_, server_start_)) fail("died");
  // The server ends a session whose rings the client corrupted, and frees the slot.
  if (h.client_pid.load(std::memory_order_acquire) != attached_pid_)
    fail("ended this client's session (slot now held by pid " +
         std::to_string(h.client_pid.load(std::memory_order_relaxed)) + ")");
}

// What a step of an attach found: ok (passed; after claim_slot, attached), a reason to try
// again (after 10 ms, or at once), or an error to throw.
struct Client::Attempt {
  enum class Kind { ok, retry, retry_now, fatal };
  Kind kind = Kind::retry;
  std::string why;
  bool server_died = false;  // reported as such at the deadline, not as "not available"

  static Attempt ok() { return {Kind::ok, {}, false}; }
  static Attempt retry(std::string why) { return {Kind::retry, std::move(why), false}; }
  static Attempt fatal(std::string why) { return {Kind::fatal, std::move(why), false}; }
  static Attempt died(std::string why) { return {Kind::retry, std::move(why), true}; }
  // A condition the server repairs: waited for until the deadline, then fatal.
  static Attempt until(clock_type::time_point deadline, std::string why, bool died = false) {
    Attempt a{Kind::retry, std::move(why), died};
    if (clock_type::now() + 10ms > deadline) a.kind = Kind::fatal;
    return a;
  }
};

Client::Client(const std::string& name, ClientOptions opts) : name_(name), opts_(opts) {
  shm_object_name(name);  // validates the name
  const auto deadline = clock_type::now() + opts_.connect_timeout;
  Attempt last = Attempt::retry("no segment " + shm_path(name));
  clock_type::time_point first_mismatch{};  // of a mismatch still seen; {} if none
  // Every retry but retry_now sleeps 10 ms first; the interrupt hook runs once per retry.
  for (bool retry = false;; retry = true) {
    if (retry) poll_interrupt();
    if (clock_type::now() > deadline) give_up(last);
    last = try_attach(deadline, first_mismatch);
    if (last.kind == Attempt::Kind::ok) break;
    if (last.kind == Attempt::Kind::fatal) fail(last.why);
    seg_.reset();
    if (last.kind == Attempt::Kind::retry) std::this_thread::sleep_for(10ms);
  }
  map_session();
}

void Client::give_up(const Attempt& last) {
  if (last.server_died) fail(last.why);
  server_pid_ = 0;
  fail("not available after " + seconds(opts_.connect_timeout) + ": " + last.why);
}

Client::Attempt Client::try_attach(clock_type::time_point deadline,
                                   clock_type::time_point& first_mismatch) {
  if (Attempt a = open_segment(); a.kind != Attempt::Kind::ok) return a;
  if (Attempt a = check_created(); a.kind != Attempt::Kind::ok) return a;
  if (Attempt a = check_version(deadline, first_mismatch); a.kind != Attempt::Kind::ok) return a;
  if (Attempt a = check_running(deadline); a.kind != Attempt::Kind::ok) return a;
  // A server repairs a scribbled-over header while idle: wait for that until the deadline.
  if (std::string problem = check_layout(); !problem.empty())
    return Attempt::until(deadline, problem);
  return claim_slot();
}

Client::Attempt Client::open_segment() {
  seg_ = Segment::open(name_);
  if (!seg_) return Attempt::retry("no segment " + shm_path(name_) + " (is the server running?)");
  if (seg_->size() < sizeof(StablePrefix))
    return Attempt::retry("segment " + shm_path(name_) + " is still being created");
  return Attempt::ok();
}

Client::Attempt Client::check_created() {
  const Header& h = seg_->header();
  const std::uint32_t state = h.prefix.state.load(std::memory_order_acquire);
  server_pid_ = h.prefix.server_pid;
  server_start_ = h.prefix.server_start_time;
  if (state != kCreating) return Attempt::ok();
  if (server_pid_ != 0 && !process_alive(server_pid_, server_start_))
    return Attempt::died("died while creating its segment " + shm_path(name_));
  return Attempt::retry("segment " + shm_path(name_) + " is still being created");
}

Client::Attempt Client::check_version(clock_type::time_point deadline,
                                      clock_type::time_point& first_mismatch) const {
  const Header& h = seg_->header();
  std::string mismatch = seg_->not_navenv();
  if (mismatch.empty() && h.prefix.version != kProtocolVersion)
    mismatch = "speaks protocol version " + std::to_string(h.prefix.version) +
               ", this client speaks version " + std::to_string(kProtocolVersion);
  else if (mismatch.empty() && h.prefix.layout_hash != layout_hash())
    mismatch = "has layout " + hex(h.prefix.layout_hash) + ", this client has layout " +
               hex(layout_hash()) + " (both protocol version " + std::to_string(kProtocolVersion) +
               ": rebuild one of them)";
  if (mismatch.empty()) {
    first_mismatch = {};
    return Attempt::ok();
  }
  // A server repairs bytes a departed client scribbled over within a slice: a mismatch counts
  // once it has lasted a few slices.
  const auto now = clock_type::now();
  if (first_mismatch == clock_type::time_point{}) first_mismatch = now;
  if (now - first_mismatch >= 4 * std::chrono::milliseconds(kSliceMs) || now + 10ms > deadline)
    return Attempt::fatal(mismatch);
  return Attempt::retry(mismatch);
}

Client::Attempt Client::check_running(clock_type::time_point deadline) const {
  if (seg_->header().prefix.state.load(std::memory_order_acquire) == kClosed)
    return Attempt::retry("shut down");
  // Stale: a restarting server will reclaim it, so wait for that until the deadline.
  if (!process_alive(server_pid_, server_start_))
    return Attempt::until(deadline, "died (stale segment " + shm_path(name_) + ")", true);
  return Attempt::ok();
}

Client::Attempt Client::claim_slot() {
  Header& h = seg_->header();
  const int my_pid = static_cast<int>(::getpid());
  int expected = 0;
  if (!h.client_pid.compare_exchange_strong(expected, my_pid, std::memory_order_acq_rel)) {
    // A live holder that has not announced itself is attaching, or is bytes the server frees
    // within a second: only an announced one is a session.
    const bool alive = process_alive(expected, 0);
    if (alive && h.client_ready.load(std::memory_order_acquire) == 1)
      return Attempt::fatal("already has a client attached (pid " + std::to_string(expected) +
                            "); one client at a time");
    if (expected == kSlotRepairing) return Attempt::retry("the server is repairing its segment");
    if (alive)
      return Attempt::retry("still held by pid " + std::to_string(expected) +
                            ", which never attached");
    return Attempt::retry("still held by dead client pid " +
                          std::to_string(expected));  // the server frees it
  }
  // The slot is ours and the server reads the rings only after client_ready: empty them, in
  // case a departed client wrote requests after its session ended.
  seg_->at<RequestRing>(layout_.requests_offset)->reset();
  seg_->at<CompletionRing>(layout_.completions_offset)->reset();
  h.client_start_time.store(process_start_time(my_pid), std::memory_order_relaxed);
  h.client_ready.store(1, std::memory_order_release);
  ring_bell_always(h.server_bell);
  // A server frees a slot held for a second without client_ready: if that was this client
  // (descheduled between the two stores), the attach did not happen, so try again at once.
  if (h.client_pid.load(std::memory_order_acquire) != my_pid)
    return {Attempt::Kind::retry_now, "the server released this client's slot while it attached",
            false};
  attached_pid_ = my_pid;
  return Attempt::ok();
}

// From here on only the checked copy of the layout is used, never the header's offsets.
void Client::map_session() {
  num_envs_ = layout_.num_envs;
  obs_dim_ = layout_.obs_dim;
  action_dim_ = layout_.action_dim;
  requests_ = seg_->at<RequestRing>(layout_.requests_offset);
  completions_ = seg_->at<CompletionRing>(layout_.completions_offset);
  try {
    // The shared reader: what another process wrote is held to the files' depth limit too.
    spec_ = parse_json_text(
        std::string(reinterpret_cast<const char*>(seg_->base() + layout_.spec_offset),
                    static_cast<std::size_t>(layout_.spec_bytes)),
        "spec");
  } catch (const std::exception& e) {
    close();
    fail(std::string("has an unreadable spec: ") + e.what());
  }
  for (int g = 0; g < layout_.num_groups; ++g)
    views_.push_back(group_arrays(seg_->base(), layout_.groups[static_cast<std::size_t>(g)], g,
                                  obs_dim_, action_dim_));
  in_flight_.assign(views_.size(), 0);
}

Client::~Client() {
  try {
    close();
  } catch (...) {
    // The server is gone: nothing to release.
  }
}

void Client::push(const Request& r) {
  check_owner();
  if (closed_) throw std::logic_error("navenv client: " + who() + " connection is closed");
  Header& h = seg_->header();
  auto& requests = *requests_;
  if (!requests.try_push(r)) {
    const auto deadline = clock_type::now() + opts_.request_timeout;
    auto on_slice = [&] {
      poll_interrupt();
      check_server();
      if (clock_type::now() > deadline) {
        unresponsive_ = true;
        fail("did not take a request for " + seconds(opts_.request_timeout));
      }
      return true;
    };
    wait_on(
        h.client_bell, [&] { return requests.writable(); }, on_slice, std::chrono::nanoseconds(0));
    requests.try_push(r);
  }
  ring_bell(h.server_bell);
}

void Client::send_raw(const Request& r) { push(r); }

void Client::submit(int g, RequestKind kind, std::uint64_t seed) {
  check_owner();
  if (g < 0 || g >= num_groups())
    throw std::out_of_range("navenv client: group " + std::to_string(g) + " out of range");
  if (in_flight_[static_cast<std::size_t>(g)])
    throw std::logic_error("navenv client: group " + std::to_string(g) + " is already in flight");
  push({static_cast<std::uint32_t>(kind), g, ++seq_, seed});
  in_flight_[static_cast<std::size_t>(g)] = 1;
  ++pending_;
}

void Client::submit_step(int g) { submit(g, RequestKind::step, 0); }

void Client::submit_reset(int g) { submit(g, RequestKind::reset, 0); }

void Client::submit_reset(int g, std::uint64_t seed) { submit(g, RequestKind::reset_seeded, seed); }

void Client::submit_reset_some(int g) { submit(g, RequestKind::reset_some, 0); }

int Client::take(const Completion& c) {
  const int g = c.group;
  if (g >= 0 && g < num_groups() && in_flight_[static_cast<std::size_t>(g)]) {
    in_flight_[static_cast<std::size_t>(g)] = 0;
    --pending_;
  }
  if (c.status != static_cast<std::uint32_t>(Status::ok)) {
    const char* kind =
        c.kind == static_cast<std::uint32_t>(RequestKind::step)           ? "step"
        : c.kind == static_cast<std::uint32_t>(RequestKind::reset)        ? "reset"
        : c.kind == static_cast<std::uint32_t>(RequestKind::reset_seeded) ? "seeded reset"
        : c.kind == static_cast<std::uint32_t>(RequestKind::reset_some)   ? "partial reset"
                                                                          : "request";
    throw RequestError(who() + " refused " + kind + " of group " + std::to_string(g) + ": " +
                           std::string(c.message, strnlen(c.message, kMessageBytes)),
                       g);
  }
  return g;
}

std::optional<int> Client::try_collect() {
  check_owner();
  if (closed_) throw std::logic_error("navenv client: " + who() + " connection is closed");
  auto& completions = *completions_;
  const Completion* c = completions.front();
  if (!c) {
    check_server();
    return std::nullopt;
  }
  const Completion copy = *c;
  completions.pop();
  return take(copy);
}

int Client::collect() {
  check_owner();
  if (closed_) throw std::logic_error("navenv client: " + who() + " connection is closed");
  Header& h = seg_->header();
  auto& completions = *completions_;
  const auto deadline = clock_type::now() + opts_.request_timeout;
  auto on_slice = [&] {
    poll_interrupt();
    check_server();
    if (clock_type::now() > deadline) {
      unresponsive_ = true;
      fail("did not answer within " + seconds(opts_.request_timeout) + " (" +
           std::to_string(pending_) + " requests in flight)");
    }
    return true;
  };
  wait_on(
      h.client_bell, [&] { return completions.readable(); }, on_slice, opts_.spin);
  const Completion copy = *completions.front();
  completions.pop();
  return take(copy);
}

// Collects every pending group; the first refused request is rethrown once all are back, so
// no completion is left in the ring.
void Client::collect_all() {
  std::optional<RequestError> first;
  while (pending_ > 0) {
    try {
      collect();
    } catch (const RequestError& e) {
      if (!first) first = e;
    }
  }
  if (first) throw *first;
}

void Client::reset() {
  check_owner();
  for (int g = 0; g < num_groups(); ++g) submit_reset(g);
  collect_all();
}

void Client::reset(std::uint64_t seed) {
  check_owner();
  for (int g = 0; g < num_groups(); ++g) submit_reset(g, seed);
  collect_all();
}

void Client::reset_some() {
  check_owner();
  for (int g = 0; g < num_groups(); ++g) {
    const GroupArrays& v = views_[static_cast<std::size_t>(g)];
    if (std::any_of(v.reset_op, v.reset_op + v.count, [](std::uint8_t op) { return op != 0; }))
      submit_reset_some(g);
  }
  collect_all();
}

void Client::step() {
  check_owner();
  for (int g = 0; g < num_groups(); ++g) submit_step(g);
  collect_all();
}

void Client::close() {
  if (closed_ || !seg_) return;
  closed_ = true;
  // A forked child's copy: the session and the segment are the parent's. Only the mapping,
  // this process's own, goes (with the destructor).
  if (!owner_.here()) return;
  Header& h = seg_->header();
  const int my_pid = static_cast<int>(::getpid());
  if (h.prefix.state.load(std::memory_order_acquire) != kReady ||
      !process_alive(server_pid_, server_start_) || !requests_)
    return;
  if (!requests_->try_push({static_cast<std::uint32_t>(RequestKind::close), -1, ++seq_, 0})) return;
  ring_bell(h.server_bell);
  // A server that did not answer within the request timeout had its one wait: the close
  // request is queued for it, and this process does not wait a second time.
  if (unresponsive_) return;
  // Wait until the server has released the slot, so the next client (maybe this process) can
  // attach at once.
  const auto deadline = clock_type::now() + opts_.request_timeout;
  wait_on(
      h.client_bell, [&] { return h.client_pid.load(std::memory_order_acquire) != my_pid; },
      [&] {
        poll_interrupt();
        return h.prefix.state.load(std::memory_order_acquire) == kReady &&
               process_alive(server_pid_, server_start_) && clock_type::now() < deadline;
      },
      std::chrono::nanoseconds(0));
}

}  // namespace navenv::protocol
