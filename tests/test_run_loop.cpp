// The run loop every experiment shares (core/run_loop.h), driven by a toy
// job: its state is a sum of torch draws, so a resume that lost torch's
// generator, the job's state or the scalars position shows up in the log.
#include <catch2/catch.hpp>

#include <chrono>
#include <thread>

#include <unistd.h>

#include <fstream>
#include <iterator>
#include <cstdio>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/checkpoint.h"
#include "core/errors.h"
#include "core/resume.h"
#include "core/progress.h"
#include "core/run_loop.h"
#include "core/scalars.h"
#include "core/signals.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

struct ToyPlan {
  int64_t total = 12;
  int64_t eval_every = 3;
  int64_t stop_in_advance_at = -1;     // request a stop after this many units
  int64_t interrupt_eval_at = -1;      // the evaluation at this step is interrupted once
  int64_t non_finite_at = -1;          // advance() throws NonFiniteLoss on reaching this
};

class ToyJob : public RunJob {
 public:
  explicit ToyJob(ToyPlan& plan) : plan_(plan) {}
  int64_t progress() const override { return done_; }
  bool finished() const override { return done_ >= plan_.total; }
  void advance(ScalarWriter& log) override {
    if (done_ + 1 == plan_.non_finite_at) throw NonFiniteLoss("loss is nan");
    sum_ += torch::rand({1}).item<double>();
    ++done_;
    log.write(done_, "train/sum", sum_);
    if (done_ == plan_.stop_in_advance_at) request_stop();
  }
  bool evaluation_due() const override { return done_ > last_eval_ && done_ % plan_.eval_every == 0; }
  bool evaluate(ScalarWriter& log, const RunClock&) override {
    if (done_ == plan_.interrupt_eval_at) {
      plan_.interrupt_eval_at = -1;
      request_stop();
      return false;
    }
    log.write(done_, "eval/sum", sum_);
    last_eval_ = done_;
    return true;
  }
  void save(CheckpointWriter& ck) override {
    ck.add_counter("done", done_);
    ck.add_counter("last_eval", last_eval_);
    ck.add_json("sum", sum_);
  }
  void load(CheckpointReader& ck) override {
    done_ = ck.counter("done");
    last_eval_ = ck.counter("last_eval");
    sum_ = ck.json_value("sum").get<double>();
  }
  double sum() const { return sum_; }

 private:
  ToyPlan& plan_;
  int64_t done_ = 0, last_eval_ = 0;
  double sum_ = 0;
};

struct ToyRun {
  RunLoopResult result;
  double sum = 0;
  int builds = 0;
};

ToyRun run_toy(const std::string& dir, bool resume, ToyPlan& plan, int64_t checkpoint_every = 0) {
  RunLoopOptions o;
  o.dir = dir;
  o.resume = resume;
  o.kind = "toy";
  o.config = {{"toy", true}};
  o.label = "toy";
  o.total = plan.total;
  o.checkpoint_every = checkpoint_every;
  o.checkpoint_minutes = 0;
  ToyRun out;
  ToyJob* job = nullptr;
  RunLoop loop(o, [&]() -> std::unique_ptr<RunJob> {
    ++out.builds;
    torch::manual_seed(5);
    auto j = std::make_unique<ToyJob>(plan);
    job = j.get();
    return j;
  });
  out.result = loop.run();
  out.sum = job->sum();
  clear_stop_request();
  return out;
}

// The log without its wall-clock column, one "step tag value" per row.
std::vector<std::string> rows(const std::string& dir) {
  std::vector<std::string> out;
  char value[32];
  for (const auto& r : read_scalars(dir + "/scalars.csv")) {
    std::snprintf(value, sizeof value, "%.17g", r.value);
    out.push_back(std::to_string(r.step) + " " + r.tag + " " + value);
  }
  return out;
}

// The log of the same toy run, uninterrupted.
std::vector<std::string> uninterrupted_rows(const std::string& name) {
  ToyPlan plain;
  const std::string dir = mvrl_test::temp_dir(name);
  run_toy(dir, false, plain);
  return rows(dir);
}

}  // namespace

TEST_CASE("run loop: a run stopped mid-way and resumed equals an uninterrupted one", "[run_loop]") {
  ToyPlan plain;
  const std::string a = mvrl_test::temp_dir("loop_plain");
  const ToyRun whole = run_toy(a, false, plain);
  REQUIRE(whole.result.status == RunLoopResult::Status::kDone);

  ToyPlan stopping;
  stopping.stop_in_advance_at = 5;  // between evaluations, away from any checkpoint boundary
  const std::string b = mvrl_test::temp_dir("loop_stopped");
  const ToyRun first = run_toy(b, false, stopping, /*checkpoint_every=*/2);
  REQUIRE(first.result.status == RunLoopResult::Status::kStopped);
  REQUIRE(list_checkpoints(b + "/checkpoints").back().first == 5);  // the stop writes one
  REQUIRE(rows(b).size() < rows(a).size());
  stopping.stop_in_advance_at = -1;
  const ToyRun second = run_toy(b, true, stopping, 2);
  REQUIRE(second.result.status == RunLoopResult::Status::kDone);
  REQUIRE(second.result.resumed_from == 5);
  REQUIRE(rows(b) == rows(a));
  REQUIRE(second.sum == whole.sum);
  REQUIRE(list_checkpoints(b + "/checkpoints").size() == 2);  // rotation keeps the newest two
}

