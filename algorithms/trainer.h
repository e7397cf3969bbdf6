// A method of the policy-learning experiment (random, and later PPO, MV-MF,
// MV-PT, ...). The experiment loop owns evaluation, logging, checkpoints and
// stopping; a Trainer only learns, in chunks of interactions.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "algorithms/policy.h"
#include "core/checkpoint.h"
#include "core/config.h"
#include "core/scalars.h"
#include "envs/registry.h"

namespace mvrl {

class Trainer {
 public:
  virtual ~Trainer() = default;
  // Environment interactions so far, every one counted (random rollouts too).
  virtual int64_t interactions() const = 0;
  // Learns until interactions() >= target (it may overshoot by one batch).
  // The experiment loops call it with target = interactions() + 1, so they
  // can stop, evaluate or checkpoint after any whole iteration; a trainer's
  // state must therefore be complete between iterations.
  virtual void train_until(int64_t target, ScalarWriter& log) = 0;
  // The policy that acts in `view` at test time (per-view agents differ).
  virtual Policy& policy_for_view(int view) = 0;
  // How test episodes "in view j" are observed: by default only view j
  // (the paper's per-view test); MV-MF trained on all views at once is
  // tested with all views present (see docs/algorithms.md).
  virtual ViewSchedule eval_schedule(int view) const { return ViewSchedule::fixed(view); }
  // Per view, the interactions in which that view was observed (the paper's
  // few-shot cost of a target view): by default every interaction sees every
  // view. PPO per view: each agent's own; MV-PT: the target views' recorded
  // transitions (random rollouts, target episodes).
  virtual std::vector<int64_t> view_interactions(int num_views) const {
    return std::vector<int64_t>(static_cast<size_t>(num_views), interactions());
  }
  // Training episodes so far, random ones included, for protocols that count
  // rollouts (table 1: rollouts x 40); -1 where a method does not count them.
  virtual int64_t training_rollouts() const { return -1; }
  // Where the time went (seconds in rollouts, updates, ...), for summary.json;
  // kept out of scalars.csv so that stays identical across reruns.
  virtual json timing() const { return json::object(); }
  // A line for the run's log on how it computes (PPO: which update path).
  virtual std::string description() const { return ""; }
  virtual void save(CheckpointWriter& ckpt) = 0;
  virtual void load(CheckpointReader& ckpt) = 0;
};

struct TrainerContext {
  EnvConfig env;
  uint64_t seed = 0;
  int64_t total_interactions = 0;
};

// Reads its own section (and finishes it).
using TrainerFactory = std::function<std::unique_ptr<Trainer>(ConfigReader& method, const TrainerContext& ctx)>;
void register_trainer(const std::string& method, TrainerFactory factory);
std::vector<std::string> trainer_methods();
std::unique_ptr<Trainer> make_trainer(const std::string& method, ConfigReader& section, const TrainerContext& ctx);

}  // namespace mvrl
