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

/// One line per dropped task, with the file's (front-axle) numbers: "train_map3.txt:17: train
/// task dropped, start (x, y, theta) in collision" (or "goal", or "start and goal").
std::string describe_dropped(const DroppedTask& d);

}  // namespace navenv
