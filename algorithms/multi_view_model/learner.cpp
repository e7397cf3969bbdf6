#include "algorithms/multi_view_model/learner.h"

#include "algorithms/gradient_step.h"

namespace mvrl {

namespace {

void accumulate(LearnerStats& sum, const LearnerStats& add) {
  for (const auto& [k, v] : add) sum[k] += v;
}

LearnerStats scaled(LearnerStats s, double factor) {
  for (auto& [k, v] : s) v *= factor;
  return s;
}

torch::Tensor flat_posterior_input(const torch::Tensor& frames) {
  // [B, L+1, ...] -> [B (L+1), ...]
  std::vector<int64_t> shape{-1};
  for (int64_t d = 2; d < frames.dim(); ++d) shape.push_back(frames.size(d));
  return frames.reshape(shape);
}

void set_lr(torch::optim::Adam& adam, double lr) {
  for (auto& group : adam.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

}  // namespace

MultiViewLearnerOptions read_learner_options(ConfigReader& c) {
  MultiViewLearnerOptions o;
  o.prediction_minibatches = c.integer("prediction_minibatches", o.prediction_minibatches, Range::at_least(0));
  o.reconstruction_minibatches =
      c.integer("reconstruction_minibatches", o.reconstruction_minibatches, Range::at_least(0));
  if (o.prediction_minibatches + o.reconstruction_minibatches == 0)
    c.fail("reconstruction_minibatches", "an iteration needs at least one minibatch");
  if (o.prediction_minibatches == 0 && o.reconstruction_minibatches > 0)
    c.fail("prediction_minibatches", "reconstruction updates reuse the prediction minibatches: expected >= 1");
  o.batch = c.integer("batch", o.batch, Range::closed(1, 1 << 20));
  o.length = c.integer("length", o.length, Range::closed(1, 1 << 20));
  o.memory_lr = c.number("memory_lr", o.memory_lr, Range::positive());
  o.memory_lr_min = c.number("memory_lr_min", o.memory_lr_min, Range::at_least(0));
  o.memory_lr_decay = c.number("memory_lr_decay", o.memory_lr_decay, Range::open_closed(0, 1));
  o.memory_clip_value = c.number("memory_clip_value", o.memory_clip_value, Range::at_least(0));
  o.view_lr = c.number("view_lr", o.view_lr, Range::positive());
  o.view_clip_norm = c.number("view_clip_norm", o.view_clip_norm, Range::at_least(0));
  o.alignment_weight = c.number("alignment_weight", o.alignment_weight, Range::at_least(0));
  o.align_view0 = c.boolean("align_view0", o.align_view0);
  o.objective = c.string("objective", "authors", {"authors", "elbo"}) == "elbo"
                    ? MultiViewLearnerOptions::Objective::kElbo
                    : MultiViewLearnerOptions::Objective::kAuthors;
  o.loss.open_loop_horizon = c.integer("open_loop_horizon", o.loss.open_loop_horizon, Range::closed(1, 1000));
  o.loss.free_bits_per_dim = c.number("free_bits_per_dim", o.loss.free_bits_per_dim, Range::at_least(0));
  o.loss.prediction_form =
      c.string("prediction_loss", "latent", {"latent", "pixel"}) == "pixel" ? PredictionLossForm::kPixel
                                                                           : PredictionLossForm::kLatent;
  o.loss.detach_latent_target = c.boolean("detach_latent_target", o.loss.detach_latent_target);
  o.loss.alignment_alpha = c.number("alignment_alpha", o.loss.alignment_alpha, Range::at_least(0));
  o.loss.alignment_beta = c.number("alignment_beta", o.loss.alignment_beta, Range::at_least(0));
  o.loss.alignment_means = c.string("alignment_means", "batch", {"batch", "time_step"}) == "time_step"
                               ? MultiViewLossOptions::AlignmentMeans::kTimeStep
                               : MultiViewLossOptions::AlignmentMeans::kBatch;
  return o;
}

MultiViewLearner::MultiViewLearner(MultiViewModel model, MultiViewLearnerOptions options,
                                   std::vector<std::string> view_names)
    : model_(std::move(model)), options_(std::move(options)), names_(std::move(view_names)) {
  const int64_t n = model_->num_views();
  if (names_.empty())
    for (int64_t v = 0; v < n; ++v) names_.push_back("view" + std::to_string(v));
  TORCH_CHECK(static_cast<int64_t>(names_.size()) == n, "MultiViewLearner: ", names_.size(),
              " view names for a model of ", n, " views");
  TORCH_CHECK(options_.batch >= 1 && options_.length >= 1, "MultiViewLearner: batch and length must be >= 1");
  memory_parameters_ = model_->memory->parameters();
  view_parameters_ = model_->views->parameters();
  // The filtering posterior is part of q: it trains with the view models.
  if (model_->filtering())
    for (const auto& p : model_->filter->parameters()) view_parameters_.push_back(p);
  memory_optimizer_ = std::make_unique<torch::optim::Adam>(memory_parameters_,
                                                           torch::optim::AdamOptions(options_.memory_lr));
  view_optimizer_ =
      std::make_unique<torch::optim::Adam>(view_parameters_, torch::optim::AdamOptions(options_.view_lr));
  if (options_.objective == MultiViewLearnerOptions::Objective::kElbo) {
    FlatAdamOptions memory, views;
    memory.lr = options_.memory_lr;
    views.lr = options_.view_lr;
    memory_flat_ = std::make_unique<FlatAdam>(memory_parameters_, memory);
    view_flat_ = std::make_unique<FlatAdam>(view_parameters_, views);
  }
  reference_ = std::make_unique<FrozenReference>(*model_->view_module(0));
}

double MultiViewLearner::memory_lr() const {
  if (memory_flat_) return memory_flat_->lr();
  return static_cast<const torch::optim::AdamOptions&>(memory_optimizer_->param_groups().at(0).options()).lr();
}

std::string MultiViewLearner::pair_name(int64_t view) const {
  return names_.at(0) + "-" + names_.at(static_cast<size_t>(view));
}

void MultiViewLearner::check_batch(const MultiViewBatch& batch, const char* what) const {
  const auto n = static_cast<size_t>(model_->num_views());
  TORCH_CHECK(batch.frames.size() == n && batch.actions.size() == n, "MultiViewLearner::", what, ": expected ", n,
              " views of frames and actions, got ", batch.frames.size(), " and ", batch.actions.size());
}

MultiViewBatch MultiViewLearner::to_device(const MultiViewBatch& batch) const {
  const auto device = model_->parameters().front().device();
  MultiViewBatch out;
  for (const auto& f : batch.frames) out.frames.push_back(f.to(device));
  for (const auto& a : batch.actions) out.actions.push_back(a.to(device));
  for (const auto& f : batch.joint_view0) out.joint_view0.push_back(f.defined() ? f.to(device) : f);
  for (const auto& f : batch.joint_view) out.joint_view.push_back(f.defined() ? f.to(device) : f);
  return out;
}

LearnerStats MultiViewLearner::elbo_update(const MultiViewBatch& input) {
  check_batch(input, "elbo_update");
  const auto batch = to_device(input);
  model_->train();
  LearnerStats stats;
  torch::Tensor total;
  const auto ref = reference_->encode(flat_posterior_input(batch.frames[0]));
  for (int64_t v = 0; v < model_->num_views(); ++v) {
    const auto e = elbo_loss(*model_, v, batch.frames[v], batch.actions[v], options_.loss);
    stats["L_elbo/" + names_[v]] = e.total.item<double>();
    stats["L_elbo_nll/" + names_[v]] = e.nll.item<double>();
    stats["L_elbo_kl/" + names_[v]] = e.kl.item<double>();
    const auto loss = with_alignment(batch, v, e.total, DiagGaussian(e.mean, e.log_std), ref, stats);
    total = total.defined() ? total + loss : loss;
  }
  const auto norms = step_memory_and_views(total);
  stats["grad_norm/elbo_memory"] = norms[0];
  stats["grad_norm/elbo_views"] = norms[1];
  return stats;
}

torch::Tensor MultiViewLearner::with_alignment(const MultiViewBatch& batch, int64_t view, const torch::Tensor& loss,
                                               const DiagGaussian& posterior, const DiagGaussian& reference,
                                               LearnerStats& stats) const {
  if (view == 0 && !options_.align_view0) return loss;
  const auto h = alignment_term(batch, view, posterior, reference);
  stats["L_H/" + names_[view]] = h.item<double>();
  return loss + options_.alignment_weight * h;
}

std::vector<double> MultiViewLearner::step_memory_and_views(const torch::Tensor& total) {
  const double decayed = (memory_lr() - options_.memory_lr_min) * options_.memory_lr_decay + options_.memory_lr_min;
  if (memory_flat_) {
    const auto norms = gradient_step({FlatAdamPart{memory_flat_.get(), GradientClip{0.0, options_.memory_clip_value}},
                                      FlatAdamPart{view_flat_.get(), GradientClip{options_.view_clip_norm, 0.0}}},
                                     total, group_.get());
    memory_flat_->set_lr(decayed);
    return norms;
  }
  const auto norms = gradient_step(
      {OptimizerPart{memory_optimizer_.get(), memory_parameters_, GradientClip{0.0, options_.memory_clip_value}},
       OptimizerPart{view_optimizer_.get(), view_parameters_, GradientClip{options_.view_clip_norm, 0.0}}},
      total, group_.get());
  set_lr(*memory_optimizer_, decayed);
  return norms;
}

LearnerStats MultiViewLearner::prediction_update(const MultiViewBatch& input) {
  if (options_.objective == MultiViewLearnerOptions::Objective::kElbo) {
    ++prediction_updates_;
    return elbo_update(input);
  }
  check_batch(input, "prediction_update");
  const auto batch = to_device(input);
  model_->train();
  LearnerStats stats;
  torch::Tensor total;
  for (int64_t v = 0; v < model_->num_views(); ++v) {
    const auto loss = prediction_loss(*model_, v, batch.frames[v], batch.actions[v], options_.loss);
    stats["L_p/" + names_[v]] = loss.total.item<double>();
    total = total.defined() ? total + loss.total : loss.total;
  }
  const auto norms = step_memory_and_views(total);
  stats["grad_norm/prediction_memory"] = norms[0];
  stats["grad_norm/prediction_views"] = norms[1];
  ++prediction_updates_;
  return stats;
}

LearnerStats MultiViewLearner::reconstruction_update(const MultiViewBatch& input) {
  if (options_.objective == MultiViewLearnerOptions::Objective::kElbo) {
    ++reconstruction_updates_;
    return elbo_update(input);
  }
  check_batch(input, "reconstruction_update");
  const auto batch = to_device(input);
  model_->train();
  LearnerStats stats;
  torch::Tensor total;
  const auto ref = reference_->encode(flat_posterior_input(batch.frames[0]));
  for (int64_t v = 0; v < model_->num_views(); ++v) {
    const auto r = reconstruction_loss(*model_, v, batch.frames[v], options_.loss);
    stats["L_r/" + names_[v]] = r.total.item<double>();
    stats["L_r_kl/" + names_[v]] = r.kl.item<double>();
    const auto loss = with_alignment(batch, v, r.total, DiagGaussian(r.mean, r.log_std), ref, stats);
    total = total.defined() ? total + loss : loss;
  }
  stats["grad_norm/reconstruction_views"] =
      gradient_step(*view_optimizer_, total, view_parameters_, GradientClip{options_.view_clip_norm, 0.0},
                    group_.get());
  ++reconstruction_updates_;
  return stats;
}

torch::Tensor MultiViewLearner::alignment_term(const MultiViewBatch& batch, int64_t view,
                                              const DiagGaussian& posterior, const DiagGaussian& reference) const {
  const bool joint = view > 0 && batch.has_joint(view);
  const torch::Tensor& frames = joint ? batch.joint_view[static_cast<size_t>(view)] : batch.frames[view];
  const int64_t groups = options_.loss.alignment_means == MultiViewLossOptions::AlignmentMeans::kTimeStep
                             ? frames.size(1)  // L + 1 frames per sequence
                             : 1;
  if (!joint) return alignment_loss(posterior, reference, options_.loss.alignment_alpha, options_.loss.alignment_beta,
                                    groups);
  TORCH_CHECK(batch.joint_view0.size() > static_cast<size_t>(view) &&
                  batch.joint_view0[static_cast<size_t>(view)].defined() &&
                  batch.joint_view0[static_cast<size_t>(view)].sizes().slice(0, 2) == frames.sizes().slice(0, 2),
              "MultiViewLearner: the joint windows of view ", view, " need view-0 windows of the same [B, L+1]");
  const auto ref = reference_->encode(flat_posterior_input(batch.joint_view0[static_cast<size_t>(view)]));
  const auto q = model_->encode(view, flat_posterior_input(frames));
  return alignment_loss(q, ref, options_.loss.alignment_alpha, options_.loss.alignment_beta, groups);
}

void MultiViewLearner::refresh_reference() { reference_->refresh(*model_->view_module(0)); }

void MultiViewLearner::set_data_parallel(std::shared_ptr<DataParallelGroup> group) {
  group_ = std::move(group);
  if (!group_) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> params = model_->parameters();
  std::vector<torch::Tensor> flat;
  for (const auto& p : params) flat.push_back(p.detach().reshape({-1}));
  torch::Tensor buffer = torch::cat(flat);
  group_->broadcast(buffer, 0, "the multi-view model's initial parameters");
  int64_t off = 0;
  for (auto& p : params) {
    p.copy_(buffer.narrow(0, off, p.numel()).view(p.sizes()));
    off += p.numel();
  }
  refresh_reference();
}

LearnerStats MultiViewLearner::iteration(const MultiViewSource& source) {
  const int64_t p = options_.prediction_minibatches, r = options_.reconstruction_minibatches;
  std::vector<MultiViewBatch> batches;
  LearnerStats pred, rec;
  for (int64_t i = 0; i < p; ++i) {
    batches.push_back(source(options_.batch, options_.length));
    accumulate(pred, prediction_update(batches.back()));
  }
  // Spread over the iteration's minibatches (all of them when R = P).
  for (int64_t i = 0; i < r; ++i) accumulate(rec, reconstruction_update(batches[static_cast<size_t>(i * p / r)]));
  refresh_reference();
  ++iterations_;
  LearnerStats stats = scaled(pred, p > 0 ? 1.0 / static_cast<double>(p) : 0.0);
  for (const auto& [k, v] : scaled(rec, r > 0 ? 1.0 / static_cast<double>(r) : 0.0)) stats[k] = v;
  stats["lr/memory"] = memory_lr();
  return stats;
}

LearnerStats MultiViewLearner::validate(const MultiViewBatch& input) const {
  check_batch(input, "validate");
  const auto batch = to_device(input);
  torch::NoGradGuard no_grad;
  model_.ptr()->eval();  // ptr(): the holder is const here, the module is not
  LearnerStats stats;
  for (int64_t v = 0; v < model_->num_views(); ++v) {
    stats["val/L_r/" + names_[v]] = reconstruction_loss(*model_, v, batch.frames[v], options_.loss).total.item<double>();
    stats["val/L_p/" + names_[v]] =
        prediction_loss(*model_, v, batch.frames[v], batch.actions[v], options_.loss).total.item<double>();
    if (v == 0) continue;
    stats["L_t/" + pair_name(v)] =
        transformation_loss(*model_, v, batch.frames[0], batch.frames[v]).item<double>();
    stats["L_pt/" + pair_name(v)] =
        predicted_transformation_loss(*model_, v, batch.frames[0], batch.actions[0], batch.frames[v]).item<double>();
  }
  model_.ptr()->train();
  return stats;
}

void MultiViewLearner::save(CheckpointWriter& ckpt, const std::string& prefix) const {
  ckpt.add_module(prefix + ".model", *model_);
  if (memory_flat_) {
    memory_flat_->save(ckpt, prefix + ".memory_flat_adam");
    view_flat_->save(ckpt, prefix + ".view_flat_adam");
  } else {
    ckpt.add_optimizer(prefix + ".memory_adam", *memory_optimizer_);
    ckpt.add_optimizer(prefix + ".view_adam", *view_optimizer_);
  }
  ckpt.add_json(prefix + ".memory_lr", memory_lr());
  ckpt.add_counter(prefix + ".iterations", iterations_);
  ckpt.add_counter(prefix + ".prediction_updates", prediction_updates_);
  ckpt.add_counter(prefix + ".reconstruction_updates", reconstruction_updates_);
  ckpt.add_module(prefix + ".reference", reference_->module());
}

void MultiViewLearner::load(CheckpointReader& ckpt, const std::string& prefix) {
  ckpt.load_module(prefix + ".model", *model_);
  const double lr = ckpt.json_value(prefix + ".memory_lr").get<double>();
  if (memory_flat_ && ckpt.has_tensor(prefix + ".memory_flat_adam.exp_avg")) {
    memory_flat_->load(ckpt, prefix + ".memory_flat_adam");  // re-points the loaded parameters
    view_flat_->load(ckpt, prefix + ".view_flat_adam");
  } else {
    ckpt.load_optimizer(prefix + ".memory_adam", *memory_optimizer_);
    ckpt.load_optimizer(prefix + ".view_adam", *view_optimizer_);
    if (memory_flat_) {
      // Written by torch's Adams (before the flat ones): their moments move over.
      memory_flat_->rebind();
      view_flat_->rebind();
      memory_flat_->load_torch_adam_state(*memory_optimizer_);
      view_flat_->load_torch_adam_state(*view_optimizer_);
    }
  }
  if (memory_flat_) memory_flat_->set_lr(lr);
  else set_lr(*memory_optimizer_, lr);
  iterations_ = ckpt.counter(prefix + ".iterations");
  prediction_updates_ = ckpt.counter(prefix + ".prediction_updates");
  reconstruction_updates_ = ckpt.counter(prefix + ".reconstruction_updates");
  // Re-copying view 0 here instead made resumed MV-PT runs drift: its
  // correspondence steps train view 0 after the iteration's refresh.
  if (ckpt.has("arch." + prefix + ".reference")) {
    ckpt.load_module(prefix + ".reference", reference_->module());
    for (auto& p : reference_->module().parameters()) p.set_requires_grad(false);
  } else {
    refresh_reference();  // checkpoints written before the reference was saved
  }
}

}  // namespace mvrl
