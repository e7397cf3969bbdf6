#include "core/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/config.h"
#include "core/run_dir.h"
#include "core/scalars.h"

namespace mvrl {

namespace fs = std::filesystem;

namespace {

bool is_run(const fs::path& p) { return fs::exists(p / "scalars.csv"); }

json config_without_seed(const std::string& run) {
  const fs::path f = fs::path(run) / "config.json";
  if (!fs::exists(f)) return json::object();
  json c = load_json_file(f.string());
  c.erase("seed");
  c.erase("out");
  return c;
}

struct Series {
  std::vector<double> x, y;
};

// Linear interpolation of a run's curve at x; false outside its range.
bool interp(const Series& s, double x, double& y) {
  if (s.x.empty() || x < s.x.front() || x > s.x.back()) return false;
  auto it = std::lower_bound(s.x.begin(), s.x.end(), x);
  const size_t j = static_cast<size_t>(it - s.x.begin());
  if (s.x[j] == x || j == 0) {
    y = s.y[j];
    return true;
  }
  const double t = (x - s.x[j - 1]) / (s.x[j] - s.x[j - 1]);
  y = s.y[j - 1] + t * (s.y[j] - s.y[j - 1]);
  return true;
}

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("''") : std::string(1, c);
  return out + "'";
}

}  // namespace

std::vector<std::string> expand_run_dirs(const std::vector<std::string>& paths) {
  std::vector<std::string> runs;
  for (const auto& p : paths) {
    if (is_run(p)) {
      runs.push_back(p);
      continue;
    }
    if (!fs::is_directory(p)) throw std::runtime_error(p + ": not a run directory");
    // A method directory (seed_N below it) or an experiment's (METHOD/seed_N below it).
    std::vector<std::string> sub;
    for (const auto& e : fs::directory_iterator(p)) {
      if (!e.is_directory()) continue;
      if (is_run(e.path())) {
        sub.push_back(e.path().string());
        continue;
      }
      for (const auto& f : fs::directory_iterator(e.path()))
        if (f.is_directory() && is_run(f.path())) sub.push_back(f.path().string());
    }
    if (sub.empty()) throw std::runtime_error(p + ": no scalars.csv in it or in the two levels below it");
    std::sort(sub.begin(), sub.end());
    runs.insert(runs.end(), sub.begin(), sub.end());
  }
  return runs;
}

std::vector<CurveGroup> group_runs(const std::vector<std::string>& run_dirs) {
  std::vector<CurveGroup> groups;
  std::vector<json> keys;
  for (const auto& r : run_dirs) {
    const json key = config_without_seed(r);
    size_t g = 0;
    while (g < keys.size() && keys[g] != key) ++g;
    if (g == keys.size()) {
      keys.push_back(key);
      std::string label;
      if (key.contains("label") && key["label"].is_string()) label = key["label"];
      if (label.empty()) {
        fs::path p(r);
        label = p.filename().string();
        if (label.rfind("seed_", 0) == 0) label = p.parent_path().filename().string();
      }
      groups.push_back({label, {}});
    }
    groups[g].runs.push_back(r);
  }
  return groups;
}

namespace {
std::string run_gnuplot(const std::string& text, const fs::path& script, const std::string& output);
}  // namespace

