#include "algorithms/multi_view_model/pong_model.h"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "algorithms/gradient_step.h"
#include "core/distributed.h"
#include "core/op_profile.h"
#include "algorithms/multi_view_model/analysis.h"
#include "algorithms/multi_view_model/learner.h"
#include "algorithms/multi_view_model/world_models.h"
#include "models/conv_vae.h"
#include "models/mdn_rnn.h"
#include "core/device.h"
#include "core/runtime.h"
#include "core/plot.h"
#include "core/progress.h"
#include "core/resume.h"
#include "core/run_dir.h"
#include "core/run_loop.h"
#include "core/scalars.h"
#include "core/signals.h"
#include "core/worker_pool.h"
#include "envs/pong/collect.h"
#include "envs/pong/sequence_loader.h"
#include "envs/views/pong_views.h"

namespace mvrl {

namespace {

namespace fs = std::filesystem;

struct DataConfig {
  std::string file;
  json collect;  // a collector config (envs/pong/collect.h), used when the file is missing
};

struct EvalConfig {
  int64_t every = 10;  // iterations
  int64_t batch = 16, length = 10;
  int64_t pictures = 8, rollout = 10;
};

struct Config {
  std::string name;
  uint64_t seed = 0;
  int threads = 1;
  std::string device = "cpu";
  DataConfig train, validation;
  std::vector<std::string> partners;
  bool corresponding = true;
  int64_t iterations = 0;
  int64_t latent_dim = 32, memory_hidden = 32;
  bool center_inputs = true;  // each ConvVAE's encoder sees frame - the view's mean pixel
  bool fused_memory = true;   // MultiViewModelOptions::fused_memory
  MultiViewLearnerOptions learner;
  EvalConfig eval;
  int64_t checkpoint_every = 0;
  double checkpoint_minutes = 10;  // also whenever this much time has passed since the last (0: off)
  double logvar_threshold = -1.0;
  WorldModelsOptions world_models;
  bool world_models_enabled = false;
  int64_t benchmark_minibatches = 0;  // > 0: time minibatches instead of training
  bool benchmark_profile = false;     // op-by-op tables of the timed minibatches (slower: shares, not speeds)
  json resolved;
};

DataConfig read_data(ConfigReader c) {
  DataConfig d;
  d.file = c.string("file");
  if (c.has("collect")) {
    auto sub = c.object("collect");
    pong::read_collect_config(sub);  // validates now (and finishes the section)
    d.collect = sub.resolved();
  }
  c.finish();
  return d;
}

Config read_config(const json& config) {
  ConfigReader c(config);
  Config x;
  x.name = read_run_name(c);
  x.seed = static_cast<uint64_t>(c.integer("seed", 0, Range::at_least(0)));
  x.threads = static_cast<int>(c.integer("threads", 1, Range::closed(1, 256)));
  x.device = c.string("device", std::string("cpu"));
  x.train = read_data(c.object("data"));
  x.validation = read_data(c.object("validation_data"));
  std::vector<std::string> choices(pong::paper_view_names().begin() + 1, pong::paper_view_names().end());
  x.partners = c.strings("partners", choices, choices);
  if (x.partners.empty()) c.fail("partners", "expected at least one partner view of Γo");
  x.corresponding = c.boolean("corresponding", true);
  x.iterations = c.integer("iterations", Range::at_least(0));
  auto model = c.object_or_empty("model");
  x.latent_dim = model.integer("latent_dim", 32, Range::closed(1, 4096));
  x.memory_hidden = model.integer("memory_hidden", 32, Range::closed(1, 65536));
  x.center_inputs = model.boolean("center_inputs", true);
  x.fused_memory = model.boolean("fused_memory", x.fused_memory);
  model.finish();
  auto learner = c.object_or_empty("learner");
  x.learner = read_learner_options(learner);
  learner.finish();
  auto ev = c.object_or_empty("eval");
  x.eval.every = ev.integer("every", 10, Range::at_least(1));
  x.eval.batch = ev.integer("batch", 16, Range::closed(1, 4096));
  x.eval.length = ev.integer("length", 10, Range::closed(1, 4096));
  x.eval.pictures = ev.integer("pictures", 8, Range::closed(1, 64));
  x.eval.rollout = ev.integer("rollout", 10, Range::closed(1, 4096));
  ev.finish();
  if (x.eval.pictures > x.eval.batch) c.fail("eval.pictures", "expected at most eval.batch pictures");
  if (x.eval.rollout > x.eval.length) c.fail("eval.rollout", "expected at most eval.length steps");
  x.checkpoint_every = c.integer("checkpoint_every", 0, Range::at_least(0));
  x.checkpoint_minutes = c.number("checkpoint_minutes", 10.0, Range::at_least(0));
  x.logvar_threshold = c.number("logvar_threshold", -1.0);
  auto wm = c.object_or_empty("world_models");
  x.world_models_enabled = wm.boolean("enabled", false);
  x.world_models = read_world_models_options(wm);
  wm.finish();
  auto bench = c.object_or_empty("benchmark");
  x.benchmark_minibatches = bench.integer("minibatches", 0, Range::at_least(0));
  x.benchmark_profile = bench.boolean("profile", false);
  bench.finish();
  c.finish();
  x.resolved = c.resolved();
  return x;
}

std::shared_ptr<const pong::DatasetReader> open_dataset(const DataConfig& d) {
  if (!fs::exists(d.file)) {
    if (d.collect.is_null())
      throw std::invalid_argument(d.file + ": no such dataset, and no \"collect\" section to make it");
    ConfigReader c(d.collect, "collect");
    const auto cc = pong::read_collect_config(c);
    const auto parent = fs::path(d.file).parent_path();
    if (!parent.empty()) make_dirs(parent.string());
    std::fprintf(stderr, "collecting %lld episodes into %s\n", static_cast<long long>(cc.episodes), d.file.c_str());
    pong::collect_dataset(cc, d.file);
  }
  return std::make_shared<const pong::DatasetReader>(d.file);
}

MultiViewBatch to_batch(const pong::SequenceBatch& b) {
  MultiViewBatch out;
  out.frames = b.frames;
  out.actions = b.actions;
  return out;
}

std::vector<double> dims(int64_t k) {
  std::vector<double> x;
  for (int64_t i = 0; i < k; ++i) x.push_back(static_cast<double>(i));
  return x;
}

std::string dim_tag(const std::string& prefix, int64_t k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "d%02lld", static_cast<long long>(k));
  return prefix + buf;
}

// Each view's mean pixel over 64 fixed training windows of the learner's
// length, as its encoder's input offset (its own random stream: the training
// draws are the same with or without it).
void center_inputs(MultiViewModel& model, const pong::SequenceLoader& loader, const Config& x) {
  Rng rng(derive_seed(x.seed, RngStream::kPongCenterInputs));
  const auto sample = loader.sample(64, static_cast<int>(x.learner.length), rng);
  for (int64_t v = 0; v < model->num_views(); ++v) {
    auto* vae = dynamic_cast<ConvVAEImpl*>(model->view_module(v).get());
    if (!vae) continue;
    const auto& f = sample.frames[static_cast<size_t>(v)];  // [B, L+1, C, 64, 64]
    vae->set_input_offset(f.transpose(0, 2).reshape({f.size(2), -1}).mean(1).to(vae->input_offset.device()));
  }
}

// The pair's model; with `center_inputs`, each encoder's input offset set
// from the training data.
MultiViewModel make_model(const Config& x, int64_t views, int64_t num_actions, const pong::SequenceLoader& loader) {
  MultiViewModel m(MultiViewModelOptions(std::vector<ViewSpec>(static_cast<size_t>(views), ViewSpec::image_view(1)),
                                         num_actions, /*discrete=*/true)
                       .latent_dim(x.latent_dim)
                       .memory_hidden(x.memory_hidden)
                       .fused_memory(x.fused_memory));
  m->to(runtime_device());
  if (x.center_inputs) center_inputs(m, loader, x);
  return m;
}

// Paper symbols for pictures and plots.
std::string symbol(const std::string& view) {
  static const std::map<std::string, std::string> s{{"original", "Go"},  {"transposed", "Gt"}, {"hswapped", "Gh"},
                                                    {"inverse", "Gc"},   {"mirror", "Gm"}};
  return s.count(view) ? s.at(view) : view;
}

// ---- One pair ----

struct PairResult {
  json summary;
  bool stopped = false;
};

json key_element_summary(const torch::Tensor& lv0, const torch::Tensor& lv1, double threshold) {
  const auto k0 = low_variance_dims(lv0, threshold), k1 = low_variance_dims(lv1, threshold);
  return {{"threshold", threshold},
          {"view0", k0},
          {"view1", k1},
          {"both", intersect(k0, k1)},
          {"jaccard", jaccard(k0, k1)},
          {"logvar_view0", to_doubles(lv0)},
          {"logvar_view1", to_doubles(lv1)}};
}

void pair_pictures(const Config& x, MultiViewModel& model, const std::vector<std::string>& views,
                   const MultiViewBatch& val, const RunDir& run) {
  torch::NoGradGuard no_grad;
  model->eval();
  const auto dev = model->parameters().front().device();
  const int64_t n = x.eval.pictures, t_mid = x.eval.length / 2;
  // One frame from each of the first n validation sequences.
  const auto real0 = val.frames[0].narrow(0, 0, n).select(1, t_mid).to(dev);
  const auto real1 = val.frames[1].narrow(0, 0, n).select(1, t_mid).to(dev);
  const std::string a = symbol(views[0]), b = symbol(views[1]);
  write_frame_grid(run.sub("images/reconstructions.png"),
                   {real0, model->transfer(0, 0, real0), model->transfer(0, 1, real0), real1,
                    model->transfer(1, 1, real1), model->transfer(1, 0, real1)},
                   {"real " + a, a + " -> " + a, a + " -> " + b + " (cross)", "real " + b, b + " -> " + b,
                    b + " -> " + a + " (cross)"},
                   2, "pair " + a + "-" + b + ": real, same-view and cross-view reconstructions");
  // Open-loop rollouts from Γo's first latent, rendered in both views.
  const int64_t steps = x.eval.rollout;
  for (int64_t s = 0; s < 2; ++s) {
    const auto f0 = val.frames[0].select(0, s).to(dev), f1 = val.frames[1].select(0, s).to(dev);
    const auto acts = val.actions[0].select(0, s).narrow(0, 0, steps).unsqueeze(0).to(dev);
    MemoryState state;
    const auto z = model->predict(model->encode(0, f0.narrow(0, 0, 1)).mean, acts, state).squeeze(0);
    write_frame_grid(run.sub("images/rollout_" + std::to_string(s) + ".png"),
                     {f0.narrow(0, 1, steps), model->reconstruct(0, z), f1.narrow(0, 1, steps), model->reconstruct(1, z)},
                     {"real " + a, "predicted " + a, "real " + b, "predicted " + b + " (from " + a + ")"}, 2,
                     "pair " + a + "-" + b + ": open-loop prediction from " + a + "'s first latent, steps 1.." +
                         std::to_string(steps));
  }
  model->train();
}

json pair_analysis(const Config& x, MultiViewModel& model, const std::vector<std::string>& views,
                   const MultiViewBatch& val, const RunDir& run) {
  const auto dev = model->parameters().front().device();
  const auto o0 = flatten_sequences(val.frames[0]).to(dev), o1 = flatten_sequences(val.frames[1]).to(dev);
  model->eval();
  const auto lv0 = mean_log_variance(model->view_model(0), o0), lv1 = mean_log_variance(model->view_model(1), o1);
  const auto gap = mean_abs_mean_gap(model->view_model(0), o0, model->view_model(1), o1);
  torch::Tensor z;
  {
    torch::NoGradGuard no_grad;
    z = model->encode(0, o0).mean;
  }
  const auto mass = decoder_weight_mass(*model->view_module(0));
  // 2K decoder passes per latent: 64 latents are plenty for a mean.
  const auto sens = decoder_sensitivity(model->view_model(0), z.narrow(0, 0, std::min<int64_t>(64, z.size(0))));
  model->train();
  const int64_t k = x.latent_dim;
  const std::string a = symbol(views[0]), b = symbol(views[1]);
  json out = key_element_summary(lv0, lv1, x.logvar_threshold);
  out["mu_gap"] = to_doubles(gap);
  out["decoder_weight_mass"] = to_doubles(mass);
  out["decoder_sensitivity"] = to_doubles(sens);

  // Figure 4b: |mu_o - mu_t| per dimension over training, from the log.
  std::map<std::string, std::map<int64_t, double>> gap_history;
  for (const auto& r : read_scalars(run.scalars_file()))
    if (r.tag.rfind("mu_gap/", 0) == 0) gap_history[r.tag][r.step] = r.value;
  SeriesPanel history{"|mu_" + a + " - mu_" + b + "| per dimension over training (key elements of " + a + " and of " +
                          b + ", rest averaged)",
                      "iteration", "mean |mu difference|", false, {}, {}, {}};
  std::vector<int64_t> shown = out["both"].get<std::vector<int64_t>>();
  if (shown.size() > 8) shown.resize(8);
  if (!gap_history.empty()) {
    for (const auto& [step, v] : gap_history.begin()->second) history.x.push_back(static_cast<double>(step));
    for (int64_t d : shown) {
      history.names.push_back("dim " + std::to_string(d));
      std::vector<double> y;
      for (const auto& [step, v] : gap_history[dim_tag("mu_gap/", d)]) y.push_back(v);
      history.y.push_back(y);
    }
    std::vector<double> rest(history.x.size(), 0.0);
    int64_t n_rest = 0;
    for (int64_t d = 0; d < k; ++d) {
      if (std::find(shown.begin(), shown.end(), d) != shown.end()) continue;
      size_t i = 0;
      for (const auto& [step, v] : gap_history[dim_tag("mu_gap/", d)])
        if (i < rest.size()) rest[i++] += v;
      ++n_rest;
    }
    for (auto& v : rest) v /= static_cast<double>(std::max<int64_t>(1, n_rest));
    history.names.push_back("mean of the other " + std::to_string(n_rest));
    history.y.push_back(rest);
  }
  std::vector<SeriesPanel> fig4{
      {"mean log-variance of q(s|o) per dimension (threshold " + std::to_string(x.logvar_threshold) + ")", "latent dim",
       "log-variance", true, dims(k), {a, b}, {to_doubles(lv0), to_doubles(lv1)}},
      {"final |mu_" + a + " - mu_" + b + "| per dimension", "latent dim", "mean |mu difference|", true, dims(k),
       {"|mu_" + a + " - mu_" + b + "|"}, {to_doubles(gap)}}};
  if (!history.x.empty()) fig4.push_back(history);
  plot_panels(fig4, run.sub("plots/figure4.png"), "pair " + a + "-" + b + ": key elements");
  plot_panels({{"sum |first-layer decoder weights| per latent dim (" + a + ")", "latent dim", "sum |w|", true, dims(k),
                {a}, {to_doubles(mass)}},
               {"mean |d frame / d z_k| (" + a + ", central differences at posterior means)", "latent dim",
                "mean |d x / d z_k|", true, dims(k), {a}, {to_doubles(sens)}}},
              run.sub("plots/figure6.png"), "pair " + a + "-" + b + ": decoder analysis of " + a, 2);
  return out;
}

// One view pair's model, trained one iteration at a time and validated on
// held-out sequences every eval.every iterations (and before the first).
class PairJob : public RunJob {
 public:
  // `world` data-parallel ranks each draw 1/world of every minibatch; only
  // the one that `evaluates` (rank 0) validates, the others keep its turns.
  PairJob(const Config& x, std::unique_ptr<MultiViewLearner> learner, pong::SequenceLoader& loader,
          const MultiViewBatch& val, std::vector<std::string> views, uint64_t data_seed, int world = 1,
          bool evaluates = true)
      : x_(x), learner_(std::move(learner)), loader_(loader), val_(val), views_(std::move(views)),
        pair_(learner_->pair_name(1)), data_rng_(data_seed), world_(world), evaluates_(evaluates) {}

