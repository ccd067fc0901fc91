#include "navenv/protocol/server.hpp"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <new>
#include <stdexcept>

#include "navenv/protocol/wait.hpp"

namespace navenv::protocol {

namespace {

void copy_message(Completion& c, const char* msg) {
  std::strncpy(c.message, msg, kMessageBytes - 1);
  c.message[kMessageBytes - 1] = '\0';
}

const char* kind_name(std::uint32_t k) {
  switch (static_cast<RequestKind>(k)) {
    case RequestKind::step: return "step";
    case RequestKind::reset: return "reset";
    case RequestKind::close: return "close";
    case RequestKind::reset_seeded: return "seeded reset";
    case RequestKind::reset_some: return "partial reset";
  }
  return "unknown request";
}

// ---- SIGBUS: a segment truncated under the server ----------------------------------------
// The handler may only make async-signal-safe calls, so each server's message and path are
// prepared when it registers.

struct BusEntry {
  const std::byte* base = nullptr;
  std::size_t size = 0;
  dev_t dev = 0;
  ino_t ino = 0;
  char path[256] = {};
  char message[512] = {};
};

std::array<std::atomic<BusEntry*>, 64> g_bus_entries{};
struct sigaction g_old_bus {};
std::atomic<bool> g_bus_installed{false};

void write_all(const char* s, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(2, s, n);
    if (w <= 0) return;
    s += w;
    n -= static_cast<std::size_t>(w);
  }
}

extern "C" void on_sigbus(int sig, siginfo_t* info, void* ctx) {
  const auto* addr = static_cast<const std::byte*>(info->si_addr);
  for (auto& slot : g_bus_entries) {
    const BusEntry* e = slot.load(std::memory_order_acquire);
    if (!e || addr < e->base || addr >= e->base + e->size) continue;
    write_all(e->message, std::strlen(e->message));
    char digits[24];
    int n = 0;
    for (auto v = static_cast<std::uint64_t>(addr - e->base); n == 0 || v > 0; v /= 10)
      digits[n++] = static_cast<char>('0' + v % 10);
    while (n > 0) write_all(&digits[--n], 1);
    write_all(")\n", 2);
    struct stat st {};
    if (::stat(e->path, &st) == 0 && st.st_dev == e->dev && st.st_ino == e->ino) ::unlink(e->path);
    ::_exit(kExitSegmentLost);
  }
  // Not in a segment: whatever handled SIGBUS before us (ASan, the default action).
  if ((g_old_bus.sa_flags & SA_SIGINFO) && g_old_bus.sa_sigaction) {
    g_old_bus.sa_sigaction(sig, info, ctx);
  } else if (g_old_bus.sa_handler != SIG_DFL && g_old_bus.sa_handler != SIG_IGN) {
    g_old_bus.sa_handler(sig);
  } else {
    ::signal(SIGBUS, SIG_DFL);  // the faulting access runs again and gets the default action
  }
}

int register_bus_entry(BusEntry* e) {
  if (!g_bus_installed.exchange(true)) {
    struct sigaction sa {};
    sa.sa_sigaction = on_sigbus;
    sa.sa_flags = SA_SIGINFO;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGBUS, &sa, &g_old_bus);
  }
  for (std::size_t i = 0; i < g_bus_entries.size(); ++i) {
    BusEntry* expected = nullptr;
    if (g_bus_entries[i].compare_exchange_strong(expected, e)) return static_cast<int>(i);
  }
  delete e;  // more servers than slots in one process: those go unreported
  return -1;
}