std::string plot_runs(const std::vector<std::string>& paths, const PlotOptions& opt) {
  const auto runs = expand_run_dirs(paths);
  const auto groups = group_runs(runs);

  // tag -> group -> run series
  std::map<std::string, std::vector<std::vector<Series>>> data;
  std::vector<std::string> tag_order;
  for (size_t g = 0; g < groups.size(); ++g) {
    for (const auto& run : groups[g].runs) {
      std::map<std::string, Series> by_tag;
      const auto rows = read_scalars((fs::path(run) / "scalars.csv").string());
      std::map<int64_t, double> x_of_step;  // opt.x_tag's values by step
      if (!opt.x_tag.empty())
        for (const auto& row : rows)
          if (row.tag == opt.x_tag && std::isfinite(row.value)) x_of_step[row.step] = row.value;
      for (const auto& row : rows) {
        bool keep = opt.tag_prefixes.empty();
        for (const auto& pre : opt.tag_prefixes) keep = keep || row.tag.rfind(pre, 0) == 0;
        if (!keep || !std::isfinite(row.value)) continue;
        double x = static_cast<double>(row.step);
        if (!opt.x_tag.empty()) {
          if (row.tag == opt.x_tag) continue;
          auto it = x_of_step.upper_bound(row.step);
          if (it == x_of_step.begin()) continue;
          x = std::prev(it)->second;
        }
        auto& s = by_tag[row.tag];
        s.x.push_back(x);
        s.y.push_back(row.value);
      }
      for (auto& [tag, s] : by_tag) {
        // Sort by step; average duplicates at one step (e.g. several episodes ending together).
        std::vector<size_t> idx(s.x.size());
        for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
        std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return s.x[a] < s.x[b]; });
        Series t;
        for (size_t k = 0; k < idx.size();) {
          size_t e = k;
          double sum = 0;
          while (e < idx.size() && s.x[idx[e]] == s.x[idx[k]]) sum += s.y[idx[e++]];
          t.x.push_back(s.x[idx[k]]);
          t.y.push_back(sum / static_cast<double>(e - k));
          k = e;
        }
        if (!data.count(tag)) {
          data[tag].resize(groups.size());
          tag_order.push_back(tag);
        }
        data[tag][g].push_back(std::move(t));
      }
    }
  }
  if (tag_order.empty()) {
    std::fprintf(stderr, "warning: plot: no scalars to plot in %s\n", paths.front().c_str());
    return "";
  }
  std::sort(tag_order.begin(), tag_order.end());

  const std::string output =
      opt.output.empty() ? (fs::path(runs.front()) / "plots" / "curves.png").string() : opt.output;
  const fs::path out_dir = fs::path(output).parent_path();
  make_dirs(out_dir.string());
  const fs::path data_dir = out_dir / (fs::path(output).stem().string() + "_data");
  make_dirs(data_dir.string());

  const size_t n = tag_order.size();
  const size_t cols = std::min<size_t>(n, 3), rows = (n + cols - 1) / cols;
  std::ostringstream gp;
  gp << "set terminal pngcairo size " << 480 * cols << "," << 360 * rows + (opt.title.empty() ? 0 : 30)
     << " font ',9'\n";
  gp << "set output " << quote(output) << "\n";
  gp << "set multiplot layout " << rows << "," << cols
     << (opt.title.empty() ? "" : " title " + quote(opt.title) + " noenhanced") << "\n";
  gp << "set key bottom right noenhanced\nset grid\nset style fill transparent solid 0.2 noborder\n";
  if (opt.logx) gp << "set logscale x\n";
  for (size_t t = 0; t < n; ++t) {
    const std::string& tag = tag_order[t];
    std::ostringstream plot;
    int curves = 0;
    for (size_t g = 0; g < groups.size(); ++g) {
      const auto& series = data[tag][g];
      if (series.empty()) continue;
      double lo = INFINITY, hi = -INFINITY;
      for (const auto& s : series) {
        lo = std::min(lo, s.x.front());
        hi = std::max(hi, s.x.back());
      }
      if (opt.logx) lo = std::max(lo, 1.0);
      const fs::path f = data_dir / ("t" + std::to_string(t) + "_g" + std::to_string(g) + ".dat");
      std::ofstream out(f);
      const int pts = (hi > lo) ? opt.points : 1;
      for (int i = 0; i < pts; ++i) {
        double x = pts == 1 ? lo : lo + (hi - lo) * i / (pts - 1);
        if (opt.logx && pts > 1) x = std::exp(std::log(lo) + (std::log(hi) - std::log(lo)) * i / (pts - 1));
        // exp(log(hi)) can round past hi, and the last point would be dropped.
        if (i == pts - 1) x = hi;
        double sum = 0, mn = INFINITY, mx = -INFINITY;
        int k = 0;
        for (const auto& s : series) {
          double y;
          if (!interp(s, x, y)) continue;
          sum += y;
          mn = std::min(mn, y);
          mx = std::max(mx, y);
          ++k;
        }
        if (k > 0) out << x << ' ' << sum / k << ' ' << mn << ' ' << mx << '\n';
      }
      const int lc = static_cast<int>(g) + 1;
      const std::string title = groups[g].label + (series.size() > 1 ? " (" + std::to_string(series.size()) + " seeds)" : "");
      plot << (curves ? ", " : "") << quote(f.string()) << " using 1:3:4 with filledcurves lc " << lc
           << " notitle, " << quote(f.string()) << " using 1:2 "
           << (pts == 1 ? "with points pt 7 ps 1.5" : "with lines lw 2") << " lc " << lc
           << " title " << quote(title);
      ++curves;
    }
    gp << "set title " << quote(tag) << " noenhanced\n";
    gp << "set xlabel " << quote(opt.xlabel) << "\nset ylabel " << quote(tag) << " noenhanced\n";
    gp << "plot " << plot.str() << "\n";
  }
  gp << "unset multiplot\n";
  return run_gnuplot(gp.str(), data_dir / "plot.gp", output);
}

