// Learning curves from scalars.csv files, rendered by gnuplot (pngcairo).
// Runs whose config.json is equal apart from "seed" form one group, drawn as
// its mean with a min-max band; every tag gets its own panel.
#pragma once

#include <string>
#include <vector>

namespace mvrl {

struct PlotOptions {
  std::vector<std::string> tag_prefixes;  // only tags starting with one of these (empty = all)
  std::string output;                     // PNG path; default <first run>/plots/curves.png
  std::string title;
  std::string xlabel = "environment interactions";
  bool logx = false;
  int points = 80;  // resampling grid per curve
};

struct CurveGroup {
  std::string label;
  std::vector<std::string> runs;
};

// A directory holding scalars.csv is a run; any other directory stands for the
// runs directly below it. Throws std::runtime_error for a path with no runs.
std::vector<std::string> expand_run_dirs(const std::vector<std::string>& paths);

// Groups runs that differ only in their seed.
std::vector<CurveGroup> group_runs(const std::vector<std::string>& run_dirs);

// Renders the figure. Returns the PNG path, or "" (after a warning on stderr)
// when gnuplot is missing or fails: a missing plotter never fails a run.
std::string plot_runs(const std::vector<std::string>& paths, const PlotOptions& options);

}  // namespace mvrl
