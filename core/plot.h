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
  // Non-empty: the x of a row logged at step t is the value of this tag
  // logged last at a step <= t (e.g. "count/target_view_interactions",
  // the interactions that included the target view), not t itself. Rows
  // before the tag's first value, and the tag's own rows, are not drawn.
  std::string x_tag;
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

namespace mvrl {

// A panel of named series over a shared x (lines), or of grouped bars (one
// bar per series at each x), for figures that are not learning curves, such
// as per-latent-dimension analyses.
struct SeriesPanel {
  std::string title, xlabel, ylabel;
  bool bars = false;
  std::vector<double> x;
  std::vector<std::string> names;         // one per series
  std::vector<std::vector<double>> y;     // y[series][i] at x[i]
};

// Renders the panels in a grid of `cols` columns; returns the PNG path or ""
// (after a warning) when gnuplot is missing or fails, as plot_runs.
std::string plot_panels(const std::vector<SeriesPanel>& panels, const std::string& output,
                        const std::string& title = "", int cols = 2);

}  // namespace mvrl
