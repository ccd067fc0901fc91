#include "navenv/protocol/layout.hpp"

#include <stdexcept>
#include <string>

#include "navenv/util/fnv1a.hpp"

namespace navenv::protocol {

const char* field_type_name(FieldType t) {
  switch (t) {
    case FieldType::f32: return "f32";
    case FieldType::i32: return "i32";
    case FieldType::u8: return "u8";
    case FieldType::u64: return "u64";
  }
  return "?";
}

namespace {

std::uint64_t align_up(std::uint64_t v) { return (v + kCacheLine - 1) / kCacheLine * kCacheLine; }

}  // namespace

std::uint64_t layout_hash() {
  Fnv1a f;
  for (std::uint64_t v : {std::uint64_t(sizeof(StablePrefix)),
                          std::uint64_t(sizeof(Header)),
                          std::uint64_t(offsetof(Header, total_bytes)),
                          std::uint64_t(offsetof(Header, spec_offset)),
                          std::uint64_t(offsetof(Header, groups_offset)),
                          std::uint64_t(offsetof(Header, requests_offset)),
                          std::uint64_t(offsetof(Header, completions_offset)),
                          std::uint64_t(offsetof(Header, client_pid)),
                          std::uint64_t(offsetof(Header, client_ready)),
                          std::uint64_t(offsetof(Header, client_start_time)),
                          std::uint64_t(offsetof(Header, session)),
                          std::uint64_t(offsetof(Header, completed)),
                          std::uint64_t(offsetof(Header, server_bell)),
                          std::uint64_t(offsetof(Header, client_bell)),
                          std::uint64_t(sizeof(Doorbell)),
                          std::uint64_t(sizeof(Request)),
                          std::uint64_t(offsetof(Request, seed)),
                          std::uint64_t(sizeof(Completion)),
                          std::uint64_t(offsetof(Completion, message)),
                          std::uint64_t(sizeof(GroupDesc)),
                          std::uint64_t(sizeof(RequestRing)),
                          std::uint64_t(offsetof(RequestRing, read_idx)),
                          std::uint64_t(offsetof(RequestRing, slots)),
                          std::uint64_t(sizeof(CompletionRing)),
                          std::uint64_t(kRingCapacity),
                          std::uint64_t(kMaxGroups),
                          std::uint64_t(kNumFields)})
    f.num(v);
  for (const auto& d : kFields) {
    f.bytes(d.name.data(), d.name.size());
    f.num(static_cast<std::uint64_t>(d.type));
    f.num(static_cast<std::uint64_t>(d.width));
  }
  return f.h;
}

Layout compute_layout(int num_envs, int num_groups, int obs_dim, int action_dim,
                      std::size_t spec_bytes) {
  if (num_envs < 1)
    throw std::invalid_argument("num_envs must be >= 1 (got " + std::to_string(num_envs) + ")");
  if (num_groups < 1 || num_groups > num_envs || num_groups > kMaxGroups)
    throw std::invalid_argument(
        "groups must be in [1, min(num_envs, " + std::to_string(kMaxGroups) + ")] (got " +
        std::to_string(num_groups) + " for " + std::to_string(num_envs) + " envs)");
  if (obs_dim < 1 || action_dim < 1)
    throw std::invalid_argument("obs_dim and action_dim must be >= 1");
  Layout l;
  l.num_envs = num_envs;
  l.num_groups = num_groups;
  l.obs_dim = obs_dim;
  l.action_dim = action_dim;
  // Header, group table, rings, the group arrays, and the spec last (so that the spec can
  // list every offset without depending on its own length).
  std::uint64_t at = align_up(sizeof(Header));
  l.groups_offset = at;
  at = align_up(at + sizeof(GroupDesc) * static_cast<std::uint64_t>(num_groups));
  l.requests_offset = at;
  at = align_up(at + sizeof(RequestRing));
  l.completions_offset = at;
  at = align_up(at + sizeof(CompletionRing));
  const int base = num_envs / num_groups, extra = num_envs % num_groups;
  int first = 0;
  for (int g = 0; g < num_groups; ++g) {
    GroupDesc& d = l.groups[static_cast<std::size_t>(g)];
    d.first = first;
    d.count = base + (g < extra ? 1 : 0);
    first += d.count;
    for (int f = 0; f < kNumFields; ++f) {
      d.offset[f] = at;
      const auto w =
          static_cast<std::uint64_t>(field_width(static_cast<Field>(f), obs_dim, action_dim));
      at = align_up(at +
                    static_cast<std::uint64_t>(d.count) * w * field_type_bytes(kFields[f].type));
    }
  }
  l.spec_offset = at;
  l.spec_bytes = spec_bytes;
  at = align_up(at + spec_bytes);
  l.total_bytes = at;
  return l;
}

GroupArrays group_arrays(std::byte* base, const GroupDesc& d, int group, int obs_dim,
                         int action_dim) {
  GroupArrays a;
  a.group = group;
  a.first = d.first;
  a.count = d.count;
  a.obs_dim = obs_dim;
  a.action_dim = action_dim;
  a.actions = reinterpret_cast<float*>(base + d.offset[f_actions]);
  a.reset_op = reinterpret_cast<std::uint8_t*>(base + d.offset[f_reset_op]);
  a.reset_seed = reinterpret_cast<std::uint64_t*>(base + d.offset[f_reset_seed]);
#define NAVENV_X(name, type, width, info, meaning) \
  a.out.name = reinterpret_cast<type*>(base + d.offset[f_##name]);
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
  return a;
}

}  // namespace navenv::protocol
