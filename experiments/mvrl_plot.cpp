// mvrl_plot RUN_DIR... [--tags PREFIX,...] [--out FILE.png] [--title T] [--logx] [--x-tag TAG]
// Learning curves (one panel per tag) from runs' scalars.csv; runs that
// differ only in seed are drawn as mean and min-max band.
#include <cstdio>
#include <sstream>

#include "core/cli.h"
#include "core/plot.h"

namespace {

const char* kUsage =
    "usage: mvrl_plot RUN_DIR... [--tags PREFIX[,PREFIX...]] [--out FILE.png] [--title TITLE] [--logx]\n"
    "                 [--x-tag TAG] [--xlabel LABEL]\n"
    "  A RUN_DIR holds scalars.csv, or has run directories right below it.\n"
    "  --x-tag: draw against that scalar's value instead of the step, e.g.\n"
    "  count/target_view_interactions (the interactions that included the target view).";

int body(int argc, char** argv) {
  std::vector<std::string> dirs;
  mvrl::PlotOptions opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + ": missing value (see --help)");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      std::puts(kUsage);
      return 0;
    } else if (a == "--tags") {
      std::stringstream ss(value());
      std::string t;
      while (std::getline(ss, t, ',')) opt.tag_prefixes.push_back(t);
    } else if (a == "--out") {
      opt.output = value();
    } else if (a == "--title") {
      opt.title = value();
    } else if (a == "--logx") {
      opt.logx = true;
    } else if (a == "--x-tag") {
      opt.x_tag = value();
      if (opt.xlabel == mvrl::PlotOptions{}.xlabel) opt.xlabel = opt.x_tag;
    } else if (a == "--xlabel") {
      opt.xlabel = value();
    } else if (!a.empty() && a[0] == '-') {
      throw std::invalid_argument("unknown option " + a + " (see --help)");
    } else {
      dirs.push_back(a);
    }
  }
  if (dirs.empty()) throw std::invalid_argument("no RUN_DIR given (see --help)");
  const std::string png = mvrl::plot_runs(dirs, opt);
  if (png.empty()) return 1;
  std::printf("%s\n", png.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_plot", body, argc, argv); }
