#include <filesystem>

#include "core/plot.h"
#include "core/run_dir.h"
#include "core/scalars.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

void make_run(const std::string& dir, const std::string& label, int seed, double offset) {
  RunDir run(dir);
  write_json_atomic(run.config_file(), {{"label", label}, {"seed", seed}, {"lr", label == "a" ? 1 : 2}});
  ScalarWriter w(run.scalars_file());
  for (int s = 0; s <= 10; ++s) w.write(s * 100, "eval/return/mean", offset + s);
  w.write(0, "train/loss", 1.0);
}

}  // namespace

TEST_CASE("plot: runs that differ only in seed form one group", "[plot]") {
  const std::string root = mvrl_test::temp_dir("plot");
  make_run(root + "/a/seed_0", "a", 0, 0.0);
  make_run(root + "/a/seed_1", "a", 1, 1.0);
  make_run(root + "/b/seed_0", "b", 0, 5.0);
  const auto runs = expand_run_dirs({root + "/a", root + "/b"});
  REQUIRE(runs.size() == 3);
  const auto groups = group_runs(runs);
  REQUIRE(groups.size() == 2);
  REQUIRE(groups[0].label == "a");
  REQUIRE(groups[0].runs.size() == 2);
  REQUIRE(groups[1].label == "b");
  REQUIRE_THROWS(expand_run_dirs({root + "/missing"}));
}

TEST_CASE("plot: renders a PNG when gnuplot is installed", "[plot]") {
  const std::string root = mvrl_test::temp_dir("plot_png");
  make_run(root + "/a/seed_0", "a", 0, 0.0);
  make_run(root + "/a/seed_1", "a", 1, 1.0);
  PlotOptions opt;
  opt.tag_prefixes = {"eval/"};
  opt.output = root + "/curves.png";
  const std::string png = plot_runs({root + "/a"}, opt);
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
    REQUIRE(png.empty());  // a warning, not a failure
    return;
  }
  REQUIRE(png == opt.output);
  REQUIRE(std::filesystem::file_size(png) > 1000);
  // The resampled mean of seeds 0 and 1 is offset 0.5 from seed 0's curve.
  std::ifstream data(root + "/curves_data/t0_g0.dat");
  double x, mean, lo, hi;
  REQUIRE(data >> x >> mean >> lo >> hi);
  REQUIRE(x == 0);
  REQUIRE(mean == Approx(0.5));
  REQUIRE(lo == Approx(0.0));
  REQUIRE(hi == Approx(1.0));
}

TEST_CASE("plot: a log-x curve keeps its last point", "[plot]") {
  const std::string root = mvrl_test::temp_dir("plot_logx");
  {
    RunDir run(root + "/a/seed_0");
    write_json_atomic(run.config_file(), {{"label", "a"}, {"seed", 0}});
    ScalarWriter w(run.scalars_file());
    for (const int64_t step : {0, 16384, 32768, 98304, 196608}) w.write(step, "eval/return/mean", step / 1000.0);
  }
  PlotOptions opt;
  opt.tag_prefixes = {"eval/"};
  opt.logx = true;
  opt.output = root + "/curves.png";
  plot_runs({root + "/a"}, opt);  // the data file is written with or without gnuplot
  std::ifstream data(root + "/curves_data/t0_g0.dat");
  double x = 0, mean = 0, lo, hi, last_x = 0, last_mean = 0;
  while (data >> x >> mean >> lo >> hi) {
    last_x = x;
    last_mean = mean;
  }
  REQUIRE(last_x == 196608);
  REQUIRE(last_mean == Approx(196.608));
}