  MultiViewLearner& learner() { return *learner_; }
  const json& last_validation() const { return last_val_; }

  int64_t progress() const override { return learner_->iterations(); }
  bool finished() const override { return learner_->iterations() >= x_.iterations; }
  void advance(ScalarWriter& log) override {
    const MultiViewSource source = [&](int64_t b, int64_t l) {
      return to_batch(loader_.sample(static_cast<int>(b / world_), static_cast<int>(l), data_rng_));
    };
    const auto stats = learner_->iteration(source);
    const int64_t it = learner_->iterations();
    for (const auto& [k, v] : stats) log.write(it, k, v);
    log.write(it, "pair/L_p", stats.at("L_p/" + views_[0]) + stats.at("L_p/" + views_[1]));
    log.write(it, "pair/L_r", stats.at("L_r/" + views_[0]) + stats.at("L_r/" + views_[1]));
    last_rec_ = stats.at("L_r/" + views_[1]);
    last_pred_ = stats.at("L_p/" + views_[1]);
  }
  bool evaluation_due() const override {
    const int64_t it = learner_->iterations();
    return it > last_eval_ && (it % x_.eval.every == 0 || it == x_.iterations);
  }
  bool evaluate(ScalarWriter& log, const RunClock& clock) override;
  std::string progress_note() const override {
    char extra[160];
    std::snprintf(extra, sizeof extra, "L_r %.1f L_p %.2f L_t %.1f", last_rec_, last_pred_,
                  last_val_.value("L_t/" + pair_, 0.0));
    return extra;
  }
  void save(CheckpointWriter& ck) override {
    learner_->save(ck);
    ck.add_string("data_rng", data_rng_.state());
    ck.add_counter("last_eval_iteration", last_eval_);
    ck.add_json("last_validation", last_val_);
  }
  void load(CheckpointReader& ck) override {
    learner_->load(ck);
    data_rng_.set_state(ck.string("data_rng"));
    // Older checkpoints were written after the evaluation due at their iteration, if any.
    last_eval_ = ck.has("counter.last_eval_iteration") ? ck.counter("last_eval_iteration") : learner_->iterations();
    if (ck.has("json.last_validation")) last_val_ = ck.json_value("last_validation");
  }

