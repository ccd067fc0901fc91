#include "navenv/train/run_folder.hpp"

#include <stdexcept>

#include "navenv/util/json_file.hpp"

namespace navenv::train {

namespace fs = std::filesystem;

std::vector<fs::path> run_files(const fs::path& out) {
  std::vector<fs::path> files;
  for (const char* name : {"config.json", "metrics.csv", "checkpoint.json", "policy.json"})
    if (fs::exists(out / name)) files.push_back(out / name);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out / "checkpoints", ec))
    if (e.path().filename().string().rfind("iter_", 0) == 0) files.push_back(e.path());
  return files;
}

RunFolder::RunFolder(const fs::path& out, EarlierRun earlier, const nlohmann::json& env_config,
                     const std::string& option, bool resumable)
    : out_(out), lock_(out.string(), option) {
  const std::vector<fs::path> files = run_files(out);
  if (!files.empty() && earlier == EarlierRun::refuse)
    throw std::runtime_error(
        option + " " + out.string() + " holds an earlier run (" +
        files.front().filename().string() + "); give " +
        (resumable ? "--resume " + (out / "checkpoint.json").string() + " to continue it, " : "") +
        "--overwrite to replace it, or another " + option);
  if (earlier == EarlierRun::overwrite)
    for (const fs::path& f : files) fs::remove(f);
  fs::create_directories(out / "checkpoints");
  write_json_atomic(env_config, env_config_path().string());
}

}  // namespace navenv::train