void unregister_bus_entry(int slot) {
  if (slot < 0) return;
  delete g_bus_entries[static_cast<std::size_t>(slot)].exchange(nullptr);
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

// The env's spec plus what the protocol serves: the client's view of this server.
nlohmann::json served_spec(const ServerOptions& o, int pid, const Layout& l) {
  nlohmann::json spec = o.env_spec;
  spec["protocol_version"] = kProtocolVersion;
  spec["layout_hash"] = layout_hash();
  spec["name"] = o.name;
  spec["server_pid"] = pid;
  spec["num_envs"] = o.num_envs;
  spec["num_groups"] = o.num_groups;
  spec["obs_dim"] = o.obs_dim;
  spec["action_dim"] = o.action_dim;
  spec["layout"] = layout_json(l);
  return spec;
}

// Creates the segment, reclaiming the name from a dead server's stale one.
Segment create_segment(const std::string& name, std::size_t bytes,
                       const std::function<void(const std::string&)>& log) {
  for (int attempt = 0;; ++attempt) {
    if (attempt == 20)
      throw std::runtime_error("cannot create " + shm_path(name) + ": it keeps reappearing");
    if (std::optional<Segment> seg = Segment::create(name, bytes)) return std::move(*seg);
    if (const std::optional<int> dead = Segment::reclaim_stale(name))
      log("navenv server '" + name + "': reclaimed stale segment " + shm_path(name) +
          " of dead server pid " + std::to_string(*dead));
  }
}

// The SIGBUS handler's entry for this server, its message prepared now (the handler cannot).
BusEntry* bus_entry(const Segment& seg, const std::string& name, int pid) {
  auto* bus = new BusEntry;
  bus->base = seg.base();
  bus->size = seg.size();
  struct stat st {};
  if (::stat(shm_path(name).c_str(), &st) == 0) {
    bus->dev = st.st_dev;
    bus->ino = st.st_ino;
  }
  std::snprintf(bus->path, sizeof bus->path, "%s", shm_path(name).c_str());
  std::snprintf(bus->message, sizeof bus->message,
                "navenv server '%s' (pid %d): segment %s was truncated under the server; "
                "exiting with status %d (bus error at byte ",
                name.c_str(), pid, bus->path, kExitSegmentLost);
  return bus;
}

}  // namespace

void Backend::reseed(const GroupArrays&, std::uint64_t) {
  throw std::invalid_argument("this server's envs cannot be reseeded");
}

void Backend::reset_some(const GroupArrays&, const std::uint8_t*, const std::uint64_t*) {
  throw std::invalid_argument("this server's envs cannot be reset one by one");
}

Server::Server(ServerOptions opts) : opts_(std::move(opts)) {
  if (!opts_.log) opts_.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  const int pid = static_cast<int>(::getpid());
  const std::uint64_t start = process_start_time(pid);

  // The spec lists the layout; its own length does not move any offset (it comes last).
  layout_ = compute_layout(opts_.num_envs, opts_.num_groups, opts_.obs_dim, opts_.action_dim, 0);
  spec_ = served_spec(opts_, pid, layout_);
  const std::string text = spec_.dump();
  layout_ = compute_layout(opts_.num_envs, opts_.num_groups, opts_.obs_dim, opts_.action_dim,
                           text.size());
  seg_ = create_segment(opts_.name, layout_.total_bytes, opts_.log);

  std::byte* base = seg_->base();
  Header* h = new (base) Header();
  h->prefix.server_pid = pid;  // first, so a concurrent starter sees a live owner
  h->prefix.version = kProtocolVersion;
  h->prefix.magic = kMagic;  // ... of a navenv segment (one without is never reclaimed)
  h->prefix.server_start_time = start;
  pid_ = pid;
  start_time_ = start;
  spec_text_ = text;
  for (int g = 0; g < layout_.num_groups; ++g)
    groups_.push_back(group_arrays(base, layout_.groups[static_cast<std::size_t>(g)], g,
                                   layout_.obs_dim, layout_.action_dim));
  new (seg_->at<RequestRing>(layout_.requests_offset)) RequestRing();
  new (seg_->at<CompletionRing>(layout_.completions_offset)) CompletionRing();
  reset_done_.assign(static_cast<std::size_t>(layout_.num_groups), 0);
  int most = 0;
  for (int g = 0; g < layout_.num_groups; ++g)
    most = std::max(most, layout_.groups[static_cast<std::size_t>(g)].count);
  reset_ops_.assign(static_cast<std::size_t>(most), 0);
  reset_seeds_.assign(static_cast<std::size_t>(most), 0);
  bus_slot_ = register_bus_entry(bus_entry(*seg_, opts_.name, pid));
  restore_shared(false);  // writes the header, group table and spec; publishes kReady last
}

Server::~Server() {
  if (!seg_) return;
  if (seg_->current_size() >= layout_.total_bytes) {  // a truncated header cannot be touched
    Header& h = seg_->header();
    h.prefix.state.store(kClosed, std::memory_order_release);
    ring_bell_always(h.client_bell);
  }
  unregister_bus_entry(bus_slot_);
  if (seg_->unlink_if_same())
    log("navenv server '" + opts_.name + "': removed " + shm_path(opts_.name));
  else
    log("navenv server '" + opts_.name + "': left " + shm_path(opts_.name) +
        " alone: the name no longer refers to this server's segment");
}

std::uint64_t Server::sessions() const { return sessions_.load(std::memory_order_relaxed); }