TEST_CASE("run loop: an interrupted evaluation writes no rows and is done once on resume", "[run_loop]") {
  const auto reference = uninterrupted_rows("loop_eval_plain");
  ToyPlan plan;
  plan.interrupt_eval_at = 6;
  const std::string b = mvrl_test::temp_dir("loop_eval_stopped");
  const ToyRun first = run_toy(b, false, plan);
  REQUIRE(first.result.status == RunLoopResult::Status::kStopped);
  for (const auto& row : rows(b)) REQUIRE(row.rfind("6 eval/sum ", 0) == std::string::npos);
  run_toy(b, true, plan);
  REQUIRE(rows(b) == reference);
}

TEST_CASE("run loop: a non-finite loss fails the run and keeps the last good checkpoint", "[run_loop]") {
  ToyPlan plan;
  plan.non_finite_at = 8;
  const std::string dir = mvrl_test::temp_dir("loop_nan");
  const ToyRun r = run_toy(dir, false, plan, /*checkpoint_every=*/2);
  REQUIRE(r.result.status == RunLoopResult::Status::kFailed);
  REQUIRE(r.result.error == "loss is nan");
  REQUIRE(list_checkpoints(dir + "/checkpoints").back().first == 6);
  REQUIRE(r.result.last_checkpoint == dir + "/checkpoints/ckpt_6.pt");
}

TEST_CASE("run loop: a corrupt newest checkpoint falls back to the older one and rebuilds the job", "[run_loop]") {
  const auto reference = uninterrupted_rows("loop_fallback_plain");
  ToyPlan plan;
  plan.stop_in_advance_at = 7;
  const std::string b = mvrl_test::temp_dir("loop_fallback");
  run_toy(b, false, plan, 2);  // checkpoints 6 and 7 remain
  const auto cks = list_checkpoints(b + "/checkpoints");
  REQUIRE(cks.size() == 2);
  REQUIRE(cks.back().first == 7);
  {
    std::ofstream bad(cks.back().second, std::ios::trunc);
    bad << "not a checkpoint";
  }
  plan.stop_in_advance_at = -1;
  const ToyRun resumed = run_toy(b, true, plan, 2);
  REQUIRE(resumed.builds == 2);
  REQUIRE(resumed.result.resumed_from == 6);
  REQUIRE(rows(b) == reference);
}

namespace {

// What `body` writes to stderr (the Progress lines), through a temporary file.
template <typename F>
std::string captured_stderr(F body) {
  const std::string path = mvrl_test::temp_dir("progress_capture") + "/stderr.txt";
  std::fflush(stderr);
  const int saved = ::dup(STDERR_FILENO);
  FILE* f = std::fopen(path.c_str(), "w");
  REQUIRE(f != nullptr);
  ::dup2(::fileno(f), STDERR_FILENO);
  body();
  std::fflush(stderr);
  ::dup2(saved, STDERR_FILENO);
  ::close(saved);
  std::fclose(f);
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

TEST_CASE("progress: long work inside one unit shows on the innermost active line, and nowhere without one", "[run_loop]") {
  const std::string out = captured_stderr([] {
    Progress::report_activity("before any line");
    {
      Progress outer("outer job", 100, "steps", 40);
      {
        Progress inner("inner job", 10);
        Progress::report_activity("model fit 3/100");
      }
      Progress::report_activity("random rollouts 7/20");
      outer.finish("stopped", /*complete=*/false);
      Progress::report_activity("after the finish");
    }
    Progress::report_activity("after every line");
  });
  INFO(out);
  REQUIRE(out.find("before any line") == std::string::npos);
  REQUIRE(out.find("inner job") != std::string::npos);
  REQUIRE(out.find("model fit 3/100") != std::string::npos);
  REQUIRE(out.find("inner job") < out.find("model fit 3/100"));
  // Back to the outer line once the inner one is gone, at the resumed run's position.
  const size_t note = out.find("random rollouts 7/20");
  REQUIRE(note != std::string::npos);
  const size_t line_start = out.rfind('\n', note) == std::string::npos ? 0 : out.rfind('\n', note) + 1;
  REQUIRE(out.compare(line_start, 31, "outer job  40.0% 40/100 steps |") == 0);
  // A stopped run's last line says where it stopped, not the total.
  REQUIRE(out.find("stopped") != std::string::npos);
  REQUIRE(out.find("100/100") == std::string::npos);
  REQUIRE(out.find("after the finish") == std::string::npos);
  REQUIRE(out.find("after every line") == std::string::npos);
}

TEST_CASE("progress: with work queued after it, the outermost line's ETA covers all of it", "[run_loop]") {
  const std::string out = captured_stderr([] {
    Progress::set_work_after(300);
    {
      Progress run("this run", 100);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));  // a measurable rate
      run.update(50);
      {
        Progress inner("its model fit", 10);
        inner.update(5);  // a nested line is not the run's: no experiment ETA there
      }
      run.finish();
    }
    Progress::set_work_after(0);
    Progress alone("alone", 100);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    alone.update(50);
    alone.finish();
  });
  INFO(out);
  auto line_of = [&](const std::string& label) {
    const size_t at = out.find(label);
    REQUIRE(at != std::string::npos);
    return out.substr(at, out.find('\n', at) - at);
  };
  CHECK(line_of("this run  50.0%").find(", all runs ") != std::string::npos);
  CHECK(line_of("its model fit").find("all runs") == std::string::npos);
  CHECK(line_of("this run 100.0%").find("all runs") == std::string::npos);  // the final line says what it took
  CHECK(line_of("alone  50.0%").find("all runs") == std::string::npos);
}
