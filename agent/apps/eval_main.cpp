// navenv-eval: the deterministic policy (the action mean) on every task of a split, once each;
// the paper's metrics (spec section 9): SR, CR, timeout rate, MMC, mean episode cost, and the
// outcome of every task. Optionally the trajectories as navenv-replay JSON lines. The work is
// navenv::train::evaluate (train/src/evaluate.cpp).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <string>

#include "navenv/train/evaluate.hpp"
#include "navenv/util/cli.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "navenv-eval: deterministic policy on every task of a split once; SR, CR, timeouts, MMC, "
      "cost"};
  navenv::train::EvalOptions o;
  bool as_json = false;
  app.add_option("--policy", o.policy,
                 "checkpoint or policy file (runs/X/policy.json, agent/policies/*.json)")
      ->required()
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--dataset", o.dataset,
                 "dataset JSON (with --server: checked against the server's)")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--split", o.split, "train or val")
      ->capture_default_str()
      ->check(CLI::IsMember({"train", "val"}));
  auto* cfg_opt = app.add_option("--config", o.config,
                                 "env config JSON (default: the one stored with the policy)")
                      ->check(navenv::cli::non_empty_path())
                      ->check(CLI::ExistingFile);
  app.add_flag("--json", as_json, "print one JSON object instead of the table");
  auto* traj_opt = app.add_option("--trajectories", o.trajectories,
                                  "write <DIR>/<split>_task<NNN>.jsonl per task (navenv-replay "
                                  "lines, for navenv-render)")
                       ->check(navenv::cli::non_empty_path());
  auto* srv_opt = app.add_option(
      "--server", o.server,
      "evaluate on a running navenv-server (started with --split SPLIT --order ordered) "
      "instead of in this process");
  srv_opt->excludes(cfg_opt)->excludes(traj_opt);
  NAVENV_CLI_PARSE(app, argc, argv);

  try {
    const navenv::train::Evaluation e = navenv::train::evaluate(o);
    if (as_json)
      std::cout << navenv::train::evaluation_json(e, o).dump() << '\n';
    else
      navenv::train::print_evaluation(e, o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-eval: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
