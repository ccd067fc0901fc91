#pragma once
/// @file layout.hpp
/// The shared-memory segment of one navenv server, as plain data with offsets (never
/// pointers): a header, a group table, two SPSC rings (requests from the client, completions
/// from the server), per group one 64-byte-aligned array per field (struct of arrays), and the
/// spec as JSON text last. docs/protocol.md describes it byte by byte for learners in other
/// languages; every offset below is also written into the header and the spec JSON.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <type_traits>

#include "navenv/env/step_fields.hpp"
#include "navenv/protocol/spsc_ring.hpp"

namespace navenv::protocol {

/// "NAVENVSM" as little-endian bytes.
inline constexpr std::uint64_t kMagic = 0x4D53564E4556414EULL;
/// Bumped on any change of the layout or the message semantics.
/// Version 2: Request gained `seed` (24 bytes) and the kind reset_seeded.
/// Version 3: the client-written arrays reset_op (u8) and reset_seed (u64) after `actions`,
/// the kind reset_some, and the spec's "autoreset" (same-step, next-step or disabled).
inline constexpr std::uint32_t kProtocolVersion = 3;
inline constexpr int kMaxGroups = 64;
/// Requests in flight are at most one per group plus a close, so the rings never fill up
/// with a well-behaved peer.
inline constexpr std::size_t kRingCapacity = 128;
inline constexpr std::size_t kMessageBytes = 232;

/// reset_seeded: reseed the group's envs from `seed` (env i gets the task stream a server
/// started with --seed seed gives env i), then reset them. reset_some: reset the group's envs
/// whose reset_op is 1, reseed from reset_seed then reset those whose reset_op is 2 (ResetOp;
/// Gymnasium's reset_mask and per-env seeds); the other rows are not written.
enum class RequestKind : std::uint32_t {
  step = 1,
  reset = 2,
  close = 3,
  reset_seeded = 4,
  reset_some = 5
};

/// Client -> server. `group` indexes the group table.
struct Request {
  std::uint32_t kind;
  std::int32_t group;
  std::uint64_t seq;   ///< echoed in the completion
  std::uint64_t seed;  ///< reset_seeded only; 0 otherwise
};

enum class Status : std::uint32_t { ok = 0, error = 1 };

/// Server -> client. On error the group's output arrays are unchanged and `message` (NUL
/// terminated) says why.
struct Completion {
  std::uint32_t kind;
  std::int32_t group;
  std::uint64_t seq;
  std::uint32_t status;
  std::uint32_t reserved;
  char message[kMessageBytes];
};

/// Element type of a field array.
enum class FieldType : std::uint8_t { f32 = 0, i32 = 1, u8 = 2, u64 = 3 };
/// Elements per env of a field: 1, obs_dim or action_dim.
enum class FieldWidth : std::uint8_t { one = 0, obs = 1, action = 2 };

struct FieldDesc {
  std::string_view name;
  FieldType type;
  FieldWidth width;
};

/// Element type of a step field's C++ type.
template <class T>
constexpr FieldType field_type_of() {
  static_assert(std::is_same_v<T, float> || std::is_same_v<T, std::int32_t> ||
                    std::is_same_v<T, std::uint8_t>,
                "a step field's type must be float, int32_t or uint8_t");
  return std::is_same_v<T, float>          ? FieldType::f32
         : std::is_same_v<T, std::int32_t> ? FieldType::i32
                                           : FieldType::u8;
}

/// The per-group arrays, in segment order: the inputs written by the client (`actions`, and
/// `reset_op`/`reset_seed` for reset_some), then the env's step fields
/// (navenv/env/step_fields.hpp), written by the server.
enum Field : int {
  f_actions,
  f_reset_op,
  f_reset_seed,
#define NAVENV_X(name, type, width, info, meaning) f_##name,
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
      kNumFields
};
/// Fields before this index are written by the client.
inline constexpr int kNumInputFields = f_reset_seed + 1;

inline constexpr std::array<FieldDesc, kNumFields> kFields{
    {{"actions", FieldType::f32, FieldWidth::action},
     {"reset_op", FieldType::u8, FieldWidth::one},
     {"reset_seed", FieldType::u64, FieldWidth::one},
#define NAVENV_X(name, type, width, info, meaning) \
  {#name, field_type_of<type>(), FieldWidth::width},
     NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
    }};

constexpr std::size_t field_type_bytes(FieldType t) {
  return t == FieldType::u8 ? 1 : t == FieldType::u64 ? 8 : 4;
}
const char* field_type_name(FieldType t);

/// One group: envs [first, first + count) and the byte offset of each field array.
struct GroupDesc {
  std::int32_t first;
  std::int32_t count;
  std::uint64_t offset[kNumFields];
};

/// A sleeping-peer doorbell: the waiter sleeps on `seq` with FUTEX_WAIT (shared, not private);
/// a producer bumps it and wakes only when `sleepers` says someone may be asleep.
struct alignas(kCacheLine) Doorbell {
  std::atomic<std::uint32_t> seq;
  std::atomic<std::uint32_t> sleepers;
};

/// Header::client_pid while the idle server repairs the segment: no client, retry shortly.
inline constexpr std::int32_t kSlotRepairing = -1;

/// Segment states (Header::state).
enum SegmentState : std::uint32_t { kCreating = 0, kReady = 1, kClosed = 2 };

/// The fixed start of every segment, identical in every protocol version, so that any
/// client or server can read the version and the owner of a segment it cannot otherwise parse.
struct StablePrefix {
  std::atomic<std::uint32_t> state;  ///< SegmentState; kReady is published last (release)
  std::uint32_t version;             ///< kProtocolVersion of the creating server
  std::uint64_t magic;               ///< kMagic
  std::uint64_t layout_hash;         ///< layout_hash() of the creating server
  std::int32_t server_pid;
  std::uint32_t header_bytes;       ///< sizeof(Header)
  std::uint64_t server_start_time;  ///< /proc/<pid>/stat field 22 (clock ticks since boot)
};

using RequestRing = ShmRing<Request, kRingCapacity>;
using CompletionRing = ShmRing<Completion, kRingCapacity>;

struct alignas(kCacheLine) Header {
  StablePrefix prefix;
  std::uint64_t total_bytes;
  std::uint32_t num_envs;
  std::uint32_t num_groups;
  std::uint32_t obs_dim;
  std::uint32_t action_dim;
  std::uint64_t spec_offset;  ///< UTF-8 JSON text, spec_bytes long (no NUL needed)
  std::uint64_t spec_bytes;
  std::uint64_t groups_offset;       ///< GroupDesc[num_groups]
  std::uint64_t requests_offset;     ///< RequestRing
  std::uint64_t completions_offset;  ///< CompletionRing
  std::uint32_t ring_capacity;
  std::uint32_t num_fields;

  // Session: written by the attaching client (pid by compare-exchange from 0), cleared by
  // the server when the session ends.
  alignas(kCacheLine) std::atomic<std::int32_t> client_pid;
  std::atomic<std::uint32_t> client_ready;  ///< 1 once client_start_time is written
  std::atomic<std::uint64_t> client_start_time;
  std::atomic<std::uint64_t> session;    ///< client sessions begun (server)
  std::atomic<std::uint64_t> completed;  ///< requests completed, all sessions (server)

  Doorbell server_bell;  ///< rung by the client (requests, attach, close)
  Doorbell client_bell;  ///< rung by the server (completions, shutdown)
};

// Layout invariants: everything in the segment is plain data at fixed offsets.
static_assert(std::atomic<std::uint32_t>::is_always_lock_free);
static_assert(std::atomic<std::int32_t>::is_always_lock_free);
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
static_assert(sizeof(std::atomic<std::uint32_t>) == 4, "futex words are 32-bit");
static_assert(std::is_trivially_copyable_v<Request> && sizeof(Request) == 24);
static_assert(std::is_trivially_copyable_v<Completion> && sizeof(Completion) == 256);
static_assert(std::is_trivially_copyable_v<GroupDesc>);
static_assert(std::is_standard_layout_v<Header> && std::is_standard_layout_v<StablePrefix>);
static_assert(std::is_standard_layout_v<RequestRing> && std::is_standard_layout_v<CompletionRing>);
static_assert(offsetof(StablePrefix, version) == 4 && offsetof(StablePrefix, magic) == 8 &&
                  offsetof(StablePrefix, layout_hash) == 16 &&
                  offsetof(StablePrefix, server_pid) == 24 &&
                  offsetof(StablePrefix, server_start_time) == 32 && sizeof(StablePrefix) == 40,
              "the stable prefix never moves");
static_assert(offsetof(Header, prefix) == 0);
static_assert(offsetof(RequestRing, read_idx) - offsetof(RequestRing, write_idx) == kCacheLine,
              "ring indices on separate cache lines");
static_assert(offsetof(RequestRing, slots) % kCacheLine == 0);
static_assert(offsetof(Header, client_pid) % kCacheLine == 0 &&
              offsetof(Header, server_bell) % kCacheLine == 0 &&
              offsetof(Header, client_bell) % kCacheLine == 0);
static_assert(sizeof(Header) % kCacheLine == 0 && sizeof(Doorbell) == kCacheLine);
// The offsets docs/protocol.md gives to learners in other languages.
static_assert(offsetof(Header, total_bytes) == 40 && offsetof(Header, num_envs) == 48 &&
              offsetof(Header, spec_offset) == 64 && offsetof(Header, groups_offset) == 80 &&
              offsetof(Header, requests_offset) == 88 &&
              offsetof(Header, completions_offset) == 96 && offsetof(Header, client_pid) == 128 &&
              offsetof(Header, client_ready) == 132 && offsetof(Header, client_start_time) == 136 &&
              offsetof(Header, session) == 144 && offsetof(Header, server_bell) == 192 &&
              offsetof(Header, client_bell) == 256 && sizeof(Header) == 320);
static_assert(offsetof(Request, seq) == 8 && offsetof(Request, seed) == 16);
static_assert(offsetof(Completion, status) == 16 && offsetof(Completion, message) == 24);
static_assert(offsetof(GroupDesc, offset) == 8 && sizeof(GroupDesc) == 8 + 8 * kNumFields);

/// A fingerprint of the binary layout: sizes and offsets of every shared struct, the ring
/// capacity and the field table. Two builds with equal hashes read each other's segments.
std::uint64_t layout_hash();

/// Where everything goes for a given shape. Pure: both sides compute the same numbers.
struct Layout {
  std::uint64_t spec_offset = 0, spec_bytes = 0, groups_offset = 0, requests_offset = 0,
                completions_offset = 0, total_bytes = 0;
  int num_envs = 0, num_groups = 0, obs_dim = 0, action_dim = 0;
  std::array<GroupDesc, kMaxGroups> groups{};
};

/// Splits num_envs into num_groups contiguous groups (the first num_envs % num_groups get one
/// more env) and places every part at a 64-byte-aligned offset. Throws std::invalid_argument on
/// a bad shape (num_groups outside [1, min(num_envs, kMaxGroups)], non-positive dims).
Layout compute_layout(int num_envs, int num_groups, int obs_dim, int action_dim,
                      std::size_t spec_bytes);

/// Group `group`'s arrays inside a mapped segment whose base is `base`, where `desc` places
/// them (checked by the caller against the segment's size). The server writes env results
/// straight into them, the client reads them in place.
GroupArrays group_arrays(std::byte* base, const GroupDesc& desc, int group, int obs_dim,
                         int action_dim);

/// Elements per env of field `f` for these dims.
inline int field_width(Field f, int obs_dim, int action_dim) {
  switch (kFields[f].width) {
    case FieldWidth::obs: return obs_dim;
    case FieldWidth::action: return action_dim;
    default: return 1;
  }
}

}  // namespace navenv::protocol
