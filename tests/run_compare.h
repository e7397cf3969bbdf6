// Comparing two runs' files without what depends on the clock (wall time), and reading their logs.
#pragma once

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/scalars.h"

namespace mvrl_test {

// A whole file as a string ("" when missing): logs for INFO().
inline std::string read_text(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// scalars.csv as "step,tag,value" rows, wall time dropped.
inline std::vector<std::string> rows_without_wall_time(const std::string& file) {
  std::vector<std::string> out;
  for (const auto& r : mvrl::read_scalars(file))
    out.push_back(std::to_string(r.step) + "," + r.tag + "," + std::to_string(r.value));
  return out;
}

// A run's summary.json without its timings.
inline mvrl::json summary_without_timing(const std::string& file) {
  mvrl::json s = mvrl::load_json_file(file);
  for (const char* k : {"wall_time_s", "eval_time_s", "training_interactions_per_s", "timing", "solved_at_wall_time_s"})
    s.erase(k);
  return s;
}

}  // namespace mvrl_test
