#include "envs/multi_view_env.h"

#include <algorithm>
#include <stdexcept>

namespace mvrl {

MultiViewEnv::MultiViewEnv(std::unique_ptr<Env> env, std::vector<std::unique_ptr<View>> views,
                           std::vector<std::string> view_names, ViewSchedule schedule)
    : env_(std::move(env)), views_(std::move(views)), names_(std::move(view_names)) {
  if (!env_) throw std::invalid_argument("MultiViewEnv: no env");
  if (views_.empty()) views_.push_back(std::make_unique<IdentityView>());
  if (names_.empty())
    for (size_t j = 0; j < views_.size(); ++j) names_.push_back("view" + std::to_string(j));
  if (names_.size() != views_.size())
    throw std::invalid_argument("MultiViewEnv: " + std::to_string(views_.size()) + " views but " +
                                std::to_string(names_.size()) + " names");
  for (auto& v : views_) spaces_.push_back(v->bind(env_->spec().observation_space, env_->spec()));
  view_rngs_.resize(views_.size());
  set_schedule(schedule);
}

void MultiViewEnv::set_schedule(const ViewSchedule& s) {
  const int n = num_views();
  if (s.kind == ViewSchedule::Kind::Fixed && (s.fixed_view < 0 || s.fixed_view >= n))
    throw std::invalid_argument("view schedule: fixed view " + std::to_string(s.fixed_view) +
                                " does not exist (" + std::to_string(n) + " views)");
  if (!(s.dropout >= 0 && s.dropout <= 1))
    throw std::invalid_argument("view schedule: dropout must be in [0, 1]");
  for (int v : s.dropout_views)
    if (v < 0 || v >= n) throw std::invalid_argument("view schedule: dropout view " + std::to_string(v) + " does not exist");
  schedule_ = s;
}

MultiViewObs MultiViewEnv::reset(std::optional<uint64_t> seed) {
  MultiViewObs o;
  reset_into(seed, o);
  return o;
}

void MultiViewEnv::reset_into(std::optional<uint64_t> seed, MultiViewObs& out) {
  t_ = 0;
  if (seed || !seeded_) {
    const uint64_t s = seed.value_or(0);
    seeded_ = true;
    for (size_t j = 0; j < view_rngs_.size(); ++j) view_rngs_[j].reseed(derive_seed(s, RngStream::kViewNoise, j));
    schedule_rng_.reseed(derive_seed(s, RngStream::kViewSchedule));
    observe_into(env_->reset(derive_seed(s, RngStream::kBaseEnv)), out);
    return;
  }
  observe_into(env_->reset(), out);
}

MultiViewStep MultiViewEnv::step(const Vec& action) {
  MultiViewStep out;
  step_into(action, out);
  return out;
}

void MultiViewEnv::step_into(const Vec& action, MultiViewStep& out) {
  env_->step_into(action, base_step_);
  ++t_;
  observe_into(base_step_.obs, out.obs);
  out.reward = base_step_.reward;
  out.terminated = base_step_.terminated;
  out.truncated = base_step_.truncated;
  out.info.swap(base_step_.info);
}

nlohmann::json MultiViewEnv::save_state() const {
  nlohmann::json views = nlohmann::json::array(), rngs = nlohmann::json::array();
  for (size_t j = 0; j < views_.size(); ++j) {
    views.push_back(views_[j]->save_state());
    rngs.push_back(view_rngs_[j].state());
  }
  return {{"env", env_->save_state()}, {"views", views}, {"view_rngs", rngs},
          {"schedule_rng", schedule_rng_.state()}, {"t", t_}, {"seeded", seeded_}};
}

void MultiViewEnv::load_state(const nlohmann::json& s) {
  try {
    env_->load_state(s.at("env"));
    const auto& views = s.at("views");
    const auto& rngs = s.at("view_rngs");
    if (views.size() != views_.size() || rngs.size() != views_.size())
      throw std::invalid_argument("saved state has " + std::to_string(views.size()) + " views, this env has " +
                                  std::to_string(views_.size()));
    for (size_t j = 0; j < views_.size(); ++j) {
      views_[j]->load_state(views[j]);
      view_rngs_[j].set_state(rngs[j].get<std::string>());
    }
    schedule_rng_.set_state(s.at("schedule_rng").get<std::string>());
    t_ = s.at("t").get<int64_t>();
    seeded_ = s.at("seeded").get<bool>();
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument("saved multi-view env state is malformed: " + std::string(e.what()));
  }
}

void MultiViewEnv::observe_into(const Vec& base, MultiViewObs& o) {
  const int n = num_views();
  o.views.resize(static_cast<size_t>(n));
  o.present.assign(static_cast<size_t>(n), 0);
  switch (schedule_.kind) {
    case ViewSchedule::Kind::All: o.active = -1; break;
    case ViewSchedule::Kind::Fixed: o.active = schedule_.fixed_view; break;
    case ViewSchedule::Kind::RoundRobin: o.active = static_cast<int>(t_ % n); break;
    case ViewSchedule::Kind::Random: o.active = static_cast<int>(schedule_rng_.integer(n)); break;
  }
  for (int j = 0; j < n; ++j) {
    const size_t sz = static_cast<size_t>(spaces_[j].flat_size());
    Vec& x = o.views[static_cast<size_t>(j)];
    // Every view's RNG advances every step, observed or not, so a view's
    // noise never depends on the schedule of the others.
    views_[j]->observe_into(base, view_rngs_[j], x);
    const bool scheduled = o.active < 0 || o.active == j;
    const bool may_fail = schedule_.dropout > 0 &&
                          (schedule_.dropout_views.empty() ||
                           std::find(schedule_.dropout_views.begin(), schedule_.dropout_views.end(), j) !=
                               schedule_.dropout_views.end());
    const bool failed = may_fail && schedule_rng_.bernoulli(schedule_.dropout);
    if (scheduled && !failed) {
      o.present[j] = 1;
    } else if (scheduled && schedule_.failure == SensorFailure::kNoise) {
      x.resize(sz);
      for (auto& e : x) e = static_cast<float>(schedule_.failure_noise_std * schedule_rng_.normal());
    } else {
      x.assign(sz, 0.0f);
    }
  }
}

}  // namespace mvrl
