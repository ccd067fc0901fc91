#pragma once
/// @file fnv1a.hpp
/// FNV-1a 64: the hash behind the dataset hash and the protocol's layout_hash (both pinned by
/// tests and docs, so this must never change).

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace navenv {

inline constexpr std::uint64_t kFnv1aOffset = 0xcbf29ce484222325ULL;
inline constexpr std::uint64_t kFnv1aPrime = 0x100000001b3ULL;

/// Incremental FNV-1a 64; `h` is the hash of everything fed so far.
struct Fnv1a {
  std::uint64_t h = kFnv1aOffset;

  constexpr void text(std::string_view s) {
    for (char c : s) {
      h ^= static_cast<unsigned char>(c);
      h *= kFnv1aPrime;
    }
  }
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= c[i];
      h *= kFnv1aPrime;
    }
  }
  /// The 8 bytes of `v` in native (little-endian) order.
  void num(std::uint64_t v) { bytes(&v, sizeof v); }
};

/// FNV-1a 64 of the bytes of `s`.
constexpr std::uint64_t fnv1a64(std::string_view s) {
  Fnv1a f;
  f.text(s);
  return f.h;
}

}  // namespace navenv
