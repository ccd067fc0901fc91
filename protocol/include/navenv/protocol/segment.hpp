#pragma once
/// @file segment.hpp
/// A named POSIX shared-memory segment (Boost.Interprocess shared_memory_object +
/// mapped_region) holding one server's Layout. Server NAME lives at /dev/shm/navenv-NAME, with
/// mode 0600 whatever the umask: only its user can map it.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "navenv/protocol/layout.hpp"

namespace navenv::protocol {

/// The shared-memory object name of server `name`; throws std::invalid_argument unless
/// `name` is 1..200 characters of [A-Za-z0-9._-].
std::string shm_object_name(const std::string& name);
/// Where the segment shows up on Linux (for messages and tests).
std::string shm_path(const std::string& name);

class Segment {
 public:
  /// Creates the object exclusively (mode 0600) and maps `bytes` zeroed bytes; nullopt if the
  /// name exists already. Throws std::runtime_error on other failures.
  static std::optional<Segment> create(const std::string& name, std::size_t bytes);
  /// Maps an existing object read-write; nullopt if there is none. Throws std::runtime_error
  /// naming the segment on other failures ("permission denied" for another user's segment).
  static std::optional<Segment> open(const std::string& name);
  /// Unlinks the object; mappings stay valid. True if it existed.
  static bool remove(const std::string& name);
  /// Unlinks the object only if it is a navenv segment (not_navenv() is "") whose header names
  /// `server_pid` as its server (a parent cleaning up after a server child it saw die). True if
  /// it removed it.
  static bool remove_if_server(const std::string& name, int server_pid);
  /// Frees the name for a new server, once create() found it taken: waits up to 2 s for a
  /// server being created or shutting down, then unlinks the segment if its server is dead and
  /// returns that server's pid; nullopt if the name went away meanwhile (create again). Throws
  /// std::runtime_error, touching nothing, if a live server holds the name ("navenv server
  /// 'NAME' is already running (pid P, ...)"), if the object is no navenv segment, or if the
  /// server neither finished creating nor shutting down within the 2 s.
  static std::optional<int> reclaim_stale(const std::string& name);

  /// Why the object is not a navenv segment: "" if it is one (at least the stable prefix, and
  /// kMagic; of any protocol version, as the prefix never moves), else "segment PATH is not a
  /// navenv segment (N bytes, less than its 40-byte prefix)" or "(bad magic)". Nothing may be
  /// read from, or done to, an object that is not one (a file of someone else's).
  std::string not_navenv() const;

  /// Unlinks the name only while it still refers to this object (same inode), so that a
  /// segment another server has put under the name meanwhile stays. True if it removed it.
  bool unlink_if_same() const;
  /// The object's size now (fstat): less than size() once someone truncated it.
  std::size_t current_size() const;

  Segment(Segment&&) noexcept;
  Segment& operator=(Segment&&) noexcept;
  ~Segment();

  const std::string& name() const { return name_; }
  std::byte* base() const { return base_; }
  std::size_t size() const { return size_; }
  Header& header() const { return *reinterpret_cast<Header*>(base_); }
  template <class T>
  T* at(std::uint64_t offset) const {
    return reinterpret_cast<T*>(base_ + offset);
  }

 private:
  struct Impl;
  Segment(std::string name, std::unique_ptr<Impl> impl);
  std::string name_;
  std::unique_ptr<Impl> impl_;
  std::byte* base_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace navenv::protocol
