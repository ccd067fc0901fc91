#include "navenv/agent/collective.hpp"

#include <algorithm>
#include <map>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "navenv/util/fnv1a.hpp"
#include "navenv/util/rng.hpp"

namespace navenv::agent {

Collective& single_process() {
  static SingleProcess one;
  return one;
}

namespace {

// "/env/reward/w_goal" -> "env.reward.w_goal"
std::string key_name(const std::string& pointer) {
  std::string k = pointer.substr(pointer.empty() ? 0 : 1);
  for (char& c : k)
    if (c == '/') c = '.';
  return k;
}

// "a, b, c" of at most five, then how many more.
std::string listed(const std::vector<std::string>& items) {
  std::string s;
  for (std::size_t i = 0; i < items.size() && i < 5; ++i) s += (i ? ", " : "") + items[i];
  if (items.size() > 5) s += " and " + std::to_string(items.size() - 5) + " more";
  return s;
}

}  // namespace

void check_same_settings(Collective& comm, const nlohmann::json& settings) {
  if (comm.size() == 1) return;
  const std::string text = settings.dump();
  const std::vector<std::uint64_t> all = comm.allgather(fnv1a64(text));
  bool same = true;
  for (std::uint64_t h : all) same = same && h == all[0];
  if (same) return;
  // Rare and collective on every rank alike: rank 0's settings, then one hash per key of them.
  std::string zero_text = text;
  comm.broadcast(zero_text);
  const nlohmann::json zero = nlohmann::json::parse(zero_text).flatten();
  const nlohmann::json mine = settings.flatten();
  std::map<int, std::vector<std::string>> keys_of;  // rank -> keys that differ from rank 0's
  std::vector<std::string> here;                    // this rank's, with both values
  for (const auto& [pointer, value] : zero.items()) {
    const auto it = mine.find(pointer);
    const std::string my_value = it == mine.end() ? std::string("(none)") : it->dump();
    const std::vector<std::uint64_t> h = comm.allgather(fnv1a64(my_value));
    const std::string key = key_name(pointer);
    for (std::size_t r = 1; r < h.size(); ++r)
      if (h[r] != h[0]) keys_of[static_cast<int>(r)].push_back(key);
    if (comm.rank() != 0 && h[static_cast<std::size_t>(comm.rank())] != h[0])
      here.push_back(key + " " + my_value + " (rank 0: " + value.dump() + ")");
  }
  // Each rank's values go to rank 0 too, so that its message alone says everything: the first
  // rank to fail ends the job (MPI_Abort), often before another rank has printed its own.
  const std::string my_text = listed(here);
  const std::vector<std::uint64_t> lengths = comm.allgather(std::uint64_t{my_text.size()});
  std::size_t longest = 0;
  for (std::uint64_t n : lengths) longest = std::max(longest, static_cast<std::size_t>(n));
  std::vector<double> packed(longest, 0.0);  // a byte per double: the collective has no bytes
  for (std::size_t i = 0; i < my_text.size(); ++i)
    packed[i] = static_cast<unsigned char>(my_text[i]);
  const std::vector<double> texts =
      longest ? comm.allgather(packed.data(), longest) : std::vector<double>();
  const auto text_of = [&](int r) {
    std::string t;
    for (std::size_t i = 0; i < lengths[static_cast<std::size_t>(r)]; ++i)
      t += static_cast<char>(texts[static_cast<std::size_t>(r) * longest + i]);
    return t;
  };
  const std::string fix =
      " (every rank must get the same --config, --seed and --steps); nothing was started";
  if (comm.rank() == 0) {
    std::string ranks;
    for (const auto& [r, keys] : keys_of)
      ranks += (ranks.empty() ? "rank " : "; rank ") + std::to_string(r) + " has " + text_of(r);
    for (std::size_t r = 1; r < all.size(); ++r)
      if (all[r] != all[0] && !keys_of.count(static_cast<int>(r)))
        ranks += (ranks.empty() ? "rank " : "; rank ") + std::to_string(r) +
                 " in keys rank 0 does not have";
    throw SettingsDiffer("the ranks' settings differ from rank 0's: " + ranks + fix);
  }
  if (here.empty() && all[static_cast<std::size_t>(comm.rank())] == all[0])
    throw SettingsDiffer(
        "the ranks' settings differ (rank 0 names them); this rank's are "
        "rank 0's");
  throw SettingsDiffer("this rank's settings differ from rank 0's: " +
                       (here.empty() ? std::string("keys rank 0 does not have") : listed(here)) +
                       fix);
}

std::uint64_t rank_seed(std::uint64_t seed, int rank) {
  if (rank == 0) return seed;
  std::uint64_t s = seed ^ (static_cast<std::uint64_t>(rank) * 0x9E3779B97F4A7C15ULL);
  return navenv::splitmix64(s);
}

}  // namespace navenv::agent
