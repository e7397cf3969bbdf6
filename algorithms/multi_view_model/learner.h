// Training of the multi-view model with the authors' schedule
// (shared/specs/multi_view_model.md, paper appendix C.1), for any
// MultiViewModel (conv and MLP views in any mix) and any source of sequences:
//
//   one iteration = P prediction minibatches (default 20), each one update of
//   the memory and every view model on sum_v L_p(v); then R reconstruction
//   updates (default 10) of the view models on sum_v L_r(v) + w * L_H(v),
//   reusing minibatches of that iteration; then the frozen reference (a copy
//   of view 0's model) is refreshed.
//
// Two Adam optimisers: the memory's (lr 1e-3, decayed after every prediction
// update as lr <- (lr - lr_min) * decay + lr_min, gradient values clipped to
// [-1, 1]) and the view models' (lr 1e-4, no clipping by default).
//
// Corresponding or non-corresponding data is the source's business: the
// learner only needs one [B, L+1, ...] sequence (and its actions) per view.
// L_H aligns batch means; it reads the batch's joint windows where the source
// gives them (corresponding frames), else the main windows. The validation
// losses L_t and L_pt need a corresponding batch (validate()).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "algorithms/flat_adam.h"
#include "algorithms/multi_view_model/losses.h"
#include "core/checkpoint.h"
#include "core/config.h"
#include "core/distributed.h"
#include "models/multi_view_model.h"

namespace mvrl {

// One minibatch: per view, frames [B, L+1, observation shape] and the actions
// taken between them, int64 [B, L] (discrete) or float [B, L, A].
struct MultiViewBatch {
  MultiViewBatch() = default;
  MultiViewBatch(std::vector<torch::Tensor> frames_, std::vector<torch::Tensor> actions_)
      : frames(std::move(frames_)), actions(std::move(actions_)) {}
  std::vector<torch::Tensor> frames;
  std::vector<torch::Tensor> actions;
  // Optional, for L_H on corresponding frames (the paper aligns the
  // posteriors of corresponding observations): per view v >= 1, windows that
  // view 0 and view v observed together, [B', L'+1, ...] each (index 0
  // unused). Where undefined (or absent), L_H reads `frames` of view v
  // against `frames` of view 0, as the authors' code does; that is only
  // right when the source's windows already correspond (Pong's loader).
  std::vector<torch::Tensor> joint_view0, joint_view;
  bool has_joint(int64_t view) const {
    return static_cast<int64_t>(joint_view.size()) > view && joint_view[static_cast<size_t>(view)].defined();
  }
};

// Draws a fresh minibatch of `batch` sequences of `length` + 1 frames.
using MultiViewSource = std::function<MultiViewBatch(int64_t batch, int64_t length)>;

struct MultiViewLearnerOptions {
  int64_t prediction_minibatches = 20;
  int64_t reconstruction_minibatches = 10;
  int64_t batch = 16;   // sequences per view
  int64_t length = 25;  // transitions per sequence (L; L+1 frames)
  double memory_lr = 1e-3;
  double memory_lr_min = 1e-5;
  double memory_lr_decay = 0.99999;
  double memory_clip_value = 1.0;  // 0: off
  double view_lr = 1e-4;
  double view_clip_norm = 0.0;  // 0: off (the authors clip only the memory)
  double alignment_weight = 0.5;  // w in L_r + w * L_H
  // Also align view 0 to its own frozen copy (a brake on drift); the paper
  // aligns the other views to view 0 only.
  bool align_view0 = false;
  // kAuthors: the authors' split, L_p updates (memory and views) then L_r +
  // w L_H updates (views). kElbo: the paper's Eq. (ELBO), every minibatch of
  // the schedule (P fresh, then R reused) one update of memory and views on
  // sum_v -ELBO_v + w L_H_v (the KL to the memory's prior trains its variance).
  enum class Objective { kAuthors, kElbo } objective = Objective::kAuthors;
  MultiViewLossOptions loss;
};

// Reads a "learner" config section (every key optional, defaults above; the
// caller finishes the reader).
MultiViewLearnerOptions read_learner_options(ConfigReader& c);

// Named scalars, e.g. "L_p/original", "L_t/original-transposed".
using LearnerStats = std::map<std::string, double>;

class MultiViewLearner {
 public:
  // view_names name the stats (default "view0", "view1", ...). The model
  // stays where it is; batches are moved to its device.
  MultiViewLearner(MultiViewModel model, MultiViewLearnerOptions options, std::vector<std::string> view_names = {});

