// The learned multi-view model as MV-PT and MV-MB use it on vector views:
// a MultiViewModel (one MLP VAE per view, one shared LSTM memory), the
// per-view scaling of observations it is trained on, and its training by
// MultiViewLearner (the authors' schedule, algorithms/multi_view_model/
// learner.h) on sequence windows drawn from an EpisodeBuffer.
//
// Scaling: observations are standardised per element with the statistics of
// the first data the model sees (the random rollouts), then divided by
// `decoder_std`: the VAE's decoder is a unit-variance Gaussian, and on raw
// Cartpole observations (pole angle ~0.05 rad) a unit variance would let the
// model ignore the angle, which is what balancing needs.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "algorithms/multi_view_model/learner.h"
#include "algorithms/mv_pt/episode_buffer.h"
#include "core/checkpoint.h"
#include "core/config.h"
#include "envs/space.h"
#include "envs/vec_env.h"
#include "models/multi_view_model.h"

namespace mvrl {

struct LatentModelOptions {
  int64_t latent_dim = 8;
  int64_t memory_hidden = 64;
  std::vector<int64_t> hidden{64, 64};
  double decoder_std = 0.2;  // in standard deviations of each observation element
  // The paper's q(s_t | H_t) (MultiViewModelOptions::filtering_posterior);
  // needs learner.objective "elbo".
  bool filtering_posterior = false;
  // The memory predicts s_{t+1} - s_t (LatentMemoryOptions::residual); not
  // in the paper, which leaves the memory's parametrisation open.
  bool memory_residual = false;
  // Training runs the memory's LSTM as models/fused_lstm.h (the same maths,
  // faster; equal to torch's LSTM to float rounding); false: torch's LSTM.
  bool fused_memory = true;
  // The learner's "learner" subsection; windows of `length` transitions,
  // so episodes shorter than that train nothing.
  MultiViewLearnerOptions learner;
  // Not in the paper (0 = off): after each learner iteration, this many
  // Adam steps (lr `correspondence_lr`) pulling every other view's posterior
  // mean onto view 0's (detached) on frames observed together (the random
  // rollouts see every view at once).
  int64_t correspondence_updates = 0;
  double correspondence_lr = 1e-3;
  // Which frames L_H aligns: windows view 0 and view v observed together
  // (kCorresponding, the paper: the posteriors of corresponding
  // observations), or each view's own training windows (kIndependent, what
  // mvrl did before: once the agent's data fills the policy view, the two
  // batch means compare different state distributions).
  enum class AlignmentFrames { kCorresponding, kIndependent } alignment_frames = AlignmentFrames::kCorresponding;
};

// Reads a "model" section (every key optional, with a "learner"
// subsection read by read_learner_options); the caller finishes it.
LatentModelOptions read_latent_model_options(ConfigReader& c);

using ModelStats = LearnerStats;

class LatentModel;

// Filtering inference over running episodes (the model's filtering
// posterior): per row, the memory state after the previous latent and
// action. infer() reads it; advance() steps it with the latent just
// inferred and the action taken; restart() clears the rows whose episode
// begins. Without a filtering posterior infer() is LatentModel::infer.
class PolicyScript;

class LatentTracker {
 public:
  LatentTracker(const LatentModel& model, int64_t preferred) : model_(model), preferred_(preferred) {}
  torch::Tensor infer(const VecObs& obs, bool sample);
  void advance(const torch::Tensor& actions);
  void restart(const torch::Tensor& starts);  // bool [N]
  const LatentModel& model() const { return model_; }
  int64_t preferred() const { return preferred_; }
  void save(CheckpointWriter& ckpt, const std::string& prefix) const;
  void load(CheckpointReader& ckpt, const std::string& prefix);

 private:
  void ensure(int64_t rows);
  const LatentModel& model_;
  int64_t preferred_;
  MemoryState state_;
  torch::Tensor last_;  // the posterior means infer() returned last, [N, K]
};

class LatentModel {
 public:
  // The learner aligns every view to view 0's frozen VAE (L_H).
  LatentModel(const LatentModelOptions& options, const std::vector<Space>& view_spaces, const Space& action_space);

  int64_t latent_dim() const { return options_.latent_dim; }
  int64_t num_views() const { return model_->num_views(); }
  MultiViewModel& model() { return model_; }
  const MultiViewModel& model() const { return model_; }