 private:
  const Config& x_;
  std::unique_ptr<MultiViewLearner> learner_;
  pong::SequenceLoader& loader_;
  const MultiViewBatch& val_;
  std::vector<std::string> views_;
  std::string pair_;
  Rng data_rng_;
  int world_ = 1;
  bool evaluates_ = true;
  int64_t last_eval_ = -1;
  json last_val_ = json::object();
  double last_rec_ = 0, last_pred_ = 0;
};

bool PairJob::evaluate(ScalarWriter& log, const RunClock&) {
  const int64_t it = learner_->iterations();
  if (!evaluates_) {  // a data-parallel rank > 0: rank 0 validates the one model
    last_eval_ = it;
    return true;
  }
  const auto stats = learner_->validate(val_);
  for (const auto& [k, v] : stats) log.write(it, k, v);
  log.write(it, "pair/L_t", stats.at("L_t/" + pair_));
  log.write(it, "pair/L_pt", stats.at("L_pt/" + pair_));
  const auto dev = learner_->model()->parameters().front().device();
  const auto o0 = flatten_sequences(val_.frames[0]).to(dev), o1 = flatten_sequences(val_.frames[1]).to(dev);
  auto& m = learner_->model();
  m->eval();
  const auto gap = to_doubles(mean_abs_mean_gap(m->view_model(0), o0, m->view_model(1), o1));
  const auto lv0 = to_doubles(mean_log_variance(m->view_model(0), o0));
  const auto lv1 = to_doubles(mean_log_variance(m->view_model(1), o1));
  m->train();
  for (int64_t d = 0; d < x_.latent_dim; ++d) {
    log.write(it, dim_tag("mu_gap/", d), gap[static_cast<size_t>(d)]);
    log.write(it, dim_tag("logvar/" + views_[0] + "/", d), lv0[static_cast<size_t>(d)]);
    log.write(it, dim_tag("logvar/" + views_[1] + "/", d), lv1[static_cast<size_t>(d)]);
  }
  last_val_ = stats;
  last_eval_ = it;
  return true;
}

PairResult run_pair(const Config& x, const std::string& partner, std::shared_ptr<const pong::DatasetReader> train,
                    std::shared_ptr<const pong::DatasetReader> validation, const std::string& dir, bool resume) {
  const std::vector<std::string> views{"original", partner};
  json run_config = x.resolved;
  run_config.erase("partners");
  run_config["partner"] = partner;
  run_config["label"] = symbol(views[0]) + "-" + symbol(partner);
  pong::SequenceLoader loader(train, views, x.corresponding);
  pong::SequenceLoader val_loader(validation, views, /*corresponding=*/true);
  const uint64_t stream = static_cast<uint64_t>(
      std::find(pong::paper_view_names().begin(), pong::paper_view_names().end(), partner) -
      pong::paper_view_names().begin());
  Rng val_rng(derive_seed(x.seed, RngStream::kPongValidation));  // the same held-out sequences for every pair
  const MultiViewBatch val = to_batch(val_loader.sample(static_cast<int>(x.eval.batch), static_cast<int>(x.eval.length), val_rng));

  RunLoopOptions options;
  options.dir = dir;
  options.resume = resume;
  options.kind = "pong_model";
  options.config = run_config;
  options.label = x.name + " " + symbol(views[0]) + "-" + symbol(partner);
  options.total = x.iterations;
  options.unit = "iterations";
  options.checkpoint_every = x.checkpoint_every;
  options.checkpoint_minutes = x.checkpoint_minutes;
  // Data-parallel: every rank trains the one model on its share of each
  // minibatch, drawn with its own generator; rank 0 validates and writes.
  options.group = data_parallel_group();
  const int world = options.group ? options.group->world_size() : 1, rank = options.group ? options.group->rank() : 0;
  PairJob* job = nullptr;
  RunLoop loop(options, [&]() -> std::unique_ptr<RunJob> {
    torch::manual_seed(rank_seed(derive_seed(x.seed, RngStream::kPongPairModel, stream), rank));
    auto learner = std::make_unique<MultiViewLearner>(make_model(x, 2, train->num_actions(), loader), x.learner, views);
    learner->set_data_parallel(options.group);  // rank 0's initial model on every rank
    auto built = std::make_unique<PairJob>(x, std::move(learner), loader, val, views,
                                           rank_seed(derive_seed(x.seed, RngStream::kPongPairData, stream), rank), world,
                                           /*evaluates=*/rank == 0);
    job = built.get();
    return built;
  });
  const RunLoopResult result = loop.run();
  if (result.status == RunLoopResult::Status::kFailed)
    throw NonFiniteLoss(dir + ": " + result.error + " (last checkpoint: " +
                        (result.last_checkpoint.empty() ? "none" : result.last_checkpoint) + ")");
  PairResult out;
  out.stopped = result.status == RunLoopResult::Status::kStopped;
  if (out.stopped || rank > 0) return out;  // rank 0 writes the pair's pictures and summary
  const RunDir& run = loop.run_dir();
  MultiViewLearner& learner = job->learner();
  pair_pictures(x, learner.model(), views, val, run);
  out.summary = {{"pair", learner.pair_name(1)},
                 {"iterations", learner.iterations()},
                 {"wall_time_s", loop.clock().seconds()},
                 {"final_validation", job->last_validation()},
                 {"analysis", pair_analysis(x, learner.model(), views, val, run)}};
  write_json_atomic(run.summary_file(), out.summary);
  return out;
}

// ---- Benchmark: the cost of the authors' minibatches ----

int64_t conv_vae_macs(torch::nn::Module& vae, bool decoder) {
  int64_t macs = 0, size = decoder ? 1 : 64;
  for (const auto& item : vae.named_modules("", false)) {
    const bool in_decoder = item.key().rfind("decoder", 0) == 0;
    if (in_decoder != decoder) continue;
    if (auto* c = item.value()->as<torch::nn::Conv2d>()) {
      const auto& o = c->options;
      const int64_t k = (*o.kernel_size())[0], s = (*o.stride())[0];
      size = (size - k) / s + 1;
      macs += size * size * o.out_channels() * o.in_channels() * k * k;
    } else if (auto* t = item.value()->as<torch::nn::ConvTranspose2d>()) {
      const auto& o = t->options;
      const int64_t k = (*o.kernel_size())[0], s = (*o.stride())[0];
      macs += size * size * o.out_channels() * o.in_channels() * k * k;
      size = (size - 1) * s + k;
    } else if (auto* l = item.value()->as<torch::nn::Linear>()) {
      macs += l->options.in_features() * l->options.out_features();
    }
  }
  return macs;
}

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

// The machine's float matrix-product rate now, under the benchmark's own
// thread settings: the yardstick for the model's GFLOP/s, since this shared
// machine's speed changes by more than 1.5x between hours.
double sgemm_gflop_per_s(int64_t n) {
  torch::NoGradGuard no_grad;
  const torch::Tensor a = torch::randn({n, n}), b = torch::randn({n, n});
  torch::Tensor c = torch::mm(a, b);  // warm-up: the pool's threads, the pages
  double best = 0;
  for (int rep = 0; rep < 5; ++rep) {
    const auto t = std::chrono::steady_clock::now();
    for (int k = 0; k < 4; ++k) torch::mm_out(c, a, b);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    best = std::max(best, 4 * 2.0 * static_cast<double>(n * n * n) / s / 1e9);
  }
  return best;
}

// Data-parallel (data_parallel_group() set): each rank steps on its shard of
// every minibatch (learner.batch / world sequences of its own) and the times
// are the slowest rank's; rank 0 writes benchmark.json.
int run_benchmark(const Config& x, std::shared_ptr<const pong::DatasetReader> train, const RunDir& top) {
  const std::string partner = x.partners.front();
  pong::SequenceLoader loader(train, {"original", partner}, x.corresponding);
  const auto group = data_parallel_group();
  const int world = group ? group->world_size() : 1, rank = group ? group->rank() : 0;
  if (x.learner.batch % world != 0)
    throw ConfigError("learner.batch: " + std::to_string(x.learner.batch) + " does not split over WORLD_SIZE=" +
                      std::to_string(world) + " data-parallel ranks");
  const int64_t shard = x.learner.batch / world;
  Rng rng(derive_seed(x.seed, RngStream::kPongBenchmark, static_cast<uint64_t>(rank)));
  torch::manual_seed(x.seed);
  MultiViewModel model = make_model(x, 2, train->num_actions(), loader);
  MultiViewLearner learner(model, x.learner, {"original", partner});
  learner.set_data_parallel(group);
  auto& vae = *learner.model()->view_module(0);
  const double enc = 2.0 * static_cast<double>(conv_vae_macs(vae, false));
  const double dec = 2.0 * static_cast<double>(conv_vae_macs(vae, true));
  const double frames = static_cast<double>(x.learner.batch * (x.learner.length + 1));
  const double targets = static_cast<double>(x.learner.batch * x.learner.length);
  const bool pixel = x.learner.loss.prediction_form == PredictionLossForm::kPixel;
  // Forward + backward ~ 3x forward; per view. Prediction: encode all frames,
  // (pixel form) decode the L predicted latents. Reconstruction: encode and
  // decode all frames, plus the reference encoder's forward pass on view 0.
  const double pred_flop = 2 * 3 * (frames * enc + (pixel ? targets * dec : 0.0));
  const double rec_flop = 2 * 3 * frames * (enc + dec) + frames * enc;
  std::vector<double> pred_s, rec_s;
  const double rss_before = peak_rss_mib();
  // The yardstick is a CPU matrix product, measured by rank 0 alone (every
  // rank at once would measure a contended machine); none on a GPU.
  const bool yardstick = rank == 0 && x.device == "cpu";
  if (group) group->barrier("the sgemm yardstick");
  const double sgemm_before = yardstick ? sgemm_gflop_per_s(1024) : 0.0;
  OpProfiler pred_profile, rec_profile;
  const bool profile = x.benchmark_profile && rank == 0;
  for (int64_t i = 0; i < x.benchmark_minibatches + 1; ++i) {  // the first of each is a warm-up
    const auto batch = to_batch(loader.sample(static_cast<int>(shard), static_cast<int>(x.learner.length), rng));
    if (group) group->barrier("the benchmark's start");
    const bool profiled = profile && i > 0;
    auto t = std::chrono::steady_clock::now();
    if (profiled) pred_profile.start();
    learner.prediction_update(batch);
    if (profiled) pred_profile.stop();
    if (group) group->barrier("the prediction step's end");
    const double p = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    t = std::chrono::steady_clock::now();
    if (profiled) rec_profile.start();
    learner.reconstruction_update(batch);
    if (profiled) rec_profile.stop();
    if (group) group->barrier("the reconstruction step's end");
    const double r = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    if (i > 0) {
      pred_s.push_back(p);
      rec_s.push_back(r);
    }
    std::fprintf(stderr, "minibatch %lld: prediction %.3f s, reconstruction %.3f s%s\n", static_cast<long long>(i), p,
                 r, i == 0 ? " (warm-up)" : "");
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double e : v) s += e;
    return s / static_cast<double>(v.size());
  };
  const double p = mean(pred_s), r = mean(rec_s);
  // Again after the minibatches: the two brackets show whether the machine's speed moved meanwhile.
  if (group) group->barrier("the sgemm yardstick after the minibatches");
  const double sgemm_after = yardstick ? sgemm_gflop_per_s(1024) : 0.0;
  const double sgemm = 0.5 * (sgemm_before + sgemm_after);
  json result = {{"pair", "original-" + partner},
                       {"cpu", cpu_description()},
                       {"threads", x.threads},
                       {"device", x.device},
                       {"data_parallel_ranks", world},
                       // What a data-parallel step all-reduces (float32 gradients; docs/scaling.md).
                       {"parameters", [&] {
                          int64_t n = 0;
                          for (const auto& q : learner.model()->parameters()) n += q.numel();
                          return n;
                        }()},
                       {"batch", x.learner.batch},
                       {"frames_per_sequence", x.learner.length + 1},
                       {"prediction_loss", pixel ? "pixel" : "latent"},
                       {"encoder_forward_gflop_per_frame", enc / 1e9},
                       {"decoder_forward_gflop_per_frame", dec / 1e9},
                       {"prediction_minibatch_gflop", pred_flop / 1e9},
                       {"reconstruction_minibatch_gflop", rec_flop / 1e9},
                       {"prediction_minibatch_s", p},
                       {"reconstruction_minibatch_s", r},
                       {"prediction_gflop_per_s", pred_flop / 1e9 / p},
                       {"reconstruction_gflop_per_s", rec_flop / 1e9 / r},
                       {"iteration_s_estimate", x.learner.prediction_minibatches * p + x.learner.reconstruction_minibatches * r},
                       {"peak_rss_mib", peak_rss_mib()},
                       {"peak_rss_mib_before_training", rss_before},
                       {"minibatches_timed", pred_s.size()}};
  if (rank > 0) return 0;
  if (profile) {
    result["profiled"] = true;  // the times above include the profiler's own cost
    result["prediction_profile"] = top.sub("profile_prediction.csv");
    result["reconstruction_profile"] = top.sub("profile_reconstruction.csv");
    pred_profile.write_csv(top.sub("profile_prediction.csv"));
    rec_profile.write_csv(top.sub("profile_reconstruction.csv"));
    for (const auto* k : {&pred_profile, &rec_profile}) {
      const auto rows = k->table();
      std::fprintf(stderr, "%s minibatches, the ops with the most self time (of %.0f ms in LibTorch):\n",
                   k == &pred_profile ? "prediction" : "reconstruction", k->self_ms());
      for (size_t j = 0; j < rows.size() && j < 12; ++j)
        std::fprintf(stderr, "  %5.1f%%  %8.1f ms  %5lld x  %s %s\n", 100.0 * rows[j].self_ms / k->self_ms(),
                     rows[j].self_ms, static_cast<long long>(rows[j].calls), rows[j].name.c_str(),
                     rows[j].shapes.substr(0, 80).c_str());
    }
  }
  if (yardstick) {
    result["sgemm_1024_gflop_per_s_before"] = sgemm_before;
    result["sgemm_1024_gflop_per_s_after"] = sgemm_after;
    result["prediction_share_of_sgemm"] = pred_flop / 1e9 / p / sgemm;
    result["reconstruction_share_of_sgemm"] = rec_flop / 1e9 / r / sgemm;
  }
  write_json_atomic(top.sub("benchmark.json"), result);
  std::printf("%s\n", result.dump(2).c_str());
  return 0;
}

