#include "navenv/protocol/segment.hpp"

#include <boost/interprocess/exceptions.hpp>
#include <boost/interprocess/mapped_region.hpp>
#include <boost/interprocess/shared_memory_object.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "navenv/protocol/wait.hpp"

namespace bip = boost::interprocess;

namespace navenv::protocol {

std::string shm_object_name(const std::string& name) {
  if (name.empty() || name.size() > 200)
    throw std::invalid_argument("server name must be 1 to 200 characters (got '" + name + "')");
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok)
      throw std::invalid_argument("server name '" + name +
                                  "': only letters, digits, '.', '_' and '-' are allowed");
  }
  return "navenv-" + name;
}

std::string shm_path(const std::string& name) { return "/dev/shm/" + shm_object_name(name); }

struct Segment::Impl {
  bip::shared_memory_object shm;
  bip::mapped_region region;
  dev_t dev = 0;
  ino_t ino = 0;
};

namespace {

int fd_of(const bip::shared_memory_object& shm) { return shm.get_mapping_handle().handle; }

// Names the owner of a segment this user may not open.
std::string open_error(const std::string& name, const bip::interprocess_exception& e) {
  if (e.get_error_code() == bip::security_error) {
    struct stat st {};
    const std::string owner = ::stat(shm_path(name).c_str(), &st) == 0
                                  ? " (it belongs to uid " + std::to_string(st.st_uid) + ")"
                                  : "";
    return "cannot open shared memory " + shm_path(name) + ": permission denied" + owner +
           "; a segment is private to the user who started its server";
  }
  return "cannot open shared memory " + shm_path(name) + ": " + e.what();
}

}  // namespace

Segment::Segment(std::string name, std::unique_ptr<Impl> impl)
    : name_(std::move(name)), impl_(std::move(impl)) {
  struct stat st {};
  if (::fstat(fd_of(impl_->shm), &st) == 0) {
    impl_->dev = st.st_dev;
    impl_->ino = st.st_ino;
  }
  if (impl_->region.get_size() > 0) {
    base_ = static_cast<std::byte*>(impl_->region.get_address());
    size_ = impl_->region.get_size();
  }
}

Segment::Segment(Segment&&) noexcept = default;
Segment& Segment::operator=(Segment&&) noexcept = default;
Segment::~Segment() = default;

std::optional<Segment> Segment::create(const std::string& name, std::size_t bytes) {
  const std::string obj = shm_object_name(name);
  auto impl = std::make_unique<Impl>();
  try {
    // Boost sets the mode with fchmod after creating, so the umask does not matter.
    impl->shm = bip::shared_memory_object(bip::create_only, obj.c_str(), bip::read_write,
                                          bip::permissions(0600));
  } catch (const bip::interprocess_exception& e) {
    if (e.get_error_code() == bip::already_exists_error) return std::nullopt;
    throw std::runtime_error("cannot create shared memory " + shm_path(name) + ": " + e.what());
  }
  try {
    impl->shm.truncate(static_cast<bip::offset_t>(bytes));
    impl->region = bip::mapped_region(impl->shm, bip::read_write);
  } catch (const bip::interprocess_exception& e) {
    bip::shared_memory_object::remove(obj.c_str());
    throw std::runtime_error("cannot size or map shared memory " + shm_path(name) + " (" +
                             std::to_string(bytes) + " bytes): " + e.what());
  }
  return Segment(name, std::move(impl));
}

std::optional<Segment> Segment::open(const std::string& name) {
  const std::string obj = shm_object_name(name);
  auto impl = std::make_unique<Impl>();
  try {
    impl->shm = bip::shared_memory_object(bip::open_only, obj.c_str(), bip::read_write);
  } catch (const bip::interprocess_exception& e) {
    if (e.get_error_code() == bip::not_found_error) return std::nullopt;
    throw std::runtime_error(open_error(name, e));
  }
  bip::offset_t size = 0;
  impl->shm.get_size(size);
  // A creator between create and truncate leaves a 0-byte object: return it unmapped.
  if (size > 0) {
    try {
      impl->region = bip::mapped_region(impl->shm, bip::read_write);
    } catch (const bip::interprocess_exception& e) {
      throw std::runtime_error("cannot map shared memory " + shm_path(name) + ": " + e.what());
    }
  }
  return Segment(name, std::move(impl));
}

