#include "navenv/protocol/server.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <new>
#include <stdexcept>
#include <thread>

#include "navenv/protocol/wait.hpp"

namespace navenv::protocol {

namespace {

using namespace std::chrono_literals;

void copy_message(Completion& c, const char* msg) {
  std::strncpy(c.message, msg, kMessageBytes - 1);
  c.message[kMessageBytes - 1] = '\0';
}

const char* kind_name(std::uint32_t k) {
  switch (static_cast<RequestKind>(k)) {
    case RequestKind::step: return "step";
    case RequestKind::reset: return "reset";
    case RequestKind::close: return "close";
  }
  return "unknown request";
}

nlohmann::json layout_json(const Layout& l) {
  nlohmann::json fields = nlohmann::json::array();
  for (const auto& f : kFields) {
    const char* width = f.width == FieldWidth::obs      ? "obs_dim"
                        : f.width == FieldWidth::action ? "action_dim"
                                                        : "1";
    fields.push_back(
        {{"name", std::string(f.name)}, {"type", field_type_name(f.type)}, {"per_env", width}});
  }
  nlohmann::json groups = nlohmann::json::array();
  for (int g = 0; g < l.num_groups; ++g) {
    const GroupDesc& d = l.groups[static_cast<std::size_t>(g)];
    nlohmann::json off = nlohmann::json::object();
    for (int f = 0; f < kNumFields; ++f) off[std::string(kFields[f].name)] = d.offset[f];
    groups.push_back({{"first", d.first}, {"count", d.count}, {"offsets", off}});
  }
  return {{"header_bytes", sizeof(Header)},
          {"spec_offset", l.spec_offset},
          {"groups_offset", l.groups_offset},
          {"requests_offset", l.requests_offset},
          {"completions_offset", l.completions_offset},
          {"ring_capacity", kRingCapacity},
          {"request_bytes", sizeof(Request)},
          {"completion_bytes", sizeof(Completion)},
          {"fields", fields},
          {"groups", groups}};
}

}  // namespace

Server::Server(ServerOptions opts) : opts_(std::move(opts)) {
  if (!opts_.log) opts_.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  const int pid = static_cast<int>(::getpid());
  const std::uint64_t start = process_start_time(pid);

  // The spec lists the layout; its own length does not move any offset (it comes last).
  layout_ = compute_layout(opts_.num_envs, opts_.num_groups, opts_.obs_dim, opts_.action_dim, 0);
  spec_ = opts_.env_spec;
  spec_["protocol_version"] = kProtocolVersion;
  spec_["layout_hash"] = layout_hash();
  spec_["name"] = opts_.name;
  spec_["server_pid"] = pid;
  spec_["num_envs"] = opts_.num_envs;
  spec_["num_groups"] = opts_.num_groups;
  spec_["obs_dim"] = opts_.obs_dim;
  spec_["action_dim"] = opts_.action_dim;
  spec_["layout"] = layout_json(layout_);
  const std::string text = spec_.dump();
  layout_ = compute_layout(opts_.num_envs, opts_.num_groups, opts_.obs_dim, opts_.action_dim,
                           text.size());

  for (int attempt = 0; !seg_; ++attempt) {
    if (attempt == 20)
      throw std::runtime_error("cannot create " + shm_path(opts_.name) + ": it keeps reappearing");
    seg_ = Segment::create(opts_.name, layout_.total_bytes);
    if (seg_) break;
    // The name exists: a live server (refuse), one being created (wait), or a stale one.
    auto old = Segment::open(opts_.name);
    if (!old) continue;  // removed meanwhile
    int old_pid = 0;
    std::uint32_t old_state = kCreating;
    bool stale = false;
    for (int i = 0; i < 200 && !stale;
         ++i) {  // up to 2 s for a creator to publish or a closer to go
      if (old->size() >= sizeof(StablePrefix)) {
        const StablePrefix& p = old->header().prefix;
        old_state = p.state.load(std::memory_order_acquire);
        old_pid = p.server_pid;
        const bool alive = old_pid != 0 && process_alive(old_pid, p.server_start_time);
        if (alive && old_state != kClosed)
          throw std::runtime_error("navenv server '" + opts_.name + "' is already running (pid " +
                                   std::to_string(old_pid) + ", segment " + shm_path(opts_.name) +
                                   "); stop it or choose another --name");
        // A closing server removes its own segment: wait, or its removal would hit ours.
        stale = !alive && (old_state != kCreating || old_pid != 0);
        if (stale) break;
      }
      std::this_thread::sleep_for(10ms);
      old = Segment::open(opts_.name);
      if (!old) break;
    }
    if (!old) continue;
    if (!stale && old->size() >= sizeof(StablePrefix) &&
        old->header().prefix.state.load() == kClosed)
      throw std::runtime_error("navenv server '" + opts_.name + "' (pid " +
                               std::to_string(old_pid) +
                               ") is still shutting down after 2 s; try again");
    Segment::remove(opts_.name);
    log("navenv server '" + opts_.name + "': reclaimed stale segment " + shm_path(opts_.name) +
        (old_pid ? " of dead server pid " + std::to_string(old_pid)
                 : std::string(" (never initialised)")));
  }

  std::byte* base = seg_->base();
  Header* h = new (base) Header();
  h->prefix.server_pid = pid;  // first, so a concurrent starter sees a live owner
  h->prefix.server_start_time = start;
  h->prefix.version = kProtocolVersion;
  h->prefix.magic = kMagic;
  h->prefix.layout_hash = layout_hash();
  h->prefix.header_bytes = sizeof(Header);
  h->total_bytes = layout_.total_bytes;
  h->num_envs = static_cast<std::uint32_t>(layout_.num_envs);
  h->num_groups = static_cast<std::uint32_t>(layout_.num_groups);
  h->obs_dim = static_cast<std::uint32_t>(layout_.obs_dim);
  h->action_dim = static_cast<std::uint32_t>(layout_.action_dim);
  h->spec_offset = layout_.spec_offset;
  h->spec_bytes = layout_.spec_bytes;
  h->groups_offset = layout_.groups_offset;
  h->requests_offset = layout_.requests_offset;
  h->completions_offset = layout_.completions_offset;
  h->ring_capacity = static_cast<std::uint32_t>(kRingCapacity);
  h->num_fields = static_cast<std::uint32_t>(kNumFields);
  std::memcpy(base + layout_.spec_offset, text.data(), text.size());
  auto* table = seg_->at<GroupDesc>(layout_.groups_offset);
  for (int g = 0; g < layout_.num_groups; ++g) {
    table[g] = layout_.groups[static_cast<std::size_t>(g)];
    groups_.push_back(group_arrays(base, table[g], g, layout_.obs_dim, layout_.action_dim));
  }
  new (seg_->at<RequestRing>(layout_.requests_offset)) RequestRing();
  new (seg_->at<CompletionRing>(layout_.completions_offset)) CompletionRing();
  reset_done_.assign(static_cast<std::size_t>(layout_.num_groups), 0);
  h->prefix.state.store(kReady, std::memory_order_release);
}

Server::~Server() {
  if (!seg_) return;
  Header& h = seg_->header();
  h.prefix.state.store(kClosed, std::memory_order_release);
  ring_bell_always(h.client_bell);
  Segment::remove(opts_.name);
}

std::uint64_t Server::sessions() const {
  return seg_->header().session.load(std::memory_order_acquire);
}

void Server::log(const std::string& line) const { opts_.log(line); }

void Server::serve(Backend& backend, const std::atomic<bool>& stop) {
  while (!stop.load(std::memory_order_relaxed)) {
    if (!wait_for_client(stop)) break;
    run_session(backend, stop);
  }
}

bool Server::wait_for_client(const std::atomic<bool>& stop) {
  Header& h = seg_->header();
  auto ready = [&] { return h.client_ready.load(std::memory_order_acquire) == 1; };
  auto on_slice = [&] {
    if (stop.load(std::memory_order_relaxed)) return false;
    // A client that died between taking the pid slot and announcing itself.
    const int pid = h.client_pid.load(std::memory_order_acquire);
    if (pid != 0 && !ready() && !process_alive(pid, 0)) {
      int expected = pid;
      if (h.client_pid.compare_exchange_strong(expected, 0))
        log("navenv server '" + opts_.name + "': released the slot of client pid " +
            std::to_string(pid) + " that died while attaching");
    }
    return true;
  };
  if (!wait_on(h.server_bell, ready, on_slice, std::chrono::nanoseconds(0))) return false;
  client_pid_ = h.client_pid.load(std::memory_order_acquire);
  client_start_ = h.client_start_time.load(std::memory_order_acquire);
  const std::uint64_t n = h.session.fetch_add(1, std::memory_order_acq_rel) + 1;
  std::fill(reset_done_.begin(), reset_done_.end(), 0);
  log("navenv server '" + opts_.name + "': session " + std::to_string(n) + ": client pid " +
      std::to_string(client_pid_) + " attached");
  return true;
}

void Server::run_session(Backend& backend, const std::atomic<bool>& stop) {
  Header& h = seg_->header();
  auto& requests = *seg_->at<RequestRing>(layout_.requests_offset);
  std::string why;
  std::uint64_t served = 0;
  auto on_slice = [&] {
    if (stop.load(std::memory_order_relaxed)) {
      why = "server stopping";
      return false;
    }
    if (!process_alive(client_pid_, client_start_)) {
      why = "client died";
      return false;
    }
    return true;
  };
  while (true) {
    if (!wait_on(
            h.server_bell, [&] { return requests.readable(); }, on_slice, opts_.spin))
      break;
    const Request r = *requests.front();
    requests.pop();
    if (r.kind == static_cast<std::uint32_t>(RequestKind::close)) {
      why = "closed by client";
      break;
    }
    Completion c{};
    c.kind = r.kind;
    c.group = r.group;
    c.seq = r.seq;
    c.status = static_cast<std::uint32_t>(Status::ok);
    try {
      if (r.group < 0 || r.group >= layout_.num_groups)
        throw std::invalid_argument("bad group index " + std::to_string(r.group) +
                                    " (this server has " + std::to_string(layout_.num_groups) +
                                    " groups)");
      const auto g = static_cast<std::size_t>(r.group);
      if (r.kind == static_cast<std::uint32_t>(RequestKind::reset)) {
        backend.reset(groups_[g]);
        reset_done_[g] = 1;
      } else if (r.kind == static_cast<std::uint32_t>(RequestKind::step)) {
        if (!reset_done_[g])
          throw std::invalid_argument("group " + std::to_string(r.group) +
                                      " stepped before its first reset of this session");
        backend.step(groups_[g]);
      } else {
        throw std::invalid_argument("unknown request kind " + std::to_string(r.kind));
      }
    } catch (const std::exception& e) {
      c.status = static_cast<std::uint32_t>(Status::error);
      copy_message(c, e.what());
      log("navenv server '" + opts_.name + "': refused " + kind_name(r.kind) + " of group " +
          std::to_string(r.group) + " from client pid " + std::to_string(client_pid_) + ": " +
          e.what());
    }
    ++served;
    h.completed.fetch_add(1, std::memory_order_relaxed);
    if (!push_completion(c, stop)) {
      why = stop.load(std::memory_order_relaxed) ? "server stopping" : "client died";
      break;
    }
  }
  if (why.empty()) why = "client died";
  const std::string line = "navenv server '" + opts_.name + "': session " +
                           std::to_string(h.session.load(std::memory_order_relaxed)) +
                           " ended: " + why + " (client pid " + std::to_string(client_pid_) + ", " +
                           std::to_string(served) + " requests)";
  if (why == "server stopping") {
    log(line);  // the client may still be alive: leave its rings alone, the destructor closes
    return;
  }
  end_session(line, why != "closed by client");
}

void Server::end_session(const std::string& line, bool client_dead) {
  Header& h = seg_->header();
  // The client is gone (dead or closed): the server alone touches the session state now.
  seg_->at<RequestRing>(layout_.requests_offset)->reset();
  seg_->at<CompletionRing>(layout_.completions_offset)->reset();
  // A killed client may have died asleep, leaving its count; a closing one is still waiting.
  if (client_dead) h.client_bell.sleepers.store(0, std::memory_order_relaxed);
  h.client_start_time.store(0, std::memory_order_relaxed);
  h.client_ready.store(0, std::memory_order_relaxed);
  log(line);
  h.client_pid.store(0, std::memory_order_release);  // last: frees the slot for the next client
  ring_bell_always(h.client_bell);                   // a closing client waits for the release
  client_pid_ = 0;
  client_start_ = 0;
}

bool Server::push_completion(const Completion& c, const std::atomic<bool>& stop) {
  Header& h = seg_->header();
  auto& completions = *seg_->at<CompletionRing>(layout_.completions_offset);
  if (!completions.try_push(c)) {
    // Only a client that submits without collecting fills the ring: poll until it drains.
    auto on_slice = [&] {
      return !stop.load(std::memory_order_relaxed) && process_alive(client_pid_, client_start_);
    };
    if (!wait_on(
            h.server_bell, [&] { return completions.writable(); }, on_slice,
            std::chrono::nanoseconds(0)))
      return false;
    completions.try_push(c);
  }
  ring_bell(h.client_bell);
  return true;
}

}  // namespace navenv::protocol
