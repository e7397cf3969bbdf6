// The layout every run writes:
//   runs/<name>/config.json      resolved config (defaults filled in)
//   runs/<name>/scalars.csv      wall_time,step,tag,value
//   runs/<name>/checkpoints/     atomic checkpoints
//   runs/<name>/plots/           PNG figures
//   runs/<name>/summary.json     final numbers, written atomically at the end
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace mvrl {

class RunDir {
 public:
  RunDir() = default;
  // Creates the directory tree (parents included).
  explicit RunDir(std::string root);

  const std::string& root() const { return root_; }
  std::string config_file() const { return root_ + "/config.json"; }
  std::string scalars_file() const { return root_ + "/scalars.csv"; }
  std::string checkpoints_dir() const { return root_ + "/checkpoints"; }
  std::string plots_dir() const { return root_ + "/plots"; }
  std::string summary_file() const { return root_ + "/summary.json"; }
  std::string sub(const std::string& name) const { return root_ + "/" + name; }

 private:
  std::string root_;
};

// Writes `text` to `file` via a temporary file in the same directory, fsync
// and rename, so readers see either the old or the new content, never half.
void write_file_atomic(const std::string& file, const std::string& text);
void write_json_atomic(const std::string& file, const nlohmann::json& value);

bool path_exists(const std::string& path);
void make_dirs(const std::string& path);

}  // namespace mvrl