namespace {
std::string run_gnuplot(const std::string& text, const fs::path& script, const std::string& output) {
  std::ofstream(script) << text;
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
    std::fprintf(stderr,
                 "warning: gnuplot not found (apt-get install gnuplot-nox); plot script left at %s\n",
                 script.c_str());
    return "";
  }
  const std::string cmd = "gnuplot " + quote(script.string()) + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string log;
  if (p) {
    char buf[256];
    while (std::fgets(buf, sizeof buf, p)) log += buf;
  }
  const int rc = p ? ::pclose(p) : -1;
  if (rc != 0 || !fs::exists(output)) {
    std::fprintf(stderr, "warning: gnuplot failed (script %s): %s\n", script.c_str(), log.c_str());
    return "";
  }
  return output;
}
}  // namespace

std::string plot_panels(const std::vector<SeriesPanel>& panels, const std::string& output, const std::string& title,
                        int cols_wanted) {
  if (panels.empty()) return "";
  const fs::path out_dir = fs::path(output).parent_path();
  if (!out_dir.empty()) make_dirs(out_dir.string());
  const fs::path data_dir = (out_dir.empty() ? fs::path(".") : out_dir) / (fs::path(output).stem().string() + "_data");
  make_dirs(data_dir.string());
  const size_t n = panels.size();
  const size_t cols = std::min<size_t>(n, static_cast<size_t>(std::max(1, cols_wanted))), rows = (n + cols - 1) / cols;
  std::ostringstream gp;
  gp << "set terminal pngcairo size " << 560 * cols << "," << 360 * rows + (title.empty() ? 0 : 30)
     << " font ',9'\n";
  gp << "set output " << quote(output) << "\n";
  gp << "set multiplot layout " << rows << "," << cols << (title.empty() ? "" : " title " + quote(title) + " noenhanced")
     << "\n";
  gp << "set key top right noenhanced\nset grid\n";
  for (size_t p = 0; p < n; ++p) {
    const SeriesPanel& panel = panels[p];
    const fs::path f = data_dir / ("p" + std::to_string(p) + ".dat");
    std::ofstream out(f);
    for (size_t i = 0; i < panel.x.size(); ++i) {
      out << panel.x[i];
      for (const auto& y : panel.y) out << ' ' << (i < y.size() ? y[i] : NAN);
      out << '\n';
    }
    gp << "set title " << quote(panel.title) << " noenhanced\n";
    gp << "set xlabel " << quote(panel.xlabel) << " noenhanced\nset ylabel " << quote(panel.ylabel) << " noenhanced\n";
    if (panel.bars) {
      gp << "set style data histograms\nset style histogram clustered gap 1\nset style fill solid 0.8 noborder\n"
         << "set xtics rotate by 90 font ',7'\n";
    } else {
      gp << "set style data lines\nset xtics norotate font ',9'\n";
    }
    gp << "plot ";
    for (size_t s = 0; s < panel.y.size(); ++s) {
      const std::string name = s < panel.names.size() ? panel.names[s] : "series " + std::to_string(s);
      gp << (s ? ", " : "") << quote(f.string());
      if (panel.bars) {
        gp << " using " << s + 2 << ":xtic(1) title " << quote(name);
      } else {
        gp << " using 1:" << s + 2 << " with lines lw 2 title " << quote(name);
      }
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return run_gnuplot(gp.str(), data_dir / "plot.gp", output);
}

}  // namespace mvrl