// The number of actions of a dataset, from the file or, before it is
// collected, from its collector's env (for --check, which collects nothing).
int dataset_actions(const DataConfig& d) {
  if (fs::exists(d.file)) {
    const pong::DatasetReader r(d.file);
    if (r.num_episodes() == 0) throw std::invalid_argument(d.file + ": no complete episode in the dataset");
    return r.num_actions();
  }
  if (d.collect.is_null()) throw std::invalid_argument(d.file + ": no such dataset, and no \"collect\" section to make it");
  ConfigReader c(d.collect, "collect");
  return static_cast<int>(make_multi_view_env(pong::read_collect_config(c).env)->action_space().n);
}

// --check: every pair's model and learner (and the baseline's models) built
// from the config, nothing collected, trained or written.
void check_config(const Config& x) {
  const int actions = dataset_actions(x.train);
  dataset_actions(x.validation);
  for (const auto& partner : x.partners) {
    MultiViewModel m(MultiViewModelOptions({ViewSpec::image_view(1), ViewSpec::image_view(1)}, actions, true)
                         .latent_dim(x.latent_dim)
                         .memory_hidden(x.memory_hidden));
    MultiViewLearner learner(m, x.learner, {"original", partner});
  }
  if (x.world_models_enabled)
    MdnRnn(MdnRnnOptions(x.latent_dim, actions).hidden(x.world_models.rnn_hidden).mixtures(x.world_models.mixtures));
}

