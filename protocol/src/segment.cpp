#include "navenv/protocol/segment.hpp"

#include <boost/interprocess/exceptions.hpp>
#include <boost/interprocess/mapped_region.hpp>
#include <boost/interprocess/shared_memory_object.hpp>

#include <cstring>
#include <stdexcept>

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
};

Segment::Segment(std::string name, std::unique_ptr<Impl> impl)
    : name_(std::move(name)), impl_(std::move(impl)) {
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
    impl->shm = bip::shared_memory_object(bip::create_only, obj.c_str(), bip::read_write);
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
    throw std::runtime_error("cannot open shared memory " + shm_path(name) + ": " + e.what());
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

}  // namespace navenv::protocol
