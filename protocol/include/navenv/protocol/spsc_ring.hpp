#pragma once
/// @file spsc_ring.hpp
/// A single-producer/single-consumer ring that lives inside shared memory, in the style of
/// rigtorp/SPSCQueue: slots inline (no pointers, valid at any mapping address), trivially
/// copyable payloads, the write and read indices on separate cache lines, and each side keeping
/// a cached copy of the other side's index on its own line so that the common case touches no
/// remote cache line. Indices run free (64-bit, never wrap in practice); slot = index & mask.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace navenv::protocol {

inline constexpr std::size_t kCacheLine = 64;

template <class T, std::size_t Capacity>
struct ShmRing {
  static_assert(std::is_trivially_copyable_v<T>,
                "ring payloads are copied bytewise across processes");
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0,
                "capacity must be a power of two");
  static_assert(std::atomic<std::uint64_t>::is_always_lock_free,
                "a shared-memory atomic must be lock-free (no process-local lock)");

  static constexpr std::size_t capacity = Capacity;
  static constexpr std::uint64_t mask = Capacity - 1;

  // Producer's cache line: its index and its cached view of the consumer's index.
  alignas(kCacheLine) std::atomic<std::uint64_t> write_idx;
  std::uint64_t read_idx_cache;
  // Consumer's cache line.
  alignas(kCacheLine) std::atomic<std::uint64_t> read_idx;
  std::uint64_t write_idx_cache;
  alignas(kCacheLine) T slots[Capacity];

  /// Empties the ring. Only while neither peer uses it (creation, between client sessions);
  /// the next peer must be handed the ring through a release/acquire pair.
  void reset() {
    write_idx.store(0, std::memory_order_relaxed);
    read_idx.store(0, std::memory_order_relaxed);
    read_idx_cache = 0;
    write_idx_cache = 0;
  }

  /// Producer: appends `v`; false when the ring is full.
  bool try_push(const T& v) {
    const std::uint64_t w = write_idx.load(std::memory_order_relaxed);
    if (w - read_idx_cache == Capacity) {
      read_idx_cache = read_idx.load(std::memory_order_acquire);
      if (w - read_idx_cache == Capacity) return false;
    }
    slots[w & mask] = v;
    write_idx.store(w + 1, std::memory_order_release);
    return true;
  }

  /// Consumer: the oldest element, or nullptr when empty. Valid until pop().
  const T* front() {
    const std::uint64_t r = read_idx.load(std::memory_order_relaxed);
    if (r == write_idx_cache) {
      write_idx_cache = write_idx.load(std::memory_order_acquire);
      if (r == write_idx_cache) return nullptr;
    }
    return &slots[r & mask];
  }

  /// Consumer: drops the element front() returned (front() must have been non-null).
  void pop() {
    const std::uint64_t r = read_idx.load(std::memory_order_relaxed);
    read_idx.store(r + 1, std::memory_order_release);
  }

  /// Consumer side: is there anything to read? (Used as a wait predicate.)
  bool readable() { return front() != nullptr; }
  /// Producer side: is there room? (Used as a wait predicate.)
  bool writable() {
    const std::uint64_t w = write_idx.load(std::memory_order_relaxed);
    if (w - read_idx_cache < Capacity) return true;
    read_idx_cache = read_idx.load(std::memory_order_acquire);
    return w - read_idx_cache < Capacity;
  }
  /// False when the indices cannot come from a producer and consumer that keep to the protocol
  /// (more than Capacity elements between them): a peer wrote over them. Cheap enough to ask
  /// before every element.
  bool consistent() const {
    return write_idx.load(std::memory_order_acquire) - read_idx.load(std::memory_order_relaxed) <=
           Capacity;
  }
  /// Number of elements (approximate while the peer runs; exact when it is idle).
  std::size_t size() const {
    return static_cast<std::size_t>(write_idx.load(std::memory_order_acquire) -
                                    read_idx.load(std::memory_order_acquire));
  }
};

}  // namespace navenv::protocol
