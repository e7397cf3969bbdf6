#include "envs/view.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "core/registry.h"
#include "envs/views/pong_views.h"

namespace mvrl {

namespace {

void require_box(const Space& s, const std::string& view) {
  if (s.is_discrete()) throw std::invalid_argument(view + " view needs a Box observation, got " + s.describe());
}

}  // namespace

Space NormalizeView::bind(const Space& input, const EnvSpec& env) {
  require_box(input, "normalize");
  const size_t n = static_cast<size_t>(input.flat_size());
  if (o_.mode == Mode::kFixed) {
    const bool pooled = o_.stats == Stats::kPooled, random = o_.stats == Stats::kRandom;
    const Vec& mean = pooled ? env.obs_mean : random ? env.obs_random_mean : env.obs_policy_mean;
    const Vec& std = pooled ? env.obs_std : random ? env.obs_random_std : env.obs_policy_std;
    if (!pooled && (mean.empty() || std.empty()) && (o_.mean.empty() || o_.std.empty()))
      throw std::invalid_argument(std::string("normalize view: env ") + env.id + " has no measured " +
                                  (random ? "random" : "policy") + " statistics (give mean and std)");
    if (o_.mean.empty()) o_.mean = mean.empty() ? Vec(n, 0.0f) : mean;
    if (o_.std.empty()) o_.std = std.empty() ? Vec(n, 1.0f) : std;
    if (o_.mean.size() != n || o_.std.size() != n)
      throw std::invalid_argument("normalize view: mean and std need " + std::to_string(n) +
                                  " values for " + input.describe() + ", got " +
                                  std::to_string(o_.mean.size()) + " and " + std::to_string(o_.std.size()));
    for (float s : o_.std)
      if (!(s > 0)) throw std::invalid_argument("normalize view: every std must be > 0");
  } else {
    count_mean_.assign(n, 0.0);
    m2_.assign(n, 0.0);
  }
  const float c = o_.clip > 0 ? static_cast<float>(o_.clip) : kInf;
  return Space::box(input.shape, -c, c);
}

void NormalizeView::observe_into(const Vec& x, Rng&, Vec& y) {
  y.resize(x.size());
  const float c = o_.clip > 0 ? static_cast<float>(o_.clip) : kInf;
  if (o_.mode == Mode::kFixed) {
    for (size_t i = 0; i < x.size(); ++i) y[i] = std::clamp((x[i] - o_.mean[i]) / o_.std[i], -c, c);
    return;
  }
  count_ += 1;
  for (size_t i = 0; i < x.size(); ++i) {
    const double d = x[i] - count_mean_[i];
    count_mean_[i] += d / count_;
    m2_[i] += d * (x[i] - count_mean_[i]);
    const double var = count_ > 1 ? m2_[i] / (count_ - 1) : 1.0;
    y[i] = std::clamp(static_cast<float>((x[i] - count_mean_[i]) / std::sqrt(var + 1e-8)), -c, c);
  }
}

nlohmann::json NormalizeView::save_state() const {
  return {{"count", count_}, {"mean", count_mean_}, {"m2", m2_}};
}

void NormalizeView::load_state(const nlohmann::json& s) {
  if (s.is_null()) return;
  count_ = s.at("count").get<double>();
  count_mean_ = s.at("mean").get<std::vector<double>>();
  m2_ = s.at("m2").get<std::vector<double>>();
}

Space PadView::bind(const Space& input, const EnvSpec&) {
  require_box(input, "pad");
  if (input.shape.size() != 1) throw std::invalid_argument("pad view needs a 1-D Box, got " + input.describe());
  Vec lo = input.low, hi = input.high;
  lo.insert(lo.end(), static_cast<size_t>(dims_), value_);
  hi.insert(hi.end(), static_cast<size_t>(dims_), value_);
  return Space::box({input.shape[0] + dims_}, lo, hi);
}

void PadView::observe_into(const Vec& x, Rng&, Vec& y) {
  y.assign(x.begin(), x.end());
  y.insert(y.end(), static_cast<size_t>(dims_), value_);
}

Space GaussianNoiseView::bind(const Space& input, const EnvSpec&) {
  require_box(input, "gaussian_noise");
  return Space::box(input.shape, -kInf, kInf);
}

void GaussianNoiseView::observe_into(const Vec& x, Rng& rng, Vec& y) {
  y.resize(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = x[i] + static_cast<float>(std_ * rng.normal());
}

ComposeView::ComposeView(std::vector<std::unique_ptr<View>> parts, std::string type)
    : parts_(std::move(parts)), type_(std::move(type)) {
  if (parts_.empty()) throw std::invalid_argument("compose view needs at least one part");
}

Space ComposeView::bind(const Space& input, const EnvSpec& env) {
  Space s = input;
  for (auto& p : parts_) s = p->bind(s, env);
  return s;
}

void ComposeView::observe_into(const Vec& input, Rng& rng, Vec& out) {
  between_.resize(parts_.size() - 1);
  const Vec* x = &input;
  for (size_t k = 0; k + 1 < parts_.size(); ++k) {
    parts_[k]->observe_into(*x, rng, between_[k]);
    x = &between_[k];
  }
  parts_.back()->observe_into(*x, rng, out);
}

std::unique_ptr<View> ComposeView::clone() const {
  std::vector<std::unique_ptr<View>> c;
  for (const auto& p : parts_) c.push_back(p->clone());
  return std::make_unique<ComposeView>(std::move(c), type_);
}

nlohmann::json ComposeView::save_state() const {
  nlohmann::json parts = nlohmann::json::array();
  for (const auto& p : parts_) parts.push_back(p->save_state());
  return parts;
}

void ComposeView::load_state(const nlohmann::json& s) {
  for (size_t i = 0; i < parts_.size() && i < s.size(); ++i) parts_[i]->load_state(s[i]);
}

std::unique_ptr<View> make_paper_noisy_view(NormalizeView::Options norm, int64_t dummy_dims,
                                            float dummy_value, double noise_std) {
  std::vector<std::unique_ptr<View>> parts;
  parts.push_back(std::make_unique<NormalizeView>(std::move(norm)));
  if (dummy_dims > 0) parts.push_back(std::make_unique<PadView>(dummy_dims, dummy_value));
  if (noise_std > 0) parts.push_back(std::make_unique<GaussianNoiseView>(noise_std));
  return std::make_unique<ComposeView>(std::move(parts), "paper_noisy");
}

namespace {

NormalizeView::Options read_normalize(ConfigReader& c) {
  NormalizeView::Options o;
  o.mode = c.choice("mode", NormalizeView::Mode::kFixed,
                    {{"fixed", NormalizeView::Mode::kFixed}, {"running", NormalizeView::Mode::kRunning}});
  o.stats = c.choice("stats", NormalizeView::Stats::kPooled,
                     {{"pooled", NormalizeView::Stats::kPooled},
                      {"random", NormalizeView::Stats::kRandom},
                      {"policy", NormalizeView::Stats::kPolicy}});
  auto to_vec = [](const std::vector<double>& v) { return Vec(v.begin(), v.end()); };
  o.mean = to_vec(c.numbers("mean", {}));
  o.std = to_vec(c.numbers("std", {}, Range::positive()));
  o.clip = c.number("clip", 10.0, Range::at_least(0));
  return o;
}

std::map<std::string, ViewFactory> builtin_views() {
  std::map<std::string, ViewFactory> r = {
      {"identity", [](ConfigReader&) { return std::make_unique<IdentityView>(); }},
      {"normalize", [](ConfigReader& c) { return std::make_unique<NormalizeView>(read_normalize(c)); }},
      {"pad",
       [](ConfigReader& c) {
         const int64_t dims = c.integer("dims", 2, Range::at_least(0));
         return std::make_unique<PadView>(dims, static_cast<float>(c.number("value", 0.0)));
       }},
      {"gaussian_noise",
       [](ConfigReader& c) { return std::make_unique<GaussianNoiseView>(c.number("std", 0.1, Range::at_least(0))); }},
      {"compose",
       [](ConfigReader& c) {
         std::vector<std::unique_ptr<View>> parts;
         for (auto& p : c.objects("views")) parts.push_back(make_view(p));
         return std::make_unique<ComposeView>(std::move(parts));
       }},
      {"paper_noisy",
       [](ConfigReader& c) {
         auto norm_cfg = c.object_or_empty("normalize");
         auto norm = read_normalize(norm_cfg);
         norm_cfg.finish();
         const int64_t dims = c.integer("dummy_dims", 2, Range::at_least(0));
         const double value = c.number("dummy_value", 0.0);
         const double noise = c.number("noise_std", 0.1, Range::at_least(0));
         return make_paper_noisy_view(norm, dims, static_cast<float>(value), noise);
       }},
  };
  add_image_view_factories(r);  // image_* transforms and the paper's pong_* views
  return r;
}

Registry<ViewFactory>& registry() {
  static Registry<ViewFactory> r(builtin_views());
  return r;
}

}  // namespace

void register_view(const std::string& type, ViewFactory factory) { registry().add(type, std::move(factory)); }

std::vector<std::string> view_types() { return registry().names(); }

std::unique_ptr<View> make_view(ConfigReader& c) {
  const std::string type = c.string("type", std::string("identity"), view_types());
  auto v = registry().get(type, "view type")(c);
  c.finish();
  return v;
}

}  // namespace mvrl