// Rewrites, from the server's own copies, every part of the segment that only the server
// writes. Returns whether anything had changed.
bool Server::restore_shared(bool log_repair) {
  Header& h = *reinterpret_cast<Header*>(seg_->base());
  bool changed = false;
  auto put = [&changed](auto& field, auto value) {
    if (field != value) {
      field = value;
      changed = true;
    }
  };
  StablePrefix& p = h.prefix;
  put(p.server_pid, static_cast<std::int32_t>(pid_));
  put(p.server_start_time, start_time_);
  put(p.version, kProtocolVersion);
  put(p.magic, kMagic);
  put(p.layout_hash, layout_hash());
  put(p.header_bytes, static_cast<std::uint32_t>(sizeof(Header)));
  put(h.total_bytes, layout_.total_bytes);
  put(h.num_envs, static_cast<std::uint32_t>(layout_.num_envs));
  put(h.num_groups, static_cast<std::uint32_t>(layout_.num_groups));
  put(h.obs_dim, static_cast<std::uint32_t>(layout_.obs_dim));
  put(h.action_dim, static_cast<std::uint32_t>(layout_.action_dim));
  put(h.spec_offset, layout_.spec_offset);
  put(h.spec_bytes, layout_.spec_bytes);
  put(h.groups_offset, layout_.groups_offset);
  put(h.requests_offset, layout_.requests_offset);
  put(h.completions_offset, layout_.completions_offset);
  put(h.ring_capacity, static_cast<std::uint32_t>(kRingCapacity));
  put(h.num_fields, static_cast<std::uint32_t>(kNumFields));
  if (const std::uint64_t n = sessions_.load(std::memory_order_relaxed);
      h.session.load(std::memory_order_relaxed) != n) {
    h.session.store(n, std::memory_order_relaxed);
    changed = true;
  }
  if (h.completed.load(std::memory_order_relaxed) != completed_) {
    h.completed.store(completed_, std::memory_order_relaxed);
    changed = true;
  }
  auto* table = seg_->at<GroupDesc>(layout_.groups_offset);
  const std::size_t table_bytes = sizeof(GroupDesc) * static_cast<std::size_t>(layout_.num_groups);
  if (std::memcmp(table, layout_.groups.data(), table_bytes) != 0) {
    std::memcpy(table, layout_.groups.data(), table_bytes);
    changed = true;
  }
  std::byte* spec = seg_->base() + layout_.spec_offset;
  if (std::memcmp(spec, spec_text_.data(), spec_text_.size()) != 0) {
    std::memcpy(spec, spec_text_.data(), spec_text_.size());
    changed = true;
  }
  if (p.state.load(std::memory_order_relaxed) != kReady) changed = true;
  p.state.store(kReady, std::memory_order_release);  // last: publishes the rest
  if (changed && log_repair)
    log("navenv server '" + opts_.name +
        "': restored the segment's header, group table and "
        "spec, which a client had overwritten");
  return changed;
}

namespace {

template <class Ring>
bool ring_dirty(Ring& r) {
  return r.write_idx.load(std::memory_order_relaxed) != 0 ||
         r.read_idx.load(std::memory_order_relaxed) != 0 || r.read_idx_cache != 0 ||
         r.write_idx_cache != 0;
}

}  // namespace

// While no client is attached, undoes what a departed client may have written since (requests
// after its close, header bytes). The rings are emptied only under kSlotRepairing, so no client
// attaches halfway (clients retry a slot that holds no live pid). The server-owned parts are
// rewritten even while another pid holds the slot: an attaching client only reads them and
// finds what it expects, and a slot held by bytes (freed after kAttachTimeout) must not keep a
// scribbled header from being repaired meanwhile.
void Server::idle_repair() {
  Header& h = seg_->header();
  int expected = 0;
  const bool locked =
      h.client_pid.compare_exchange_strong(expected, kSlotRepairing, std::memory_order_acq_rel);
  bool rings = false;
  if (locked) {
    auto& requests = *seg_->at<RequestRing>(layout_.requests_offset);
    auto& completions = *seg_->at<CompletionRing>(layout_.completions_offset);
    rings = ring_dirty(requests) || ring_dirty(completions);
    if (rings) {
      requests.reset();
      completions.reset();
    }
  }
  const bool header = restore_shared(false);
  if (locked) h.client_pid.store(0, std::memory_order_release);
  if (rings || header)
    log("navenv server '" + opts_.name + "': restored the segment's " +
        (rings ? std::string("rings") + (header ? ", " : "") : std::string()) +
        (header ? "header, group table and spec" : "") +
        ", which a departed client had written to");
}

