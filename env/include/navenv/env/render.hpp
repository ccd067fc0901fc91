#pragma once
/// @file render.hpp
/// Plain-SVG pictures of a task, like Fig. 1 of the paper: obstacles with their safety margin,
/// start and goal cars, trajectories with the car drawn along them, lidar rays, legend and a
/// metre scale bar. And a self-contained HTML page that plays one trajectory step by step.

#include <string>
#include <vector>

#include "navenv/env/dataset.hpp"
#include "navenv/env/scenario.hpp"

namespace navenv {

/// One trajectory to draw: the rear-axle states of an episode, oldest first.
struct Trajectory {
  std::string label;
  std::vector<CarState> states;
  std::string outcome;  ///< the "outcome" of the last line that has one (navenv-replay), or empty
  /// The step's safety cost per state, when every line has a "cost" (navenv-replay and
  /// navenv-eval --trajectories write it); empty otherwise.
  std::vector<double> cost;
};

/// Reads the JSON lines `navenv-replay` prints (one object per line with at least x, y and
/// theta; v and gamma are read when present, and the episode's "outcome"). Blank lines are skipped.
/// Throws std::runtime_error naming the file and line on unreadable JSON or a missing/non-finite
/// field.
Trajectory load_trajectory_jsonl(const std::string& path, const std::string& label = "");
/// The same from text; `source` names it in errors.
Trajectory parse_trajectory_jsonl(const std::string& text, const std::string& source,
                                  const std::string& label = "");

struct RenderOptions {
  double pixels_per_metre = 16;  ///< drawing scale
  int car_every = 10;            ///< draw the car rectangle every this many steps (and the last)
  bool lidar = true;             ///< rays of the last pose (the start when there is no trajectory)
  double margin = -1;            ///< safety margin drawn around obstacles; < 0: config r_safety
  std::string title;             ///< drawn at the top; empty: "<dataset> - <split> task <n>"
};

/// Renders task `task` of `split` of the scenario's dataset with the given trajectories (each in
/// its own colour) as a standalone SVG document. Lidar ranges come from Scenario::cast_lidar.
/// A task's moving obstacles (Task::moving) are drawn over steps 0..N (N: the longest
/// trajectory's last step, or max_episode_steps without trajectories; mover_trajectory): the
/// dashed path of each one's centre in a colour of its own, its box at steps 0 and N and, faded,
/// every car_every steps (<g id="mover-i" class="mover" data-index="i">). The rays of a last pose
/// see the movers where they are at that step. The extent grows for the movers by at most 3 m
/// around the rest of the drawing. A task without movers draws as before.
/// Throws std::out_of_range on a bad task index and std::invalid_argument on an empty
/// trajectory.
std::string render_task_svg(const Scenario& sc, Split split, int task,
                            const std::vector<Trajectory>& trajectories,
                            const RenderOptions& opt = {});

struct AnimationOptions {
  double steps_per_second = 20;  ///< playback speed
};

/// A self-contained HTML page (no network, no external file) that plays `trajectory` on task
/// `task`: the drawing of render_task_svg with the trajectory's path, and over it the car, its
/// lidar rays (cast from the scenario at every step, with the moving obstacles of that step) and a
/// panel with the step, speed, the step's cost and the summed cost. Each moving obstacle is a box
/// (<rect id="anim-mover-i" class="mover" data-index="i">) the page moves with the car; it marks
/// the shown state on it: data-step, data-x, data-y (box centre, m), data-theta (rad). Play/pause,
/// a step slider, arrow keys; `#step=N` in the URL opens the page paused at step N. The page marks
/// its state on <body>: data-step (shown step), data-steps (last step), data-done="1" once playback
/// reached the last step, data-error on a script error. The plot's transform is on the <svg>
/// (data-xmin, data-ymax, data-scale, data-left, data-top: px = left + (x - xmin) scale, py = top +
/// (ymax - y) scale). Throws as render_task_svg.
std::string render_task_html(const Scenario& sc, Split split, int task,
                             const Trajectory& trajectory, const RenderOptions& opt = {},
                             const AnimationOptions& anim = {});

}  // namespace navenv
