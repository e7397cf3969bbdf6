#include "algorithms/multi_view_model/world_models.h"

#include <cstdio>

#include "algorithms/gradient_step.h"
#include "algorithms/multi_view_model/analysis.h"
#include "algorithms/multi_view_model/losses.h"
#include "core/checkpoint.h"
#include "core/device.h"
#include "core/plot.h"
#include "core/run_dir.h"
#include "core/run_loop.h"
#include "core/scalars.h"
#include "envs/pong/sequence_loader.h"
#include "envs/views/pong_views.h"
#include "models/mdn_rnn.h"

namespace mvrl {

WorldModelsOptions read_world_models_options(ConfigReader& c) {
  WorldModelsOptions o;
  o.views = c.strings("views", o.views, pong::paper_view_names());
  if (o.views.size() < 2) c.fail("views", "the baseline pools at least two views");
  o.vae_updates = c.integer("vae_updates", o.vae_updates, Range::at_least(0));
  o.vae_batch = c.integer("vae_batch", o.vae_batch, Range::closed(1, 4096));
  o.vae_length = c.integer("vae_length", o.vae_length, Range::closed(1, 4096));
  o.vae_lr = c.number("vae_lr", o.vae_lr, Range::positive());
  o.free_bits_per_dim = c.number("free_bits_per_dim", o.free_bits_per_dim, Range::at_least(0));
  o.rnn_updates = c.integer("rnn_updates", o.rnn_updates, Range::at_least(0));
  o.rnn_batch = c.integer("rnn_batch", o.rnn_batch, Range::closed(1, 4096));
  o.rnn_length = c.integer("rnn_length", o.rnn_length, Range::closed(1, 4096));
  o.rnn_hidden = c.integer("rnn_hidden", o.rnn_hidden, Range::closed(1, 65536));
  o.mixtures = c.integer("mixtures", o.mixtures, Range::closed(1, 64));
  o.rnn_lr = c.number("rnn_lr", o.rnn_lr, Range::positive());
  o.checkpoint_every = c.integer("checkpoint_every", o.checkpoint_every, Range::at_least(0));
  o.checkpoint_minutes = c.number("checkpoint_minutes", o.checkpoint_minutes, Range::at_least(0));
  return o;
}

namespace {

template <class Module>
Module on_device(Module m, const torch::Device& device) {
  m->to(device);
  return m;
}

// The VAE's updates, then the MDN-RNN's, one per iteration.
class WorldModelsJob : public RunJob {
 public:
  WorldModelsJob(const WorldModelsOptions& o, pong::SequenceLoader& loader, int64_t latent_dim, int64_t actions,
                 uint64_t seed)
      : o_(o), loader_(loader), latent_dim_(latent_dim), dev_(runtime_device()),
        // A one-view multi-view model is exactly one conv VAE (its memory
        // unused), so the VAE's loss is the multi-view model's L_r.
        vae_(on_device(MultiViewModel(MultiViewModelOptions({ViewSpec::image_view(1)}, actions, true).latent_dim(latent_dim)),
                       dev_)),
        vae_params_(vae_->views->parameters()),
        vae_adam_(vae_params_, torch::optim::AdamOptions(o.vae_lr)),
        rnn_(on_device(MdnRnn(MdnRnnOptions(latent_dim, actions).hidden(o.rnn_hidden).mixtures(o.mixtures)), dev_)),
        rnn_opt_(rnn_->parameters(), torch::optim::RMSpropOptions(o.rnn_lr)),
        rng_(derive_seed(seed, RngStream::kWorldModelsData)) {
    loss_options_.free_bits_per_dim = o.free_bits_per_dim;
  }

  MultiViewModel& vae() { return vae_; }
  int64_t vae_updates() const { return vae_done_; }
  int64_t rnn_updates() const { return rnn_done_; }

