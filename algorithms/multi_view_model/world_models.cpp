#include "algorithms/multi_view_model/world_models.h"

#include <chrono>
#include <cstdio>

#include "algorithms/gradient_step.h"
#include "algorithms/multi_view_model/analysis.h"
#include "algorithms/multi_view_model/losses.h"
#include "core/checkpoint.h"
#include "core/device.h"
#include "core/plot.h"
#include "core/progress.h"
#include "core/resume.h"
#include "core/run_dir.h"
#include "core/scalars.h"
#include "core/signals.h"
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

WorldModelsResult run_world_models(const WorldModelsOptions& o, std::shared_ptr<const pong::DatasetReader> train,
                                   std::shared_ptr<const pong::DatasetReader> validation, int64_t eval_batch,
                                   int64_t eval_length, uint64_t seed, int64_t latent_dim, double logvar_threshold,
                                   const std::string& dir, bool resume) {
  RunDir run(dir);
  const auto dev = runtime_device();
  // Non-corresponding sampling: pooling needs no pairs, and it is what a
  // World Models agent fed several views would see.
  pong::SequenceLoader loader(train, o.views, /*corresponding=*/false);
  pong::SequenceLoader val_loader(validation, o.views, /*corresponding=*/true);
  torch::manual_seed(derive_seed(seed, RngStream::kWorldModelsTorch));
  Rng rng(derive_seed(seed, RngStream::kWorldModelsData)), val_rng(derive_seed(seed, RngStream::kPongValidation));
  const auto val = val_loader.sample(static_cast<int>(eval_batch), static_cast<int>(eval_length), val_rng);

  // A one-view multi-view model is exactly one conv VAE (its memory unused),
  // so the VAE's loss is the multi-view model's L_r.
  MultiViewModel vae(MultiViewModelOptions({ViewSpec::image_view(1)}, train->num_actions(), true).latent_dim(latent_dim));
  vae->to(dev);
  auto vae_params = vae->views->parameters();
  torch::optim::Adam vae_adam(vae_params, torch::optim::AdamOptions(o.vae_lr));
  MdnRnn rnn(MdnRnnOptions(latent_dim, train->num_actions()).hidden(o.rnn_hidden).mixtures(o.mixtures));
  rnn->to(dev);
  torch::optim::RMSprop rnn_opt(rnn->parameters(), torch::optim::RMSpropOptions(o.rnn_lr));
  MultiViewLossOptions loss_options;
  loss_options.free_bits_per_dim = o.free_bits_per_dim;

  int64_t vae_done = 0, rnn_done = 0;
  // Every piece of state a load sets is set by each attempt, so a failed
  // newest checkpoint leaves nothing behind for the older one.
  std::unique_ptr<CheckpointReader> loaded;
  const std::string latest = !resume ? "" : resume_from_newest(run.checkpoints_dir(), [&](const std::string& file, int) {
    auto ck = std::make_unique<CheckpointReader>(file, "world_models");
    ck->load_module("vae", *vae);
    ck->load_module("rnn", *rnn);
    ck->load_optimizer("vae_adam", vae_adam);
    ck->load_optimizer("rnn_rmsprop", rnn_opt);
    vae_done = ck->counter("vae_updates");
    rnn_done = ck->counter("rnn_updates");
    rng.set_state(ck->string("data_rng"));
    ck->restore_torch_rng();
    loaded = std::move(ck);
  });
  if (loaded) {
    restore_scalars_position(*loaded, run.scalars_file(), vae_done + rnn_done);
    loaded.reset();
  }
  ScalarWriter log(run.scalars_file(), /*append=*/!latest.empty());
  auto checkpoint = [&] {
    CheckpointWriter ck("world_models");
    ck.add_module("vae", *vae);
    ck.add_module("rnn", *rnn);
    ck.add_optimizer("vae_adam", vae_adam);
    ck.add_optimizer("rnn_rmsprop", rnn_opt);
    ck.add_counter("vae_updates", vae_done);
    ck.add_counter("rnn_updates", rnn_done);
    ck.add_string("data_rng", rng.state());
    ck.add_torch_rng();
    add_scalars_position(ck, log);
    ck.save(run.checkpoints_dir() + "/ckpt_" + std::to_string(vae_done + rnn_done) + ".pt");
    keep_last_checkpoints(run.checkpoints_dir(), 2);
  };
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t total = o.vae_updates + o.rnn_updates;
  Progress progress("world models baseline", total, "updates");
  CheckpointSchedule schedule(o.checkpoint_every, o.checkpoint_minutes, vae_done + rnn_done);
  WorldModelsResult out;
  auto maybe_checkpoint = [&] {
    if (vae_done + rnn_done < total && schedule.due(vae_done + rnn_done)) {
      checkpoint();
      schedule.written(vae_done + rnn_done);
    }
  };
  while (vae_done < o.vae_updates) {
    if (stop_requested()) {
      out.stopped = true;
      break;
    }
    const auto b = loader.sample(static_cast<int>(o.vae_batch), static_cast<int>(o.vae_length), rng);
    std::vector<torch::Tensor> pooled;
    for (const auto& f : b.frames) pooled.push_back(flatten_sequences(f));
    const auto r = reconstruction_loss(*vae, 0, torch::cat(pooled, 0).to(dev), loss_options);
    gradient_step(vae_adam, r.total, vae_params, GradientClip{});
    ++vae_done;
    log.write(vae_done, "wm/L_r", r.total.item<double>());
    log.write(vae_done, "wm/L_r_kl", r.kl.item<double>());
    progress.update(vae_done, "L_r " + std::to_string(r.total.item<double>()));
    maybe_checkpoint();
  }
  while (!out.stopped && rnn_done < o.rnn_updates) {
    if (stop_requested()) {
      out.stopped = true;
      break;
    }
    const auto b = loader.sample(static_cast<int>(o.rnn_batch), static_cast<int>(o.rnn_length), rng);
    std::vector<torch::Tensor> zs, actions;
    {
      torch::NoGradGuard no_grad;
      for (size_t v = 0; v < b.frames.size(); ++v) {
        const auto& f = b.frames[v];
        zs.push_back(reparameterise(vae->encode(0, flatten_sequences(f).to(dev))).view({f.size(0), f.size(1), latent_dim}));
        actions.push_back(b.actions[v].to(dev));
      }
    }
    const auto z = torch::cat(zs, 0), a = torch::cat(actions, 0);
    const int64_t len = z.size(1) - 1;
    const auto nll = MdnRnnImpl::nll(rnn->forward(z.narrow(1, 0, len), a), z.narrow(1, 1, len));
    gradient_step(rnn_opt, nll, rnn->parameters(), GradientClip{1.0, 0.0});
    ++rnn_done;
    log.write(vae_done + rnn_done, "wm/mdn_nll", nll.item<double>());
    progress.update(vae_done + rnn_done, "MDN NLL " + std::to_string(nll.item<double>()));
    maybe_checkpoint();
  }
  checkpoint();
  progress.finish(out.stopped ? "stopped" : "done");
  if (out.stopped) return out;

  vae->eval();
  json per_view = json::object();
  std::vector<torch::Tensor> lvs;
  SeriesPanel panel{"World Models (one VAE, pooled views): mean log-variance of q(s|o) per dimension", "latent dim",
                    "log-variance", true};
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
                 {"vae_updates", vae_done},
                 {"rnn_updates", rnn_done},
                 {"wall_time_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
                 {"threshold", logvar_threshold},
                 {"per_view", per_view},
                 {"both", intersect(k0, k1)},
                 {"jaccard", jaccard(k0, k1)}};
  write_json_atomic(run.summary_file(), out.summary);
  return out;
}

}  // namespace mvrl
