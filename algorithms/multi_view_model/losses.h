// The losses of multi-view model learning (paper section 3.2; the authors'
// variants from shared/specs/multi_view_model.md):
//   L_r   reconstruction: -log p(o | s) (Bernoulli over pixels for images,
//         unit-variance Gaussian for vectors) + KL(q || N(0, I)) floored at
//         free_bits_per_dim * K nats per sample;
//   L_p   prediction, in latent space (the paper: ||s_hat - s||^2, default)
//         or pixel space (the authors: decode s_hat ~ p(s_{t+1} | h_{t+1}),
//         score it against the next frame, + floored KL(pred || N(0, I)));
//   L_H   alignment of batch means of mu and logvar to a frozen reference;
//   L_t, L_pt  validation: view 0's inferred (or predicted) latent rendered
//         by another view's decoder, squared error against that view's frame.
// Every loss returns a scalar averaged over samples (and time steps).
#pragma once

#include <memory>

#include <torch/torch.h>

#include "models/multi_view_model.h"

namespace mvrl {

// ---- Closed-form helpers, summed over every non-batch dimension: [B] ----
// KL(q || N(0, I)) summed over the last dimension.
torch::Tensor kl_to_standard_normal(const DiagGaussian& q);
// "Free bits": each sample's KL counts at least `floor` nats, so the encoder
// is not pushed below it (the gradient is zero where the floor binds).
torch::Tensor free_bits(const torch::Tensor& kl, double floor);
// log N(x; mean, exp(log_std)^2), summed over all dimensions after the first.
torch::Tensor gaussian_log_likelihood(const torch::Tensor& x, const torch::Tensor& mean,
                                      const torch::Tensor& log_std);
// log Bernoulli(x; sigmoid(logits)), summed over all dimensions after the first.
torch::Tensor bernoulli_log_likelihood(const torch::Tensor& logits, const torch::Tensor& x);
// -log p(target | decoded) for a view's likelihood, [B].
torch::Tensor observation_nll(ObservationLikelihood likelihood, const torch::Tensor& decoded,
                              const torch::Tensor& target);

enum class PredictionLossForm { kLatent, kPixel };

struct MultiViewLossOptions {
  double free_bits_per_dim = 0.5;  // KL floor = this * K nats
  PredictionLossForm prediction_form = PredictionLossForm::kLatent;
  // Latent form: the inferred next latent is a target, not a thing to move
  // (else the encoders can shrink every latent together to cheat the distance).
  bool detach_latent_target = true;
  double alignment_alpha = 1.0;  // weight on the batch-mean-of-mu distance
  double alignment_beta = 0.1;   // weight on the batch-mean-of-logvar distance
  // L_H's means: over the whole minibatch (the authors), or per time step over
  // the sequences (the paper's formula; with corresponding views and a small
  // batch this is close to matching each frame's latent).
  enum class AlignmentMeans { kBatch, kTimeStep } alignment_means = AlignmentMeans::kBatch;
  // Open-loop (overshooting) training over this many steps: besides the
  // one-step predictions, the memory is rolled d = 2..H steps from every
  // start on its own predicted means and scored against the (detached)
  // posterior there; the terms of the depths are averaged (H is capped at a
  // window's length), so H = 1 is the one-step loss. Latent-form L_p and the ELBO's KL use it.
  int64_t open_loop_horizon = 1;
};

struct ReconstructionLoss {
  torch::Tensor total, nll, kl;  // total = nll + floored kl, scalars
  torch::Tensor mean, log_std;   // q(s | o) of the flattened observations, [N, K] (for L_H without a second pass)
};
// L_r of one view; obs [..., observation shape] (any leading dims, e.g. [B, L+1]).
ReconstructionLoss reconstruction_loss(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& obs,
                                       const MultiViewLossOptions& options);

struct PredictionLoss {
  torch::Tensor total;  // latent: the distance; pixel: nll + floored kl
  torch::Tensor distance, nll, kl;  // the parts of the chosen form (others undefined)
};
// L_p of one view; frames [B, L+1, observation shape], actions [B, L] or [B, L, A].
PredictionLoss prediction_loss(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& frames,
                               const torch::Tensor& actions, const MultiViewLossOptions& options);

// ---- The paper's objective, Eq. (ELBO): a sequential VAE ----
// One view's pass over frames [B, T, ...] and the actions between them
// [B, T-1, ...]: per frame the posterior (q(s_t | o_t, h_t) with the model's
// filtering posterior, else q(s_t | o_t)) and a reparameterised draw s_t;
// the memory, fed s_{t-1} and a_{t-1}, gives the prior p(s_t | h_t) of
// frames 2..T; `h`, `c` are its states after each of those steps.
struct SequencePass {
  torch::Tensor post_mean, post_log_std;    // [B, T, K]
  torch::Tensor samples;                    // [B, T, K]
  torch::Tensor prior_mean, prior_log_std;  // [B, T-1, K]
  torch::Tensor h, c;                       // [B, T-1, hidden]
};
SequencePass sequence_pass(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& frames,
                           const torch::Tensor& actions);

// Open-loop predictions from a pass: for depth d = 1..horizon, the memory's
// prediction of frames d+1..T (1-based) made d steps before, rolling on its
// own predicted means from the teacher-forced state there. Depth 1 is the
// pass's prior. Each entry: mean, log_std [B, T-d, K].
std::vector<DiagGaussian> open_loop_predictions(const MultiViewModelImpl& model, const SequencePass& pass,
                                                const torch::Tensor& actions, int64_t horizon);

struct ElboLoss {
  torch::Tensor total;           // nll + kl, the negated ELBO per frame (scalar)
  torch::Tensor nll, kl;         // per frame; kl includes the open-loop depths when H > 1
  torch::Tensor mean, log_std;   // the posterior of every frame, [B T, K] (for L_H)
};
// -ELBO of one view per frame: E_q[-log p(o_t | s_t)] + KL(q(s_t | H_t) ||
// p(s_t | h_t)), with p(s_1) = N(0, I); each frame's KL floored at
// free_bits_per_dim * K nats. With open_loop_horizon H > 1 the KL term is the
// mean over depths 1..H, the deeper ones against the detached posterior
// (latent overshooting). Gradients reach the memory's mean and variance.
ElboLoss elbo_loss(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& frames,
                   const torch::Tensor& actions, const MultiViewLossOptions& options);

// L_H for posteriors over [N, K] batches; `reference` is treated as a constant.
// groups = 1: one mean over all N rows (the authors). groups = G: the rows are
// [B, G] flattened (G time steps of B sequences) and each time step's mean over
// the B sequences is aligned, the distances averaged over the G steps (the
// paper's L_H, which sums ||mean_b mu_t^i - mean_b mu_t^1|| over t). Needs the
// reference's rows to correspond to the posterior's.
torch::Tensor alignment_loss(const DiagGaussian& posterior, const DiagGaussian& reference, double alpha,
                             double beta, int64_t groups = 1);

// L_t: view 0's observations [N, ...] -> posterior mean -> view `to`'s decoder,
// squared error against view `to`'s observations [N, ...]. No gradients.
torch::Tensor transformation_loss(const MultiViewModelImpl& model, int64_t to, const torch::Tensor& obs_view0,
                                  const torch::Tensor& obs_to);
// L_pt: view 0's frames [B, L+1, ...] -> posterior means of frames 0..L-1 ->
// the memory's predicted means of s_1..s_L -> view `to`'s decoder, squared
// error against view `to`'s frames 1..L. No gradients.
torch::Tensor predicted_transformation_loss(const MultiViewModelImpl& model, int64_t to,
                                            const torch::Tensor& frames_view0, const torch::Tensor& actions,
                                            const torch::Tensor& frames_to);

// A frozen copy of one view model (the alignment reference: view 0's VAE).
// Its parameters never require gradients; refresh() copies the source's
// current values in (the authors re-copy every iteration).
class FrozenReference {
 public:
  explicit FrozenReference(const torch::nn::Module& source);
  void refresh(const torch::nn::Module& source);
  DiagGaussian encode(const torch::Tensor& obs) const;  // under NoGradGuard
  std::vector<torch::Tensor> parameters() const { return copy_->parameters(); }
  // For checkpoints: callers may train view 0 after the last refresh (MV-PT's
  // correspondence steps do), so the copy is state of its own.
  torch::nn::Module& module() { return *copy_; }
  const torch::nn::Module& module() const { return *copy_; }

 private:
  std::shared_ptr<torch::nn::Module> copy_;
  ViewModel* view_ = nullptr;
};

}  // namespace mvrl
