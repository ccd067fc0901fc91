// navenv-dataset: generate, import, validate and describe navigation datasets.
#include <cstdint>
#include <cstdio>
#include <exception>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

#include "navenv/env/dataset.hpp"
#include "navenv/env/generate.hpp"
#include "navenv/env/polamp_import.hpp"
#include "navenv/util/cli.hpp"

namespace {

void print_summary(const navenv::Dataset& d) {
  std::size_t obstacles = 0;
  for (const auto& m : d.maps) obstacles += m.obstacles.size();
  std::cout << d.name << ": " << d.maps.size() << " maps, " << obstacles << " obstacles, "
            << d.train.size() << " train and " << d.val.size() << " val tasks, hash "
            << navenv::dataset_hash(d) << "\n";
}

int cmd_generate(const std::string& layout, std::uint64_t seed, std::optional<int> train,
                 std::optional<int> val, bool bounds, std::optional<int> moving_min,
                 std::optional<int> moving_max, const std::string& out) {
  navenv::GenerateOptions opt;
  opt.layout = navenv::parse_layout(layout);
  opt.seed = seed;
  // Defaults are the reference sizes of each layout.
  const bool safety =
      opt.layout == navenv::Layout::safety || opt.layout == navenv::Layout::safety_dynamic;
  opt.train = train.value_or(safety ? 70 : 1200);
  opt.val = val.value_or(safety ? 35 : 240);
  opt.bounds = bounds;
  opt.moving_min = moving_min.value_or(opt.moving_min);
  opt.moving_max = moving_max.value_or(opt.moving_max);
  const navenv::Dataset d = navenv::generate_dataset(opt);
  navenv::save_dataset(d, out);
  std::cout << "wrote " << out << ": ";
  print_summary(d);
  return 0;
}

int cmd_import(const std::string& dir, const std::string& out, const std::string& name,
               bool dynamic, std::optional<double> mover_length,
               std::optional<double> mover_width) {
  if (!dynamic && (mover_length || mover_width))
    throw std::invalid_argument("--mover-length and --mover-width apply with --dynamic only");
  navenv::DynamicImportOptions dyn;
  if (mover_length) dyn.half_length = 0.5 * *mover_length;
  if (mover_width) dyn.half_width = 0.5 * *mover_width;
  const navenv::PolampImport imp = dynamic ? navenv::import_polamp_dynamic(dir, name, {}, dyn)
                                           : navenv::import_polamp(dir, name);
  const auto& r = imp.report;
  std::cout << "read " << r.maps << " maps, " << r.train_read << " train and " << r.val_read
            << " val task lines from " << dir << "\n";
  for (const auto& t : r.dropped) std::cout << "  " << navenv::describe_dropped(t) << "\n";
  std::cout << r.dropped.size() << " task(s) dropped (start or goal in collision"
            << (dynamic ? ", or start on the moving obstacle" : "") << ")\n";
  navenv::save_dataset(imp.dataset, out);
  std::cout << "wrote " << out << ": ";
  print_summary(imp.dataset);
  return 0;
}

int cmd_validate(const std::string& file) {
  const navenv::Dataset d = navenv::load_dataset(file);
  std::cout << "OK " << file << ": ";
  print_summary(d);
  return 0;
}

int cmd_info(const std::string& file) {
  const navenv::Dataset d = navenv::load_dataset(file);
  // The version save_dataset writes for it (as the file has it): 2 only with moving obstacles.
  std::size_t movers = 0;
  for (const auto& t : d.train) movers += t.moving.size();
  for (const auto& t : d.val) movers += t.moving.size();
  std::cout << "file:           " << file << "\n"
            << "name:           " << d.name << "\n"
            << "version:        " << d.version << "\n"
            << "format version: " << (movers > 0 ? navenv::kDatasetFormatVersion : 1) << "\n"
            << "hash:           " << navenv::dataset_hash(d) << "\n"
            << "maps:           " << d.maps.size() << "\n";
  std::vector<std::size_t> train_per_map(d.maps.size()), val_per_map(d.maps.size());
  for (const auto& t : d.train) ++train_per_map[static_cast<std::size_t>(t.map)];
  for (const auto& t : d.val) ++val_per_map[static_cast<std::size_t>(t.map)];
  for (std::size_t m = 0; m < d.maps.size(); ++m) {
    const auto& map = d.maps[m];
    std::cout << "  map " << m << ": " << map.obstacles.size() << " obstacles, ";
    if (map.bounds) {
      const auto& b = *map.bounds;
      std::cout << "bounds (" << b.xmin << ", " << b.ymin << ", " << b.xmax << ", " << b.ymax
                << ")";
    } else {
      std::cout << "open plane";
    }
    std::cout << ", " << train_per_map[m] << " train / " << val_per_map[m] << " val tasks\n";
  }
  std::cout << "train tasks:    " << d.train.size() << "\n"
            << "val tasks:      " << d.val.size() << "\n";
  if (movers > 0) std::cout << "moving:         " << movers << " moving obstacles\n";
  std::cout << "provenance:     " << d.provenance << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // The generator writes only what load_dataset reads back.
  constexpr int kMaxTasks = navenv::kMaxTasksPerSplit;
  CLI::App app{
      "navenv-dataset: generate, import, validate and describe navenv datasets "
      "(JSON, see docs/datasets.md)"};
  app.require_subcommand(1);

  std::string layout, out, dir, name, file;
  std::uint64_t seed = 0;
  std::optional<int> train, val, moving_min, moving_max;
  bool bounds = false, dynamic = false;
  std::optional<double> mover_length, mover_width;

  auto* gen = app.add_subcommand("generate", "Generate a dataset from a built-in layout");
  gen->add_option("--layout", layout, "Layout")
      ->required()
      ->check(CLI::IsMember({"safety", "polamp12", "safety-dynamic", "polamp12-dynamic"}));
  gen->add_option("--seed", seed, "RNG seed (same seed, same bytes)")
      ->required()
      ->check(navenv::cli::unsigned_integer());
  gen->add_option("--train", train,
                  "Training tasks (default: 70 safety and safety-dynamic, 1200 polamp12 and "
                  "polamp12-dynamic)")
      ->check(navenv::cli::integer(1, kMaxTasks));
  gen->add_option("--val", val,
                  "Validation tasks (default: 35 safety and safety-dynamic, 240 polamp12 and "
                  "polamp12-dynamic)")
      ->check(navenv::cli::integer(0, kMaxTasks));
  gen->add_flag("--bounds", bounds,
                "polamp12 and polamp12-dynamic: give every map the bounds (0, 0, 40, 40)");
  gen->add_option("--moving-min", moving_min,
                  "Dynamic layouts: fewest moving obstacles per task (default 1)");
  gen->add_option("--moving-max", moving_max,
                  "Dynamic layouts: most moving obstacles per task (default 3); the count is "
                  "uniform in [min, max]");
  gen->add_option("-o,--output", out, "Output JSON file (written atomically)")
      ->required()
      ->check(navenv::cli::non_empty_path());

  auto* imp = app.add_subcommand("import-polamp",
                                 "Import a POLAMP task folder (obstacle_map{i}.txt, "
                                 "train_map{i}.txt, optional val_map{i}.txt; with --dynamic "
                                 "dyn_train_map{i}.txt, optional dyn_val_map{i}.txt)");
  imp->add_option("DIR", dir, "POLAMP folder")
      ->required()
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingDirectory);
  imp->add_option("-o,--output", out, "Output JSON file (written atomically)")
      ->required()
      ->check(navenv::cli::non_empty_path());
  imp->add_option("--name", name, "Dataset name (default: the folder's name)");
  imp->add_flag("--dynamic", dynamic,
                "Read the dynamic task files dyn_{train,val}_map{i}.txt: each row a task with one "
                "moving obstacle (constant speed and steering)");
  imp->add_option("--mover-length", mover_length,
                  "--dynamic: the moving obstacle's box length [m] (default 4.4)")
      ->check(CLI::PositiveNumber);
  imp->add_option("--mover-width", mover_width,
                  "--dynamic: the moving obstacle's box width [m] (default 2.4)")
      ->check(CLI::PositiveNumber);

  auto* validate =
      app.add_subcommand("validate", "Load and validate a dataset; prints OK with counts");
  validate->add_option("FILE", file, "Dataset JSON")
      ->required()
      ->check(navenv::cli::non_empty_path());

  auto* info = app.add_subcommand(
      "info", "Describe a dataset: name, version, hash, maps, splits, provenance");
  info->add_option("FILE", file, "Dataset JSON")->required()->check(navenv::cli::non_empty_path());

  NAVENV_CLI_PARSE(app, argc, argv);

  try {
    if (*gen) return cmd_generate(layout, seed, train, val, bounds, moving_min, moving_max, out);
    if (*imp) return cmd_import(dir, out, name, dynamic, mover_length, mover_width);
    if (*validate) return cmd_validate(file);
    if (*info) return cmd_info(file);
  } catch (const std::exception& e) {
    std::cerr << "navenv-dataset: error: " << e.what() << "\n";
    return 1;
  }
  return 2;
}
