#pragma once
/// @file polamp_import.hpp
/// Importer of the POLAMP text format (spec section 11): a folder with obstacle_map{i}.txt,
/// train_map{i}.txt and optional val_map{i}.txt for maps i = 0, 1, ... (contiguous).
/// The files' (x, y) is the middle of the front axle; the importer converts it to the rear axle.

#include <string>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"

namespace navenv {

/// A task line that was not imported because its start or goal pose collides.
struct DroppedTask {
  Split split = Split::train;
  std::string file;             ///< file name inside the folder, e.g. "train_map3.txt"
  int line = 0;                 ///< 1-based line number in that file (line 1 is the count)
  Task task;                    ///< the task as read: the file's front-axle numbers
  bool start_collides = false;  ///< the converted start collides
  bool goal_collides = false;   ///< the converted goal collides
  /// Dynamic import: the start overlaps the row's moving obstacle at step 0. `task.moving`
  /// then holds the row's obstacle numbers as read (x, y the rear axle, theta, v, steer).
  bool mover_overlaps_start = false;
};

/// What an import read and what it left out.
struct PolampImportReport {
  int maps = 0;
  int train_read = 0, val_read = 0;  ///< task lines read, before dropping
  std::vector<std::string> files;    ///< files read, in order
  std::vector<DroppedTask> dropped;  ///< in file order
};

struct PolampImport {
  Dataset dataset;
  PolampImportReport report;
};

/// The rear-axle state of a POLAMP front-axle pose (spec v1.1 section 11):
/// x - L cos(theta), y - L sin(theta), L = vehicle.wheelbase; theta, v and gamma unchanged.
CarState polamp_to_rear_axle(const CarState& front, const VehicleConfig& vehicle = {});

/// Reads the folder `dir`. Start and goal are converted with polamp_to_rear_axle. Tasks keep
/// the files' order, map 0's first, so task N of a split is its Nth task line across the files
/// (minus dropped ones). Tasks whose converted start or goal car rectangle collides
/// (car_collides with `vehicle`) are dropped and listed in the report. The dataset is
/// named `name` (the folder's name when empty) and records the import in its provenance.
/// Throws std::runtime_error naming the file and line on a missing file, a bad count, a
/// non-number, a non-finite number, a wrong column count or a non-positive obstacle extent.
PolampImport import_polamp(const std::string& dir, const std::string& name = "",
                           const VehicleConfig& vehicle = {});

/// How import_polamp_dynamic turns a row's obstacle into a Motion::constant mover.
struct DynamicImportOptions {
  /// The box half extents [m]. The default is the box of POLAMP_sample_factory_ @ 8f79849 for
  /// its 4.2 x 1.8 m car, grown to length / 2 + 0.1 and width / 2 + 0.3: a 4.4 x 2.4 m box.
  double half_length = 2.2, half_width = 1.2;
};

/// Reads a POLAMP dynamic task folder: obstacle_map{i}.txt with dyn_train_map{i}.txt and
/// optional dyn_val_map{i}.txt (docs/datasets.md, "Importing POLAMP dynamic task files"). Each
/// row has 15 numbers, start (5) and goal (5) as in train_map{i}.txt and one obstacle
/// `x y theta v steer`; it becomes a task with one Motion::constant mover (the reference files
/// repeat every task 4 times with different obstacles: so do the imported tasks). Start and
/// goal are converted with polamp_to_rear_axle; the obstacle's (x, y) is its rear axle, its box
/// centre vehicle.wheelbase / 2 ahead along theta; its wheelbase is the vehicle's; theta, v
/// (m/s) and steer (rad) are kept. Rows whose converted start or goal collides, or whose start
/// overlaps the mover at step 0, are dropped and reported; errors as import_polamp's, plus a
/// steer outside (-1.5, 1.5) rad (dataset validation refuses it).
PolampImport import_polamp_dynamic(const std::string& dir, const std::string& name = "",
                                   const VehicleConfig& vehicle = {},
                                   const DynamicImportOptions& options = {});

/// The mover of a dynamic row's obstacle columns (x, y rear axle, theta, v, steer), as
/// import_polamp_dynamic builds it.
MovingObstacle polamp_dynamic_mover(double x, double y, double theta, double v, double steer,
                                    const VehicleConfig& vehicle = {},
                                    const DynamicImportOptions& options = {});

/// One line per dropped task, with the file's (front-axle) numbers: "train_map3.txt:17: train
/// task dropped, start (x, y, theta) in collision" (or "goal", or "start and goal"; a dynamic
/// row whose start overlaps its mover: "..., start (x, y, theta) overlaps the moving obstacle").
std::string describe_dropped(const DroppedTask& d);

}  // namespace navenv
