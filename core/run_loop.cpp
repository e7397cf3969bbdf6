#include "core/run_loop.h"

#include <cstdio>

#include <torch/torch.h>

#include "core/checkpoint.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/progress.h"
#include "core/resume.h"
#include "core/run_dir.h"
#include "core/scalars.h"
#include "core/signals.h"

namespace mvrl {

RunLoop::RunLoop(RunLoopOptions options, std::function<std::unique_ptr<RunJob>()> make)
    : options_(std::move(options)), run_(options_.dir), make_(std::move(make)) {}

RunLoop::~RunLoop() = default;

void RunLoop::checkpoint() {
  const RunDir& run = run_;
  CheckpointWriter ck(options_.kind);
  job_->save(ck);
  ck.add_json("wall_time", clock_.seconds());
  ck.add_torch_rng();
  if (options_.group) ck.add_json("data_parallel_world_size", options_.group->world_size());
  add_scalars_position(ck, *log_);
  last_checkpoint_ = run.checkpoints_dir() + "/ckpt_" + std::to_string(job_->progress()) + ".pt";
  ck.save(last_checkpoint_);
  keep_last_checkpoints(run.checkpoints_dir(), options_.keep_checkpoints);
}

RunLoopResult RunLoop::run() {
  const RunDir& run = run_;
  RunLoopResult out;
  job_ = make_();
  std::unique_ptr<CheckpointReader> loaded;
  double wall_before = 0;
  const std::string latest =
      !options_.resume ? "" : resume_from_newest(run.checkpoints_dir(), [&](const std::string& file, int attempt) {
        if (attempt > 0) job_ = make_();  // a failed load may have left the job half-restored
        auto ck = std::make_unique<CheckpointReader>(file, options_.kind);
        job_->load(*ck);
        wall_before = ck->has("json.wall_time") ? ck->json_value("wall_time").get<double>() : 0.0;
        const int64_t world = options_.group ? options_.group->world_size() : 1;
        const int64_t saved = ck->has("json.data_parallel_world_size")
                                  ? ck->json_value("data_parallel_world_size").get<int64_t>()
                                  : 1;
        if (saved != world)
          throw CheckpointError("written by a run of " + std::to_string(saved) + " data-parallel rank(s); this run has " +
                                std::to_string(world) + " (resume with the same WORLD_SIZE)");
        ck->restore_torch_rng();
        loaded = std::move(ck);
      });
  if (loaded) {
    restore_scalars_position(*loaded, run.scalars_file(), job_->progress());
    loaded.reset();
    clock_.set_before(wall_before);
    last_checkpoint_ = latest;
    std::fprintf(stderr, "resuming %s from %s (%lld %s)\n", options_.dir.c_str(), latest.c_str(),
                 static_cast<long long>(job_->progress()), options_.unit.c_str());
  } else if (!options_.config.is_null() && (!options_.resume || !path_exists(run.config_file()))) {
    write_json_atomic(run.config_file(), options_.config);
  }
  if (options_.group) {
    // Every rank must continue from the same step: a rank killed between
    // two ranks' checkpoints leaves them one checkpoint apart.
    const double here = static_cast<double>(job_->progress());
    const double main = options_.group->from_main(here, "the resumed step");
    if (options_.group->any(here != main, "the resumed step"))
      throw std::runtime_error("the data-parallel ranks resumed from different checkpoints (rank 0 at " +
                               std::to_string(static_cast<int64_t>(main)) + "; rank " +
                               std::to_string(options_.group->rank()) + " at " +
                               std::to_string(static_cast<int64_t>(here)) +
                               "); remove the newer checkpoints so every rank has the same newest one");
  }
  log_ = std::make_unique<ScalarWriter>(run.scalars_file(), /*append=*/!latest.empty());
  out.resumed_from = job_->progress();
  const std::string about = job_->description();
  if (!about.empty()) std::fprintf(stderr, "%s: %s\n", options_.label.c_str(), about.c_str());

  Progress progress(options_.label, options_.total, options_.unit, job_->progress());
  CheckpointSchedule schedule(options_.checkpoint_every, options_.checkpoint_minutes, job_->progress());
  bool stopped = false;
  // Evaluate when due, else train one iteration; checkpoint when due, after
  // the evaluation of that step. A resumed run restarts exactly where its
  // checkpoint was written, so nothing is repeated or skipped.
  try {
    while (true) {
      bool stop = stop_requested(), evaluate = job_->evaluation_due();
      if (options_.group) {
        // One collective: any rank's stop, and rank 0's evaluation decision
        // (the other ranks only keep its cadence, and must take the same turns).
        torch::Tensor votes = torch::tensor({stop ? 1.0 : 0.0, options_.group->rank() == 0 && evaluate ? 1.0 : 0.0},
                                            torch::kFloat64);
        options_.group->all_reduce_sum(votes, "the stop and evaluation decisions");
        stop = votes[0].item<double>() > 0;
        evaluate = votes[1].item<double>() > 0;
      }
      if (stop) {
        stopped = true;
        break;
      }
      if (evaluate) {
        const double e0 = clock_.session_seconds();
        const bool complete = job_->evaluate(*log_, clock_);
        out.eval_seconds += clock_.session_seconds() - e0;
        // Interrupted by a stop. Data-parallel ranks finish the iteration
        // (its collectives) and stop together at the next agreement.
        if (!complete && !options_.group) {
          stopped = true;
          break;
        }
      } else if (job_->finished()) {
        break;
      } else {
        job_->advance(*log_);
      }
      progress.update(job_->progress(), job_->progress_note());
      // (The last checkpoint comes after the loop, whatever the schedule says.)
      bool due = options_.checkpoints && !job_->evaluation_due() && !job_->finished() && schedule.due(job_->progress());
      // Rank 0's schedule decides (its evaluation state and clock are the run's).
      if (options_.group) due = options_.group->from_main(due ? 1.0 : 0.0, "the checkpoint decision") > 0;
      if (due) {
        checkpoint();
        schedule.written(job_->progress());
      }
    }
  } catch (const NonFiniteLoss& e) {
    // The state now is mid-update: it is not saved over the last good checkpoint.
    progress.finish("failed", /*complete=*/false);
    out.status = RunLoopResult::Status::kFailed;
    out.error = e.what();
    out.last_checkpoint = last_checkpoint_;
    return out;
  }
  if (options_.checkpoints) checkpoint();
  progress.finish(stopped ? "stopped" : job_->finish_note(), /*complete=*/!stopped);
  out.status = stopped ? RunLoopResult::Status::kStopped : RunLoopResult::Status::kDone;
  out.last_checkpoint = last_checkpoint_;
  return out;
}

}  // namespace mvrl