bool Segment::remove(const std::string& name) {
  return bip::shared_memory_object::remove(shm_object_name(name).c_str());
}

bool Segment::remove_if_server(const std::string& name, int server_pid) {
  std::optional<Segment> seg;
  try {
    seg = open(name);
  } catch (const std::exception&) {
    return false;
  }
  if (!seg || !seg->not_navenv().empty() || seg->header().prefix.server_pid != server_pid)
    return false;
  return seg->unlink_if_same();
}

std::optional<int> Segment::reclaim_stale(const std::string& name) {
  using namespace std::chrono_literals;
  // The name exists: a live server (refuse), one being created (wait), a stale one (reclaim),
  // or a file that is no navenv segment (refuse, and leave it alone).
  auto old = open(name);
  if (!old) return std::nullopt;  // removed meanwhile
  int old_pid = 0;
  bool stale = false;
  for (int i = 0; i < 200 && !stale; ++i) {  // up to 2 s for a creator to publish or a closer to go
    // A creator writes the magic with its pid, right after sizing the object.
    if (old->not_navenv().empty()) {
      const StablePrefix& p = old->header().prefix;
      const std::uint32_t old_state = p.state.load(std::memory_order_acquire);
      old_pid = p.server_pid;
      const bool alive = old_pid != 0 && process_alive(old_pid, p.server_start_time);
      if (alive && old_state != kClosed)
        throw std::runtime_error("navenv server '" + name + "' is already running (pid " +
                                 std::to_string(old_pid) + ", segment " + shm_path(name) +
                                 "); stop it or choose another --name");
      // A closing server removes its own segment: wait, or its removal would hit ours.
      stale = !alive && old_pid != 0;
      if (stale) break;
    }
    std::this_thread::sleep_for(10ms);
    old = open(name);
    if (!old) break;
  }
  if (!old) return std::nullopt;
  if (const std::string foreign = old->not_navenv(); !foreign.empty())
    throw std::runtime_error("cannot create navenv server '" + name + "': " + foreign +
                             "; left it alone (remove it if it is yours and no server is "
                             "starting under that name, or choose another --name)");
  if (!stale)
    throw std::runtime_error("navenv server '" + name + "' (pid " + std::to_string(old_pid) + ") " +
                             (old->header().prefix.state.load() == kClosed
                                  ? "is still shutting down after 2 s"
                                  : "has not finished creating its segment "
                                    "after 2 s") +
                             "; try again");
  old->unlink_if_same();  // not a segment that replaced the stale one meanwhile
  return old_pid;
}

std::string Segment::not_navenv() const {
  const std::string what = "segment " + shm_path(name_) + " is not a navenv segment (";
  if (size_ < sizeof(StablePrefix))
    return what + std::to_string(size_) + " bytes, less than its " +
           std::to_string(sizeof(StablePrefix)) + "-byte prefix)";
  if (header().prefix.magic != kMagic) return what + "bad magic)";
  return "";
}

bool Segment::unlink_if_same() const {
  struct stat st {};
  if (::stat(shm_path(name_).c_str(), &st) != 0) return false;
  if (st.st_dev != impl_->dev || st.st_ino != impl_->ino) return false;
  return remove(name_);
}

std::size_t Segment::current_size() const {
  struct stat st {};
  if (::fstat(fd_of(impl_->shm), &st) != 0) return 0;
  return static_cast<std::size_t>(st.st_size);
}

}  // namespace navenv::protocol
