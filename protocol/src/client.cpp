#include "navenv/protocol/client.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <thread>

#include "navenv/protocol/wait.hpp"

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

void Client::check_server() const {
  const Header& h = seg_->header();
  if (h.prefix.state.load(std::memory_order_acquire) == kClosed) fail("shut down");
  if (!process_alive(server_pid_, server_start_)) fail("died");
}

Client::Client(const std::string& name, ClientOptions opts) : name_(name), opts_(opts) {
  shm_object_name(name);  // validates the name
  const auto deadline = clock_type::now() + opts_.connect_timeout;
  const int my_pid = static_cast<int>(::getpid());
  std::string last = "no segment " + shm_path(name);
  while (true) {
    if (clock_type::now() > deadline) {
      if (last.rfind("died", 0) == 0) fail(last);
      server_pid_ = 0;
      fail("not available after " + seconds(opts_.connect_timeout) + ": " + last);
    }
    seg_ = Segment::open(name);
    if (!seg_) {
      last = "no segment " + shm_path(name) + " (is the server running?)";
      std::this_thread::sleep_for(10ms);
      continue;
    }
    if (seg_->size() < sizeof(StablePrefix)) {
      last = "segment " + shm_path(name) + " is still being created";
      seg_.reset();
      std::this_thread::sleep_for(10ms);
      continue;
    }
    Header& h = seg_->header();
    const std::uint32_t state = h.prefix.state.load(std::memory_order_acquire);
    server_pid_ = h.prefix.server_pid;
    server_start_ = h.prefix.server_start_time;
    if (state == kCreating) {
      last = "segment " + shm_path(name) + " is still being created";
      if (server_pid_ != 0 && !process_alive(server_pid_, server_start_))
        last = "died while creating its segment " + shm_path(name);
      seg_.reset();
      std::this_thread::sleep_for(10ms);
      continue;
    }
    if (h.prefix.magic != kMagic)
      fail("segment " + shm_path(name) + " is not a navenv segment (bad magic)");
    if (h.prefix.version != kProtocolVersion)
      fail("speaks protocol version " + std::to_string(h.prefix.version) +
           ", this client speaks version " + std::to_string(kProtocolVersion));
    if (h.prefix.layout_hash != layout_hash())
      fail("has layout " + hex(h.prefix.layout_hash) + ", this client has layout " +
           hex(layout_hash()) + " (both protocol version " + std::to_string(kProtocolVersion) +
           ": rebuild one of them)");
    if (state == kClosed) {
      last = "shut down";
      seg_.reset();
      std::this_thread::sleep_for(10ms);
      continue;
    }
    if (!process_alive(server_pid_, server_start_)) {
      // Stale: a restarting server will reclaim it, so wait for that until the deadline.
      last = "died (stale segment " + shm_path(name) + ")";
      if (clock_type::now() + 10ms > deadline) fail(last);
      seg_.reset();
      std::this_thread::sleep_for(10ms);
      continue;
    }
    if (h.prefix.header_bytes != sizeof(Header) || seg_->size() < h.total_bytes)
      fail("segment " + shm_path(name) + " is truncated (" + std::to_string(seg_->size()) + " of " +
           std::to_string(h.total_bytes) + " bytes)");
    int expected = 0;
    if (!h.client_pid.compare_exchange_strong(expected, my_pid, std::memory_order_acq_rel)) {
      if (process_alive(expected, 0))
        fail("already has a client attached (pid " + std::to_string(expected) +
             "); one client at a time");
      last = "still held by dead client pid " + std::to_string(expected);  // the server frees it
      seg_.reset();
      std::this_thread::sleep_for(10ms);
      continue;
    }
    h.client_start_time.store(process_start_time(my_pid), std::memory_order_relaxed);
    h.client_ready.store(1, std::memory_order_release);
    ring_bell_always(h.server_bell);
    break;
  }

  Header& h = seg_->header();
  num_envs_ = static_cast<int>(h.num_envs);
  obs_dim_ = static_cast<int>(h.obs_dim);
  action_dim_ = static_cast<int>(h.action_dim);
  try {
    spec_ = nlohmann::json::parse(
        std::string(reinterpret_cast<const char*>(seg_->base() + h.spec_offset),
                    static_cast<std::size_t>(h.spec_bytes)));
  } catch (const nlohmann::json::exception& e) {
    close();
    fail(std::string("has an unreadable spec: ") + e.what());
  }
  const auto* table = seg_->at<GroupDesc>(h.groups_offset);
  for (int g = 0; g < static_cast<int>(h.num_groups); ++g)
    views_.push_back(group_arrays(seg_->base(), table[g], g, obs_dim_, action_dim_));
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
  if (closed_) throw std::logic_error("navenv client: " + who() + " connection is closed");
  Header& h = seg_->header();
  auto& requests = *seg_->at<RequestRing>(h.requests_offset);
  if (!requests.try_push(r)) {
    const auto deadline = clock_type::now() + opts_.request_timeout;
    auto on_slice = [&] {
      check_server();
      if (clock_type::now() > deadline)
        fail("did not take a request for " + seconds(opts_.request_timeout));
      return true;
    };
    wait_on(
        h.client_bell, [&] { return requests.writable(); }, on_slice, std::chrono::nanoseconds(0));
    requests.try_push(r);
  }
  ring_bell(h.server_bell);
}

