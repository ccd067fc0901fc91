// navenv-render: a task (and trajectories driven on it) as a plain SVG picture, or one
// trajectory as an HTML page that plays it step by step.
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/render.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/util/atomic_file.hpp"
#include "navenv/util/cli.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "navenv-render: draw a task as SVG (obstacles, 0.5 m safety margin, start and goal "
      "cars, trajectories from navenv-replay, lidar rays of the last pose, legend, scale bar); "
      "with -o PAGE.html, a self-contained page that plays one trajectory step by step (car, "
      "lidar, cost)"};
  std::string dataset_path, split_text = "val", config_path, out;
  int task = 0;
  std::vector<std::string> trajectory_paths, labels;
  navenv::RenderOptions opt;
  navenv::AnimationOptions anim;
  bool no_lidar = false;

  app.add_option("--dataset", dataset_path, "Dataset JSON")
      ->required()
      ->check(navenv::cli::non_empty_path());
  app.add_option("--split", split_text, "Split: train or val")
      ->capture_default_str()
      ->check(CLI::IsMember({"train", "val"}));
  app.add_option("--task", task, "Task index in the split")
      ->capture_default_str()
      ->check(navenv::cli::integer(0, 1'000'000'000));
  app.add_option(
         "--trajectory", trajectory_paths,
         "JSON lines from navenv-replay (x, y, theta per line); repeat for several policies")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--label", labels, "Label of the trajectory in the same position (repeatable)");
  app.add_option("--config", config_path, "Env config JSON (vehicle, lidar, r_safety)")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--every", opt.car_every, "Draw the car every N poses")
      ->capture_default_str()
      ->check(navenv::cli::integer(1, 1'000'000));
  app.add_option("--scale", opt.pixels_per_metre, "Pixels per metre")
      ->capture_default_str()
      ->check(navenv::cli::range(1.0, 200.0));
  app.add_option("--title", opt.title, "Title (default: dataset, split, task, map)");
  app.add_flag("--no-lidar", no_lidar, "Do not draw the lidar rays");
  app.add_option("--fps", anim.steps_per_second, "HTML page: steps played per second")
      ->capture_default_str()
      ->check(navenv::cli::range(0.1, 1000.0));
  app.add_option("-o,--output", out,
                 "Output file, written atomically: NAME.svg (a picture) or NAME.html (an animation "
                 "of one --trajectory)")
      ->required()
      ->check(navenv::cli::non_empty_path());

  try {
    app.parse(argc, argv);
    if (labels.size() > trajectory_paths.size())
      throw CLI::ValidationError("--label", "more labels (" + std::to_string(labels.size()) +
                                                ") than trajectories (" +
                                                std::to_string(trajectory_paths.size()) + ")");
    const std::string ext = std::filesystem::path(out).extension().string();
    if (ext != ".svg" && ext != ".html")
      throw CLI::ValidationError("--output", out + ": the name must end in .svg or .html");
    if (ext == ".html" && trajectory_paths.size() != 1)
      throw CLI::ValidationError("--output", out + ": an HTML animation plays one --trajectory (" +
                                                 std::to_string(trajectory_paths.size()) +
                                                 " given)");
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  opt.lidar = !no_lidar;

  try {
    navenv::EnvConfig cfg;
    if (!config_path.empty()) cfg = navenv::load_env_config(config_path);
    navenv::Dataset d = navenv::load_dataset(dataset_path, cfg.vehicle);
    const navenv::Split split = navenv::parse_split(split_text);
    std::vector<navenv::Trajectory> trajectories;
    for (std::size_t i = 0; i < trajectory_paths.size(); ++i) {
      const std::string label = i < labels.size()
                                    ? labels[i]
                                    : std::filesystem::path(trajectory_paths[i]).stem().string();
      trajectories.push_back(navenv::load_trajectory_jsonl(trajectory_paths[i], label));
    }
    const navenv::Scenario sc(std::move(d), cfg);
    const bool html = std::filesystem::path(out).extension() == ".html";
    navenv::write_file_atomic(
        out, html ? navenv::render_task_html(sc, split, task, trajectories[0], opt, anim)
                  : navenv::render_task_svg(sc, split, task, trajectories, opt));
    std::cout << "wrote " << out << " (" << split_text << " task " << task << ", "
              << trajectories.size() << " trajectories)\n";
  } catch (const std::exception& e) {
    std::cerr << "navenv-render: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