// The runs of the experiment, by directory name: one per view pair
// ("original-<partner>"), then "world_models" when enabled.
std::vector<std::string> run_names(const Config& x) {
  std::vector<std::string> out;
  for (const auto& partner : x.partners) out.push_back("original-" + partner);
  if (x.world_models_enabled) out.push_back("world_models");
  return out;
}

// --jobs: every run without a summary.json as a child process of this
// executable (--resume ROOT --worker NAME), at most `jobs` at a time; the
// caller then aggregates from the runs' summary.json files as a resumed run
// does. Returns an exit code.
int run_in_parallel(const Config& x, const std::string& root, int jobs) {
  std::vector<WorkerTask> tasks;
  const std::string exe = self_executable();
  for (const auto& name : run_names(x)) {
    const std::string dir = root + "/" + name;
    if (fs::exists(dir + "/summary.json")) continue;
    fs::create_directories(dir);
    tasks.push_back({name, {exe, "--resume", root, "--worker", name}, dir + "/worker.log"});
  }
  return run_experiment_jobs(tasks, jobs, x.threads, root);
}

}  // namespace

int run_pong_model(const ExperimentArgs& args) {
  json config = load_experiment_config(args);
  Config x = read_config(config);
  init_runtime(x.threads, x.device);
  if (args.check) {
    check_config(x);
    std::printf("%s: ok (%zu pair(s), %lld iterations each)\n", x.name.c_str(), x.partners.size(),
                static_cast<long long>(x.iterations));
    return 0;
  }
  std::string root = !args.resume.empty() ? args.resume : (!args.out.empty() ? args.out : "runs/" + x.name);
  // Data-parallel: the pairs' training and the benchmark; rank r > 0 opens
  // a run directory of its own beside rank 0's, RUN_DIR.rank_<r>, for its
  // shard of the state (its data generator).
  const DistributedOptions dist = distributed_options_from_env();
  if (dist.world_size > 1) {
    if (args.jobs > 1) throw std::invalid_argument("--jobs and WORLD_SIZE: use one or the other");
    if (x.learner.batch % dist.world_size != 0)
      throw ConfigError("learner.batch: " + std::to_string(x.learner.batch) + " does not split over WORLD_SIZE=" +
                        std::to_string(dist.world_size) + " data-parallel ranks");
    set_data_parallel_group(DataParallelGroup::connect(dist));
    if (dist.rank > 0) root += ".rank_" + std::to_string(dist.rank);
  }
  const auto group = data_parallel_group();
  const int rank = group ? group->rank() : 0;
  const std::vector<std::string> names = run_names(x);
  if (!args.worker.empty() && std::find(names.begin(), names.end(), args.worker) == names.end())
    throw std::invalid_argument("--worker " + args.worker + ": not a run of this config (one of its view pairs " +
                                "original-<partner>, or world_models)");
  // A --jobs worker: the parent holds the lock, wrote config.json and collected the datasets.
  std::unique_ptr<RunDirLock> lock;
  if (args.worker.empty()) lock = open_run_dir(root, !args.resume.empty(), args.overwrite);
  install_stop_handler();
  if (!args.worker.empty()) stop_with_parent();
  RunDir top(root);
  if (args.worker.empty()) write_json_atomic(top.config_file(), x.resolved);
  // Rank 0 collects a missing dataset first; the others then open it (on a
  // filesystem of their own they collect the same one: the collection is seeded).
  if (group && rank > 0) group->barrier("rank 0's datasets");
  auto train = open_dataset(x.train);
  auto validation = x.benchmark_minibatches > 0 ? nullptr : open_dataset(x.validation);
  if (group && rank == 0) group->barrier("rank 0's datasets");
  if (x.benchmark_minibatches > 0) return run_benchmark(x, train, top);
  if (args.jobs > 1 && args.worker.empty()) {
    const int rc = run_in_parallel(x, root, args.jobs);
    if (rc != 0) return rc;
  }
  // Done before: by an earlier session (--resume) or by --jobs workers just now.
  // Data-parallel: rank 0's directories say (the other ranks' hold no summaries).
  auto done = [&](const std::string& dir) {
    const bool here = args.worker.empty() && (!args.resume.empty() || args.jobs > 1) && fs::exists(dir + "/summary.json");
    return group ? group->from_main(here ? 1.0 : 0.0, "which pairs are done") > 0 : here;
  };
  std::fprintf(stderr, "%s: %zu pair(s), %lld iterations each (%lld + %lld minibatches of %lld x %lld), writing %s\n",
               x.name.c_str(), x.partners.size(), static_cast<long long>(x.iterations),
               static_cast<long long>(x.learner.prediction_minibatches),
               static_cast<long long>(x.learner.reconstruction_minibatches), static_cast<long long>(x.learner.batch),
               static_cast<long long>(x.learner.length + 1), root.c_str());

  json summary = {{"name", x.name}, {"pairs", json::object()}};
  std::vector<std::string> pair_dirs;
  for (const auto& partner : x.partners) {
    const std::string dir = root + "/original-" + partner;
    if (!args.worker.empty() && args.worker != "original-" + partner) continue;
    pair_dirs.push_back(dir);
    json s;
    if (done(dir)) {
      if (rank > 0) continue;
      s = load_json_file(dir + "/summary.json");
    } else {
      const PairResult r = run_pair(x, partner, train, validation, dir, !args.resume.empty());
      if (r.stopped) {
        std::fprintf(stderr, "stopped; continue with: --resume %s\n",
                     rank > 0 ? args.resume.empty() ? "RUN_DIR (rank 0's)" : args.resume.c_str() : root.c_str());
        return 130;
      }
      if (rank > 0) continue;
      s = r.summary;
    }
    summary["pairs"][s["pair"].get<std::string>()] = s;
  }
  // Rank r > 0 is done: rank 0 draws the figures, runs the World Models baseline (not data-parallel) and sums up.
  if (rank > 0) return 0;
  if (!args.worker.empty() && args.worker != "world_models") return 0;  // the pair's own summary is written
  if (args.worker.empty()) {  // the experiment's pictures, from every pair
    // Every pair's reconstruction grid in one picture.
    std::vector<cv::Mat> grids;
    for (const auto& d : pair_dirs) {
      cv::Mat m = cv::imread(d + "/images/reconstructions.png", cv::IMREAD_GRAYSCALE);
      if (!m.empty() && (grids.empty() || m.cols == grids.front().cols)) grids.push_back(m);
    }
    if (!grids.empty()) {
      cv::Mat all;
      cv::vconcat(grids, all);
      cv::imwrite(top.plots_dir() + "/reconstructions_all_pairs.png", all);
    }
    PlotOptions opt;
    opt.tag_prefixes = {"pair/"};
    opt.xlabel = "iteration";
    opt.output = top.plots_dir() + "/figure3.png";
    opt.title = x.name + ": pairwise models Go-{Gt,Gh,Gc,Gm} (L_p, L_r per minibatch; L_t, L_pt on held-out data)";
    const std::string fig3 = plot_runs(pair_dirs, opt);
    if (!fig3.empty()) summary["figure3"] = fig3;
  }

  if (x.world_models_enabled) {
    const std::string dir = root + "/world_models";
    if (done(dir)) {
      summary["world_models"] = load_json_file(dir + "/summary.json");
    } else {
      const WorldModelsContext context{train, validation, x.eval.batch, x.eval.length, x.seed, x.latent_dim,
                                       x.logvar_threshold};
      WorldModelsResult wm = run_world_models(x.world_models, context, dir, !args.resume.empty());
      if (wm.stopped) {
        std::fprintf(stderr, "stopped; continue with: --resume %s\n", root.c_str());
        return 130;
      }
      summary["world_models"] = wm.summary;
    }
  }
  if (!args.worker.empty()) return 0;
  write_json_atomic(top.summary_file(), summary);
  std::printf("%s\n", summary.dump(2).c_str());
  return 0;
}

}  // namespace mvrl
