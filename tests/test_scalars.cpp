#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "core/scalars.h"
#include "test_helpers.h"

TEST_CASE("scalars: rows round trip", "[scalars]") {
  const std::string f = mvrl_test::temp_dir("scalars") + "/scalars.csv";
  {
    mvrl::ScalarWriter w(f);
    w.write(0, "eval/return/mean", 1.5);
    w.write(10, "train/loss", -0.25);
  }
  auto rows = mvrl::read_scalars(f);
  REQUIRE(rows.size() == 2);
  REQUIRE(rows[0].tag == "eval/return/mean");
  REQUIRE(rows[0].value == Approx(1.5));
  REQUIRE(rows[1].step == 10);
  REQUIRE(rows[1].wall_time > 1.6e9);
  {
    mvrl::ScalarWriter w(f, /*append=*/true);
    w.write(20, "train/loss", 3.0);
  }
  rows = mvrl::read_scalars(f);
  REQUIRE(rows.size() == 3);  // no second header on append
  REQUIRE_THROWS(mvrl::ScalarWriter(f).write(1, "bad,tag", 1.0));
}

TEST_CASE("scalars: a partial last line is ignored, a corrupt line is an error", "[scalars]") {
  const std::string f = mvrl_test::temp_dir("scalars") + "/scalars.csv";
  std::ofstream(f) << "wall_time,step,tag,value\n1.0,1,a,2\n1.0,2,a,3";
  REQUIRE(mvrl::read_scalars(f).size() == 1);
  std::ofstream(f) << "wall_time,step,tag,value\n1.0,x,a,2\n";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::read_scalars(f), ":2: malformed row");
  std::ofstream(f) << "something else\n";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::read_scalars(f), "not a scalars file");
}

TEST_CASE("scalars: a child killed mid-write leaves a CSV that parses", "[scalars]") {
  const std::string f = mvrl_test::temp_dir("scalars_kill") + "/scalars.csv";
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    mvrl::ScalarWriter w(f);
    for (int64_t i = 0;; ++i) w.write(i, "train/some_rather_long_tag_name_to_make_rows_longer", 0.001 * i);
  }
  // Let it write for a while, then kill it without warning.
  for (int i = 0; i < 200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::ifstream in(f, std::ios::ate);
    if (in && in.tellg() > 200000) break;
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  REQUIRE(WIFSIGNALED(status));
  const auto rows = mvrl::read_scalars(f);
  REQUIRE(rows.size() > 100);
  for (size_t i = 0; i < rows.size(); ++i) {
    REQUIRE(rows[i].step == static_cast<int64_t>(i));
    REQUIRE(rows[i].value == Approx(0.001 * static_cast<double>(i)));
  }
}