void Client::send_raw(const Request& r) { push(r); }

void Client::submit_step(int g) {
  if (g < 0 || g >= num_groups())
    throw std::out_of_range("navenv client: group " + std::to_string(g) + " out of range");
  if (in_flight_[static_cast<std::size_t>(g)])
    throw std::logic_error("navenv client: group " + std::to_string(g) + " is already in flight");
  push({static_cast<std::uint32_t>(RequestKind::step), g, ++seq_});
  in_flight_[static_cast<std::size_t>(g)] = 1;
  ++pending_;
}

void Client::submit_reset(int g) {
  if (g < 0 || g >= num_groups())
    throw std::out_of_range("navenv client: group " + std::to_string(g) + " out of range");
  if (in_flight_[static_cast<std::size_t>(g)])
    throw std::logic_error("navenv client: group " + std::to_string(g) + " is already in flight");
  push({static_cast<std::uint32_t>(RequestKind::reset), g, ++seq_});
  in_flight_[static_cast<std::size_t>(g)] = 1;
  ++pending_;
}

int Client::take(const Completion& c) {
  const int g = c.group;
  if (g >= 0 && g < num_groups() && in_flight_[static_cast<std::size_t>(g)]) {
    in_flight_[static_cast<std::size_t>(g)] = 0;
    --pending_;
  }
  if (c.status != static_cast<std::uint32_t>(Status::ok)) {
    const char* kind = c.kind == static_cast<std::uint32_t>(RequestKind::step)    ? "step"
                       : c.kind == static_cast<std::uint32_t>(RequestKind::reset) ? "reset"
                                                                                  : "request";
    throw RequestError(who() + " refused " + kind + " of group " + std::to_string(g) + ": " +
                           std::string(c.message, strnlen(c.message, kMessageBytes)),
                       g);
  }
  return g;
}

std::optional<int> Client::try_collect() {
  if (closed_) throw std::logic_error("navenv client: " + who() + " connection is closed");
  Header& h = seg_->header();
  auto& completions = *seg_->at<CompletionRing>(h.completions_offset);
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
  if (closed_) throw std::logic_error("navenv client: " + who() + " connection is closed");
  Header& h = seg_->header();
  auto& completions = *seg_->at<CompletionRing>(h.completions_offset);
  const auto deadline = clock_type::now() + opts_.request_timeout;
  auto on_slice = [&] {
    check_server();
    if (clock_type::now() > deadline)
      fail("did not answer within " + seconds(opts_.request_timeout) + " (" +
           std::to_string(pending_) + " requests in flight)");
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
  for (int g = 0; g < num_groups(); ++g) submit_reset(g);
  collect_all();
}

void Client::step() {
  for (int g = 0; g < num_groups(); ++g) submit_step(g);
  collect_all();
}

void Client::close() {
  if (closed_ || !seg_) return;
  closed_ = true;
  Header& h = seg_->header();
  const int my_pid = static_cast<int>(::getpid());
  if (h.prefix.state.load(std::memory_order_acquire) != kReady ||
      !process_alive(server_pid_, server_start_))
    return;
  auto& requests = *seg_->at<RequestRing>(h.requests_offset);
  if (!requests.try_push({static_cast<std::uint32_t>(RequestKind::close), -1, ++seq_})) return;
  ring_bell(h.server_bell);
  // Wait until the server has released the slot, so the next client (maybe this process) can
  // attach at once.
  const auto deadline = clock_type::now() + opts_.request_timeout;
  wait_on(
      h.client_bell, [&] { return h.client_pid.load(std::memory_order_acquire) != my_pid; },
      [&] {
        return h.prefix.state.load(std::memory_order_acquire) == kReady &&
               process_alive(server_pid_, server_start_) && clock_type::now() < deadline;
      },
      std::chrono::nanoseconds(0));
}

}  // namespace navenv::protocol