void Server::check_size() const {
  const std::size_t now = seg_->current_size();
  if (now < layout_.total_bytes)
    throw SegmentLost("navenv server '" + opts_.name + "' (pid " + std::to_string(pid_) +
                      "): segment " + shm_path(opts_.name) + " was truncated under the server (" +
                      std::to_string(now) + " of " + std::to_string(layout_.total_bytes) +
                      " bytes)");
}

void Server::log(const std::string& line) const { opts_.log(line); }

void Server::serve(Backend& backend, const std::atomic<bool>& stop) {
  while (!stop.load(std::memory_order_relaxed)) {
    if (!wait_for_client(stop)) break;
    run_session(backend, stop);
  }
}

namespace {

// A client takes the slot and announces itself (client_ready) a few microseconds later.
constexpr std::chrono::milliseconds kAttachTimeout{1000};

}  // namespace

bool Server::wait_for_client(const std::atomic<bool>& stop) {
  Header& h = seg_->header();
  auto ready = [&] { return h.client_ready.load(std::memory_order_acquire) == 1; };
  // Who holds the slot without having announced itself, and since when: a client attaches in
  // microseconds, so a slot held for kAttachTimeout is not an attach in progress (a client that
  // wrote a live pid, say init's, into client_pid would otherwise keep it, and block repairs,
  // for ever).
  int holder = 0;
  auto held_since = std::chrono::steady_clock::now();
  auto on_slice = [&] {
    if (stop.load(std::memory_order_relaxed)) return false;
    check_size();
    idle_repair();
    const int pid = h.client_pid.load(std::memory_order_acquire);
    if (pid == 0 || pid == kSlotRepairing || ready()) {
      holder = 0;
      return true;
    }
    const auto now = std::chrono::steady_clock::now();
    if (pid != holder) {
      holder = pid;
      held_since = now;
    }
    const bool dead = !process_alive(pid, 0);
    if (dead || now - held_since >= kAttachTimeout) {
      int expected = pid;
      if (h.client_pid.compare_exchange_strong(expected, 0))
        log("navenv server '" + opts_.name + "': released the slot of client pid " +
            std::to_string(pid) +
            (dead ? " that died while attaching"
                  : " that held it for " + std::to_string(kAttachTimeout.count()) +
                        " ms without attaching"));
      holder = 0;
    }
    return true;
  };
  while (true) {
    if (!wait_on(h.server_bell, ready, on_slice, std::chrono::nanoseconds(0))) return false;
    client_pid_ = h.client_pid.load(std::memory_order_acquire);
    client_start_ = h.client_start_time.load(std::memory_order_acquire);
    // A real client wrote its own pid and start time: anything else is bytes a departed client
    // left, and serving it would be a session with no one (or the wrong process) at the other end.
    if (client_pid_ > 0 && client_start_ != 0 && process_alive(client_pid_, client_start_)) break;
    log("navenv server '" + opts_.name + "': ignored an attach by client pid " +
        std::to_string(client_pid_) + " with start time " + std::to_string(client_start_) +
        ", which is not a live process");
    h.client_ready.store(0, std::memory_order_relaxed);
    h.client_start_time.store(0, std::memory_order_relaxed);
    int expected = client_pid_;
    h.client_pid.compare_exchange_strong(expected, 0, std::memory_order_acq_rel);
    client_pid_ = 0;
    client_start_ = 0;
  }
  const std::uint64_t n = sessions_.fetch_add(1, std::memory_order_relaxed) + 1;
  h.session.store(n, std::memory_order_release);
  std::fill(reset_done_.begin(), reset_done_.end(), 0);
  log("navenv server '" + opts_.name + "': session " + std::to_string(n) + ": client pid " +
      std::to_string(client_pid_) + " attached");
  return true;
}

namespace {

// Why a session ended, as its log line says.
enum class SessionEnd { server_stopping, client_died, client_closed, request_ring_corrupt };

// The log line's words; a corrupt ring's are its indices as the server found them.
std::string session_end_text(SessionEnd why, std::uint64_t write_idx, std::uint64_t read_idx) {
  switch (why) {
    case SessionEnd::server_stopping: return "server stopping";
    case SessionEnd::client_died: return "client died";
    case SessionEnd::client_closed: return "closed by client";
    case SessionEnd::request_ring_corrupt:
      return "client corrupted the request ring (write index " + std::to_string(write_idx) +
             ", read index " + std::to_string(read_idx) + ")";
  }
  return "client died";
}

}  // namespace