  int64_t progress() const override { return vae_done_ + rnn_done_; }
  bool finished() const override { return vae_done_ >= o_.vae_updates && rnn_done_ >= o_.rnn_updates; }
  void advance(ScalarWriter& log) override {
    if (vae_done_ < o_.vae_updates) {
      vae_update(log);
    } else {
      rnn_update(log);
    }
  }
  std::string progress_note() const override { return note_; }
  void save(CheckpointWriter& ck) override {
    ck.add_module("vae", *vae_);
    ck.add_module("rnn", *rnn_);
    ck.add_optimizer("vae_adam", vae_adam_);
    ck.add_optimizer("rnn_rmsprop", rnn_opt_);
    ck.add_counter("vae_updates", vae_done_);
    ck.add_counter("rnn_updates", rnn_done_);
    ck.add_string("data_rng", rng_.state());
  }
  void load(CheckpointReader& ck) override {
    ck.load_module("vae", *vae_);
    ck.load_module("rnn", *rnn_);
    ck.load_optimizer("vae_adam", vae_adam_);
    ck.load_optimizer("rnn_rmsprop", rnn_opt_);
    vae_done_ = ck.counter("vae_updates");
    rnn_done_ = ck.counter("rnn_updates");
    rng_.set_state(ck.string("data_rng"));
  }

 private:
  void vae_update(ScalarWriter& log) {
    const auto b = loader_.sample(static_cast<int>(o_.vae_batch), static_cast<int>(o_.vae_length), rng_);
    std::vector<torch::Tensor> pooled;
    for (const auto& f : b.frames) pooled.push_back(flatten_sequences(f));
    const auto r = reconstruction_loss(*vae_, 0, torch::cat(pooled, 0).to(dev_), loss_options_);
    gradient_step(vae_adam_, r.total, vae_params_, GradientClip{});
    ++vae_done_;
    log.write(vae_done_, "wm/L_r", r.total.item<double>());
    log.write(vae_done_, "wm/L_r_kl", r.kl.item<double>());
    note_ = "L_r " + std::to_string(r.total.item<double>());
  }
  void rnn_update(ScalarWriter& log) {
    const auto b = loader_.sample(static_cast<int>(o_.rnn_batch), static_cast<int>(o_.rnn_length), rng_);
    std::vector<torch::Tensor> zs, actions;
    {
      torch::NoGradGuard no_grad;
      for (size_t v = 0; v < b.frames.size(); ++v) {
        const auto& f = b.frames[v];
        zs.push_back(reparameterise(vae_->encode(0, flatten_sequences(f).to(dev_))).view({f.size(0), f.size(1), latent_dim_}));
        actions.push_back(b.actions[v].to(dev_));
      }
    }
    const auto z = torch::cat(zs, 0), a = torch::cat(actions, 0);
    const int64_t len = z.size(1) - 1;
    const auto nll = MdnRnnImpl::nll(rnn_->forward(z.narrow(1, 0, len), a), z.narrow(1, 1, len));
    gradient_step(rnn_opt_, nll, rnn_->parameters(), GradientClip{1.0, 0.0});
    ++rnn_done_;
    log.write(vae_done_ + rnn_done_, "wm/mdn_nll", nll.item<double>());
    note_ = "MDN NLL " + std::to_string(nll.item<double>());
  }