  // One iteration of the schedule; stats averaged over its minibatches.
  LearnerStats iteration(const MultiViewSource& source);

  // The steps of an iteration, for callers with their own schedule.
  LearnerStats prediction_update(const MultiViewBatch& batch);
  LearnerStats reconstruction_update(const MultiViewBatch& batch);
  // objective kElbo: one update of memory and views on the negated ELBO + w L_H.
  LearnerStats elbo_update(const MultiViewBatch& batch);
  void refresh_reference();

  // Data-parallel minibatches: this learner is one rank of `group`; each
  // rank passes its shard of every minibatch (equal sizes), the gradients
  // are averaged over ranks before clipping, and the model starts from
  // rank 0's parameters (broadcast here), so every rank holds the same model.
  void set_data_parallel(std::shared_ptr<DataParallelGroup> group);

  // Validation on a corresponding batch, no gradients: L_t and L_pt for every
  // pair (view 0, view i), i >= 1, plus L_r and L_p of every view.
  LearnerStats validate(const MultiViewBatch& batch) const;

  int64_t iterations() const { return iterations_; }
  int64_t prediction_updates() const { return prediction_updates_; }
  int64_t reconstruction_updates() const { return reconstruction_updates_; }
  double memory_lr() const;
  const MultiViewLearnerOptions& options() const { return options_; }
  const std::vector<std::string>& view_names() const { return names_; }
  MultiViewModel& model() { return model_; }
  const MultiViewModel& model() const { return model_; }
  // "<view 0>-<view i>", the tag suffix of pair (0, i).
  std::string pair_name(int64_t view) const;

  // Everything needed to continue exactly (model, both optimisers, counters);
  // call between iterations (the frozen reference is saved too: a caller may
  // have trained view 0 since its refresh). The data source's RNG and
  // torch's are the caller's.
  void save(CheckpointWriter& ckpt, const std::string& prefix = "mvm") const;
  void load(CheckpointReader& ckpt, const std::string& prefix = "mvm");

 private:
  MultiViewBatch to_device(const MultiViewBatch& batch) const;
  // L_H of `view`: on the batch's joint windows where it has them (posterior
  // and reference encoded there), else on `posterior` (of the view's frames)
  // against `reference` (of view 0's frames).
  torch::Tensor alignment_term(const MultiViewBatch& batch, int64_t view, const DiagGaussian& posterior,
                               const DiagGaussian& reference) const;
  // `loss` + w * L_H for views that align (1.., and 0 with align_view0), logging L_H.
  torch::Tensor with_alignment(const MultiViewBatch& batch, int64_t view, const torch::Tensor& loss,
                               const DiagGaussian& posterior, const DiagGaussian& reference,
                               LearnerStats& stats) const;
  // One step of both optimisers on `total` (their gradient norms), then the memory's lr decay.
  std::vector<double> step_memory_and_views(const torch::Tensor& total);
  void check_batch(const MultiViewBatch& batch, const char* what) const;

  MultiViewModel model_;
  MultiViewLearnerOptions options_;
  std::vector<std::string> names_;
  std::unique_ptr<FrozenReference> reference_;
  std::unique_ptr<torch::optim::Adam> memory_optimizer_, view_optimizer_;
  // Objective kElbo: the same two Adams over flat buffers (a few ops per
  // step instead of ~10 per parameter tensor; the maths is torch's, and
  // every ELBO update reaches every parameter, so no parameter is skipped
  // as torch's Adam skips those without a gradient). The torch Adams then
  // only read checkpoints written before.
  std::unique_ptr<FlatAdam> memory_flat_, view_flat_;
  std::vector<torch::Tensor> memory_parameters_, view_parameters_;
  int64_t iterations_ = 0, prediction_updates_ = 0, reconstruction_updates_ = 0;
  std::shared_ptr<DataParallelGroup> group_;
};

}  // namespace mvrl