  // Fixes the per-view scaling from the buffer's data (views without data
  // keep mean 0, std 1). Call once, before the first fit().
  void set_scaling(const EpisodeBuffer& buffer);
  // Data-parallel (one LatentModel per rank, each with its own buffer):
  // rank 0's parameters on every rank now; from then on every gradient
  // step averages the ranks' gradients (the learner's and the
  // correspondence steps), set_scaling pools every rank's frames, and the
  // ranks agree on which correspondence terms they take. Every rank must
  // call fit() and correspond() alike.
  void set_data_parallel(std::shared_ptr<DataParallelGroup> group);
  torch::Tensor scale(int64_t view, const torch::Tensor& obs) const;    // raw -> model space
  torch::Tensor unscale(int64_t view, const torch::Tensor& x) const;    // model space -> raw

  // Posterior mean of s from one view's raw observations [N, d] (no gradients).
  // With `sample`, a draw from q(s | o) instead of its mean. With the
  // filtering posterior, `memory_h` [N, hidden] is the memory's state after
  // the previous latent and action (undefined: zeros, an episode's start).
  torch::Tensor infer(int64_t view, const torch::Tensor& obs, bool sample = false,
                      const torch::Tensor& memory_h = {}) const;
  // Row by row from a VecObs: the scheduled view where one is scheduled
  // (obs.active >= 0); in "all" mode the `preferred` view if present, else
  // the first present view (a failed sensor is replaced by another view).
  torch::Tensor infer(const VecObs& obs, int64_t preferred, bool sample = false,
                      const torch::Tensor& memory_h = {}) const;
  bool filtering() const { return options_.filtering_posterior; }
  // infer(obs, preferred) as TorchScript (mvrl_export): the posterior mean
  // of the view each row is inferred from (chosen by the presence mask, as
  // in "all" mode: the preferred view where present, else the first present
  // one); with the filtering posterior the memory becomes the script's
  // state. `views`: each view's flat float input [n, d_v] as an expression.
  std::string to_script(PolicyScript& script, int64_t preferred, const std::vector<std::string>& views) const;
  // The posterior behind infer(), q(s | o) or q(s | o, h), for rows of a VecObs.
  DiagGaussian posterior(const VecObs& obs, int64_t preferred, const torch::Tensor& memory_h = {}) const;
  // The view row i of `obs` is inferred from (the rule above), int64 [N].
  torch::Tensor inferring_view(const VecObs& obs, int64_t preferred) const;

  // `iterations` learner iterations on windows from `buffer` (every view
  // needs an episode of at least `length` transitions); their mean stats.
  ModelStats fit(const EpisodeBuffer& buffer, int64_t iterations);
  // `updates` correspondence steps alone (views 1.. pulled onto view 0's
  // posterior means on frames observed together; only those views'
  // encoders move): the loss L_c summed over the steps taken / `updates`,
  // and the steps taken (0 when correspondence is off or no frames
  // correspond).
  struct CorrespondenceStats {
    double loss;
    int64_t updates;
  };
  CorrespondenceStats correspond(const EpisodeBuffer& buffer, int64_t updates);
  // Open-loop prediction error in `view`'s raw units, the test of a model a
  // planner relies on: s_0 inferred from the first frame of `batch` windows
  // of `horizon` recorded transitions, then the memory rolled on the recorded
  // actions feeding back its own mean predictions, decoded and compared with
  // the recorded frames. Undefined tensors when no episode is long enough.
  struct OpenLoopError {
    torch::Tensor reconstruction;  // [d]: RMSE of decode(infer(frame 0)) per observation entry
    torch::Tensor model;           // [horizon, d]: RMSE of the open-loop prediction per step and entry
    torch::Tensor hold;            // [horizon, d]: RMSE of predicting frame 0 forever (the trivial model)
  };
  OpenLoopError open_loop_error(const EpisodeBuffer& buffer, int64_t view, int64_t horizon, int64_t batch);
  // Gradient updates so far (prediction and reconstruction minibatches).
  int64_t updates() const { return learner_->prediction_updates() + learner_->reconstruction_updates(); }

  void save(CheckpointWriter& ckpt, const std::string& prefix) const;
  void load(CheckpointReader& ckpt, const std::string& prefix);

 private:
  LatentModelOptions options_;
  MultiViewModel model_{nullptr};
  std::unique_ptr<MultiViewLearner> learner_;
  std::unique_ptr<torch::optim::Adam> correspondence_;
  std::vector<torch::Tensor> correspondence_params_;
  std::vector<torch::Tensor> mean_, std_;
  std::shared_ptr<DataParallelGroup> group_;
};

}  // namespace mvrl