void Server::run_session(Backend& backend, const std::atomic<bool>& stop) {
  Header& h = seg_->header();
  auto& requests = *seg_->at<RequestRing>(layout_.requests_offset);
  SessionEnd why = SessionEnd::client_died;
  std::uint64_t bad_write = 0, bad_read = 0;  // a corrupt ring's indices
  std::uint64_t served = 0;
  auto on_slice = [&] {
    if (stop.load(std::memory_order_relaxed)) {
      why = SessionEnd::server_stopping;
      return false;
    }
    if (!process_alive(client_pid_, client_start_)) {
      why = SessionEnd::client_died;
      return false;
    }
    return true;
  };
  while (true) {
    if (!wait_on(
            h.server_bell, [&] { return requests.readable(); }, on_slice, opts_.spin))
      break;
    // A client that keeps the ring full (or wrote garbage indices) must not keep the server from
    // seeing a stop; and indices no producer could have written end the session.
    if (stop.load(std::memory_order_relaxed)) {
      why = SessionEnd::server_stopping;
      break;
    }
    if (!requests.consistent()) {
      why = SessionEnd::request_ring_corrupt;
      bad_write = requests.write_idx.load(std::memory_order_relaxed);
      bad_read = requests.read_idx.load(std::memory_order_relaxed);
      break;
    }
    const Request r = *requests.front();
    requests.pop();
    if (r.kind == static_cast<std::uint32_t>(RequestKind::close)) {
      why = SessionEnd::client_closed;
      break;
    }
    const Completion c = serve_request(backend, r);
    ++served;
    h.completed.store(++completed_, std::memory_order_relaxed);
    if (!push_completion(c, stop)) {
      why = stop.load(std::memory_order_relaxed) ? SessionEnd::server_stopping
                                                 : SessionEnd::client_died;
      break;
    }
  }
  const std::string line = "navenv server '" + opts_.name + "': session " +
                           std::to_string(sessions_.load(std::memory_order_relaxed)) +
                           " ended: " + session_end_text(why, bad_write, bad_read) +
                           " (client pid " + std::to_string(client_pid_) + ", " +
                           std::to_string(served) + " requests)";
  if (why == SessionEnd::server_stopping) {
    log(line);  // the client may still be alive: leave its rings alone, the destructor closes
    return;
  }
  end_session(line, why != SessionEnd::client_closed);
}

// Runs one request on the backend; a refused one is logged and answered with its error.
Completion Server::serve_request(Backend& backend, const Request& r) {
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
    if (r.kind == static_cast<std::uint32_t>(RequestKind::reset) ||
        r.kind == static_cast<std::uint32_t>(RequestKind::reset_seeded)) {
      if (r.kind == static_cast<std::uint32_t>(RequestKind::reset_seeded))
        backend.reseed(groups_[g], r.seed);
      backend.reset(groups_[g]);
      reset_done_[g] = 1;
    } else if (r.kind == static_cast<std::uint32_t>(RequestKind::reset_some)) {
      reset_some(backend, g);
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
  return c;
}

void Server::reset_some(Backend& backend, std::size_t g) {
  // The client may rewrite its arrays while the server works: copy them once, then check.
  const GroupArrays& a = groups_[g];
  const auto n = static_cast<std::size_t>(a.count);
  std::memcpy(reset_ops_.data(), a.reset_op, n);
  std::memcpy(reset_seeds_.data(), a.reset_seed, n * sizeof(std::uint64_t));
  bool all = true, any = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (reset_ops_[i] > static_cast<std::uint8_t>(ResetOp::reseed))
      throw std::invalid_argument("env " + std::to_string(a.first + static_cast<int>(i)) +
                                  ": reset_op " + std::to_string(reset_ops_[i]) +
                                  " is not 0 (keep), 1 (reset) or 2 (reseed)");
    all = all && reset_ops_[i] != 0;
    any = any || reset_ops_[i] != 0;
  }
  if (!any) return;
  if (!all && !reset_done_[g])
    throw std::invalid_argument("group " + std::to_string(g) +
                                " reset in part before its first reset of this session");
  backend.reset_some(a, reset_ops_.data(), reset_seeds_.data());
  if (all) reset_done_[g] = 1;
}

void Server::end_session(const std::string& line, bool client_dead) {
  Header& h = seg_->header();
  // The client is gone (dead or closed): the server alone touches the session state now.
  seg_->at<RequestRing>(layout_.requests_offset)->reset();
  seg_->at<CompletionRing>(layout_.completions_offset)->reset();
  // A killed client may have died asleep, leaving its count; a closing one is still waiting.
  if (client_dead) h.client_bell.sleepers.store(0, std::memory_order_relaxed);
  h.server_bell.sleepers.store(0, std::memory_order_relaxed);  // the server is awake
  restore_shared(true);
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