  const WorldModelsOptions& o_;
  pong::SequenceLoader& loader_;
  int64_t latent_dim_;
  torch::Device dev_;
  MultiViewModel vae_;
  std::vector<torch::Tensor> vae_params_;
  torch::optim::Adam vae_adam_;
  MdnRnn rnn_;
  torch::optim::RMSprop rnn_opt_;
  Rng rng_;
  MultiViewLossOptions loss_options_;
  int64_t vae_done_ = 0, rnn_done_ = 0;
  std::string note_;
};

}  // namespace

WorldModelsResult run_world_models(const WorldModelsOptions& o, const WorldModelsContext& context,
                                   const std::string& dir, bool resume) {
  const auto& train = context.train;
  const auto& validation = context.validation;
  const int64_t eval_batch = context.eval_batch, eval_length = context.eval_length, latent_dim = context.latent_dim;
  const uint64_t seed = context.seed;
  const double logvar_threshold = context.logvar_threshold;
  const auto dev = runtime_device();
  // Non-corresponding sampling: pooling needs no pairs, and it is what a
  // World Models agent fed several views would see.
  pong::SequenceLoader loader(train, o.views, /*corresponding=*/false);
  pong::SequenceLoader val_loader(validation, o.views, /*corresponding=*/true);
  Rng val_rng(derive_seed(seed, RngStream::kPongValidation));
  const auto val = val_loader.sample(static_cast<int>(eval_batch), static_cast<int>(eval_length), val_rng);

  RunLoopOptions options;
  options.dir = dir;
  options.resume = resume;
  options.kind = "world_models";
  options.label = "world models baseline";
  options.total = o.vae_updates + o.rnn_updates;
  options.unit = "updates";
  options.checkpoint_every = o.checkpoint_every;
  options.checkpoint_minutes = o.checkpoint_minutes;
  WorldModelsJob* job = nullptr;
  RunLoop loop(options, [&]() -> std::unique_ptr<RunJob> {
    torch::manual_seed(derive_seed(seed, RngStream::kWorldModelsTorch));
    auto built = std::make_unique<WorldModelsJob>(o, loader, latent_dim, train->num_actions(), seed);
    job = built.get();
    return built;
  });
  const RunLoopResult result = loop.run();
  if (result.status == RunLoopResult::Status::kFailed) throw NonFiniteLoss(dir + ": " + result.error);
  WorldModelsResult out;
  out.stopped = result.status == RunLoopResult::Status::kStopped;
  if (out.stopped) return out;
  const RunDir& run = loop.run_dir();
  MultiViewModel& vae = job->vae();
  vae->eval();
  json per_view = json::object();
  std::vector<torch::Tensor> lvs;
  SeriesPanel panel{"World Models (one VAE, pooled views): mean log-variance of q(s|o) per dimension", "latent dim",
                    "log-variance", true, {}, {}, {}};
  for (int64_t d = 0; d < latent_dim; ++d) panel.x.push_back(static_cast<double>(d));
  for (size_t v = 0; v < o.views.size(); ++v) {
    lvs.push_back(mean_log_variance(vae->view_model(0), flatten_sequences(val.frames[v]).to(dev)));
    per_view[o.views[v]] = {{"logvar", to_doubles(lvs.back())},
                            {"key", low_variance_dims(lvs.back(), logvar_threshold)}};
    panel.names.push_back(o.views[v]);
    panel.y.push_back(to_doubles(lvs.back()));
  }
  const auto k0 = low_variance_dims(lvs[0], logvar_threshold), k1 = low_variance_dims(lvs[1], logvar_threshold);
  {
    // Cross-view "transfer" does not exist here (one decoder); reconstructions show what the VAE learnt.
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> rows;
    std::vector<std::string> labels;
    for (size_t v = 0; v < 2; ++v) {
      const auto f = val.frames[v].narrow(0, 0, std::min<int64_t>(8, eval_batch)).select(1, eval_length / 2).to(dev);
      rows.push_back(f);
      rows.push_back(vae->transfer(0, 0, f));
      labels.push_back("real " + o.views[v]);
      labels.push_back("WM VAE recon");
    }
    write_frame_grid(run.sub("images/reconstructions.png"), rows, labels, 2,
                     "World Models baseline: one VAE for pooled views");
  }
  plot_panels({panel}, run.sub("plots/figure4c.png"), "", 1);
  out.summary = {{"views", o.views},
                 {"vae_updates", job->vae_updates()},
                 {"rnn_updates", job->rnn_updates()},
                 {"wall_time_s", loop.clock().seconds()},
                 {"threshold", logvar_threshold},
                 {"per_view", per_view},
                 {"both", intersect(k0, k1)},
                 {"jaccard", jaccard(k0, k1)}};
  write_json_atomic(run.summary_file(), out.summary);
  return out;
}

}  // namespace mvrl
