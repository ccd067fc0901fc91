// ranks.hpp: server names per rank, the per-rank folders, the sum of the ranks' episodes.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <string>

#include "navenv/train/ranks.hpp"

using namespace navenv;
using namespace navenv::train;
using Catch::Matchers::Contains;

namespace {
/// Rank `r` of `n` ranks that all hold the same data: a sum multiplies by n.
class SameOnEveryRank final : public agent::Collective {
 public:
  SameOnEveryRank(int r, int n) : r_(r), n_(n) {}
  int rank() const override { return r_; }
  int size() const override { return n_; }
  void average(float*, std::size_t) override {}
  void sum(double* data, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) data[i] *= n_;
  }
  std::vector<double> allgather(const double* data, std::size_t n) override {
    return {data, data + n};
  }
  std::vector<std::uint64_t> allgather(std::uint64_t v) override { return {v}; }
  void broadcast(std::string&) override {}
  std::string where() const override { return "test"; }

 private:
  int r_, n_;
};
}  // namespace

TEST_CASE("host_name keeps only the characters a server name allows", "[ranks]") {
  const std::string h = host_name();
  CHECK_FALSE(h.empty());
  CHECK(h.size() <= 64);
  CHECK(h.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-") ==
        std::string::npos);
}

TEST_CASE("{rank} in --server names each rank's server", "[ranks]") {
  CHECK(server_name_for_rank("envs", SameOnEveryRank(0, 1)) == "envs");
  CHECK(server_name_for_rank("envs-{rank}", SameOnEveryRank(1, 2)) == "envs-1");
  CHECK_THROWS_WITH(server_name_for_rank("envs", SameOnEveryRank(1, 2)),
                    Contains("the 2 ranks need a server each") && Contains("envs-{rank}"));
}

TEST_CASE("spawned servers and rank folders do not collide", "[ranks]") {
  const std::string pid = std::to_string(::getpid());
  CHECK(spawned_server_name(SameOnEveryRank(0, 1)) == "train-" + pid);
  CHECK(spawned_server_name(SameOnEveryRank(1, 2)) == "train-" + host_name() + "-" + pid + "-r1");
  CHECK(rank_files_dir("runs/x", SameOnEveryRank(0, 2)) == "runs/x");
  CHECK(rank_files_dir("runs/x", SameOnEveryRank(1, 2)).filename() ==
        "navenv-train-" + host_name() + "-" + pid + "-r1");
}

TEST_CASE("merge_over_ranks sums every figure and spreads a stop", "[ranks]") {
  EpisodeStats e;
  e.add(Episode{Outcome::success, 10, 2.0f, 1.0f, 0.5f});
  e.add(Episode{Outcome::timeout, 30, 1.0f, 0.0f, 1.0f});
  bool stop = true;
  SameOnEveryRank two(0, 2);
  merge_over_ranks(e, two, stop);
  CHECK(e.episodes == 4);
  CHECK(e.success == 2);
  CHECK(e.timeout == 2);
  CHECK(e.ret == 6.0);
  CHECK(e.length == 80.0);
  CHECK(e.success_min_clearance == 1.0);
  CHECK(e.mmc() == 0.5);  // the means are those of one rank
  CHECK(stop);
  bool keep_going = false;
  merge_over_ranks(e, two, keep_going);
  CHECK_FALSE(keep_going);
}
