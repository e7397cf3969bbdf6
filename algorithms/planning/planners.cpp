// Random shooting, the cross-entropy method and hill climbing over open-loop
// action sequences, all scored by rollout_returns() in whatever
// DynamicsModel they are given. Sequences are int64 [P, H] for discrete
// actions and float [P, H, A] (clipped to the action bounds) for boxes.
#include <cmath>
#include <limits>
#include <stdexcept>

#include "algorithms/planning/planner.h"

namespace mvrl {

torch::Tensor rollout_returns(DynamicsModel& model, const torch::Tensor& state, const torch::Tensor& actions,
                              const TaskModel& task, double gamma) {
  if (!task.reward) throw std::invalid_argument("rollout_returns: the task model has no reward function");
  if (actions.dim() < 2) throw std::invalid_argument("rollout_returns: actions must be [P, H] or [P, H, A]");
  const int64_t P = actions.size(0), H = actions.size(1);
  torch::Tensor s = state.dim() == 1 ? state.unsqueeze(0) : state;
  if (s.size(0) == 1) s = s.expand({P, s.size(1)}).contiguous();
  if (s.size(0) != P)
    throw std::invalid_argument("rollout_returns: state batch " + std::to_string(s.size(0)) +
                                " does not match " + std::to_string(P) + " candidate sequences");
  torch::Tensor ret = torch::zeros({P}, torch::TensorOptions().device(s.device()));
  torch::Tensor alive = torch::ones({P}, torch::TensorOptions().dtype(torch::kBool).device(s.device()));
  double discount = 1.0;
  for (int64_t t = 0; t < H; ++t) {
    const torch::Tensor a = actions.select(1, t);
    s = model.step(s, a);
    const torch::Tensor obs = model.observation(s);
    const torch::Tensor r = task.reward(obs, a);
    if (r.dim() != 1 || r.size(0) != P)
      throw std::invalid_argument("rollout_returns: the task's reward must be [P]");
    ret = ret + discount * r.to(ret.dtype()) * alive.to(ret.dtype());
    if (task.terminated) alive = alive & ~task.terminated(obs).to(torch::kBool);
    discount *= gamma;
  }
  return ret;
}

namespace {

struct PlannerConfig {
  int64_t horizon = 20;
  int64_t population = 200;
  double gamma = 1.0;
  // Rollouts per candidate, their returns averaged: for stochastic models
  // (sampled imagination), whose single rollouts make the ranking noisy.
  int64_t particles = 1;
};

// What every planner shares: the action space, drawing uniform sequences,
// clipping, scoring, and remembering the best sequence seen in a plan() call.
class SequencePlanner : public Planner {
 public:
  SequencePlanner(const PlannerConfig& c, const Space& space) : c_(c), space_(space) {
    if (!space.is_discrete()) {
      low_ = torch::tensor(std::vector<float>(space.low.begin(), space.low.end()));
      high_ = torch::tensor(std::vector<float>(space.high.begin(), space.high.end()));
      bounded_ = torch::isfinite(low_).all().item<bool>() && torch::isfinite(high_).all().item<bool>();
    }
  }

 protected:
  bool discrete() const { return space_.is_discrete(); }
  int64_t action_dim() const { return space_.flat_size(); }

  // P uniform sequences of `len` steps (unbounded boxes: N(0, 1) per element).
  torch::Tensor uniform(int64_t P, int64_t len) const {
    if (discrete()) return torch::randint(space_.n, {P, len}, torch::kInt64);
    const torch::Tensor u = torch::rand({P, len, action_dim()});
    return bounded_ ? low_ + (high_ - low_) * u : torch::randn({P, len, action_dim()});
  }
  torch::Tensor clip(const torch::Tensor& a) const {
    return discrete() || !bounded_ ? a : torch::max(torch::min(a, high_), low_);
  }
  // Half the width of the box (1 where it is unbounded): the scale of a
  // sensible initial spread or mutation.
  torch::Tensor half_range() const {
    return bounded_ ? (high_ - low_) / 2 : torch::ones({action_dim()});
  }

  // Scores candidates and keeps the best one seen so far.
  torch::Tensor score(DynamicsModel& model, const torch::Tensor& state, const TaskModel& task,
                      const torch::Tensor& candidates) {
    const int64_t K = c_.particles;
    const torch::Tensor each = K == 1 ? candidates : candidates.repeat_interleave(K, 0);
    torch::Tensor r = rollout_returns(model, state, each, task, c_.gamma).to(torch::kCPU);
    if (K > 1) r = r.view({candidates.size(0), K}).mean(1);
    const int64_t i = r.argmax().item<int64_t>();
    const double best = r[i].item<double>();
    if (!best_.actions.defined() || best > best_.predicted_return) best_ = {candidates[i].clone(), best};
    return r;
  }
  void begin() { best_ = {torch::Tensor(), -std::numeric_limits<double>::infinity()}; }
  Plan result() const { return best_; }

  // A sequence moved one step on (the plan after its first action ran), a
  // fresh uniform action appended.
  torch::Tensor shifted(const torch::Tensor& seq) const {
    return torch::cat({seq.slice(0, 1), uniform(1, 1)[0]}, 0);
  }

  PlannerConfig c_;
  Space space_;
  torch::Tensor low_, high_;
  bool bounded_ = false;
  Plan best_;
};

class RandomShooting : public SequencePlanner {
 public:
  using SequencePlanner::SequencePlanner;
  Plan plan(DynamicsModel& model, const torch::Tensor& state, const TaskModel& task) override {
    torch::NoGradGuard no_grad;
    begin();
    score(model, state, task, uniform(c_.population, c_.horizon));
    return result();
  }
};

struct CemConfig {
  int64_t iterations = 5;
  int64_t elites = 20;
  double smoothing = 0.1;  // weight on the old distribution in each update
  bool warm_start = true;
};

// Discrete actions: one categorical per step; boxes: one diagonal Gaussian
// per step. Each iteration refits them to the elite sequences.
class Cem : public SequencePlanner {
 public:
  Cem(const PlannerConfig& c, const CemConfig& cem, const Space& space) : SequencePlanner(c, space), cem_(cem) {}

  void reset() override { dist_a_ = dist_b_ = torch::Tensor(); }

  Plan plan(DynamicsModel& model, const torch::Tensor& state, const TaskModel& task) override {
    torch::NoGradGuard no_grad;
    begin();
    init_distribution();
    const int64_t H = c_.horizon, P = c_.population, E = cem_.elites;
    const double s = cem_.smoothing;
    for (int64_t it = 0; it < cem_.iterations; ++it) {
      torch::Tensor cand;
      if (discrete()) {
        cand = torch::multinomial(dist_a_, P, /*replacement=*/true).t().contiguous();  // [P, H]
      } else {
        cand = clip(dist_a_ + dist_b_ * torch::randn({P, H, action_dim()}));
      }
      const torch::Tensor r = score(model, state, task, cand);
      const torch::Tensor elite = cand.index_select(0, std::get<1>(r.topk(E)));
      if (discrete()) {
        const torch::Tensor freq = torch::one_hot(elite, space_.n).to(torch::kFloat32).mean(0);  // [H, n]
        dist_a_ = s * dist_a_ + (1 - s) * freq;
      } else {
        dist_a_ = s * dist_a_ + (1 - s) * elite.mean(0);
        dist_b_ = s * dist_b_ + (1 - s) * (elite - elite.mean(0)).pow(2).mean(0).sqrt();
      }
    }
    if (cem_.warm_start) shift_distribution();
    else reset();
    return result();
  }

 private:
  void init_distribution() {
    if (dist_a_.defined()) return;
    const int64_t H = c_.horizon;
    if (discrete()) {
      dist_a_ = torch::full({H, space_.n}, 1.0 / static_cast<double>(space_.n));
    } else {
      dist_a_ = bounded_ ? ((low_ + high_) / 2).expand({H, action_dim()}).clone() : torch::zeros({H, action_dim()});
      dist_b_ = half_range().expand({H, action_dim()}).clone();
    }
  }
  // Next step's plan starts from this one, one step on; the new last step
  // starts from the prior.
  void shift_distribution() {
    const int64_t H = c_.horizon;
    torch::Tensor a = dist_a_, b = dist_b_;
    reset();
    init_distribution();
    dist_a_ = torch::cat({a.slice(0, 1), dist_a_.slice(0, H - 1)}, 0);
    if (b.defined()) dist_b_ = torch::cat({b.slice(0, 1), dist_b_.slice(0, H - 1)}, 0);
    // A few elites drive discrete probabilities to 0 within one plan; carried
    // over as they are, MPC could never again choose those actions when the
    // state calls for them (measured: the pole fell at step 40). Keep a floor.
    if (discrete()) dist_a_ = (1 - kWarmStartPrior) * dist_a_ + kWarmStartPrior / static_cast<double>(space_.n);
  }

  static constexpr double kWarmStartPrior = 0.2;  // weight of the uniform prior in a warm start
  CemConfig cem_;
  torch::Tensor dist_a_, dist_b_;  // probabilities [H, n], or mean and std [H, A]
};

struct HillClimbingConfig {
  int64_t iterations = 10;
  double mutation_prob = 0.1;  // discrete: chance each step's action is redrawn
  double mutation_std = 0.3;   // boxes: noise std as a fraction of the half range
  bool warm_start = true;
};

// Stochastic hill climbing: `population` mutants of the current sequence per
// iteration; the best replaces it when it scores higher.
class HillClimbing : public SequencePlanner {
 public:
  HillClimbing(const PlannerConfig& c, const HillClimbingConfig& hc, const Space& space)
      : SequencePlanner(c, space), hc_(hc) {}

  void reset() override { current_ = torch::Tensor(); }

  Plan plan(DynamicsModel& model, const torch::Tensor& state, const TaskModel& task) override {
    torch::NoGradGuard no_grad;
    begin();
    const int64_t P = c_.population, H = c_.horizon;
    torch::Tensor start = current_.defined() ? current_ : uniform(1, H)[0];
    score(model, state, task, start.unsqueeze(0));
    for (int64_t it = 0; it < hc_.iterations; ++it) {
      const torch::Tensor base = best_.actions.unsqueeze(0).expand(best_.actions.dim() == 1
                                                                         ? std::vector<int64_t>{P, H}
                                                                         : std::vector<int64_t>{P, H, action_dim()});
      torch::Tensor mutants;
      if (discrete()) {
        const torch::Tensor redraw = torch::rand({P, H}) < hc_.mutation_prob;
        mutants = torch::where(redraw, uniform(P, H), base);
      } else {
        mutants = clip(base + hc_.mutation_std * half_range() * torch::randn({P, H, action_dim()}));
      }
      score(model, state, task, mutants);  // keeps the best, the current one included
    }
    current_ = hc_.warm_start ? shifted(best_.actions) : torch::Tensor();
    return result();
  }

 private:
  HillClimbingConfig hc_;
  torch::Tensor current_;
};

}  // namespace

std::unique_ptr<Planner> make_planner(ConfigReader& c, const Space& action_space) {
  const std::string type = c.string("type", std::string("cem"), {"random_shooting", "cem", "hill_climbing"});
  PlannerConfig pc;
  pc.horizon = c.integer("horizon", 20, Range::closed(1, 10000));
  pc.gamma = c.number("gamma", 1.0, Range::open_closed(0, 1));
  pc.particles = c.integer("particles", 1, Range::closed(1, 10000));
  std::unique_ptr<Planner> p;
  if (type == "random_shooting") {
    pc.population = c.integer("population", 1000, Range::closed(1, 1 << 20));
    p = std::make_unique<RandomShooting>(pc, action_space);
  } else if (type == "cem") {
    pc.population = c.integer("population", 200, Range::closed(2, 1 << 20));
    CemConfig cc;
    cc.iterations = c.integer("iterations", 5, Range::closed(1, 1000));
    cc.elites = c.integer("elites", 20, Range::closed(1, pc.population));
    cc.smoothing = c.number("smoothing", 0.1, Range{0, 1, false, true});
    cc.warm_start = c.boolean("warm_start", true);
    p = std::make_unique<Cem>(pc, cc, action_space);
  } else {
    pc.population = c.integer("population", 50, Range::closed(1, 1 << 20));
    HillClimbingConfig hc;
    hc.iterations = c.integer("iterations", 10, Range::closed(1, 100000));
    hc.mutation_prob = c.number("mutation_prob", 0.1, Range::open_closed(0, 1));
    hc.mutation_std = c.number("mutation_std", 0.3, Range::positive());
    hc.warm_start = c.boolean("warm_start", true);
    p = std::make_unique<HillClimbing>(pc, hc, action_space);
  }
  c.finish();
  return p;
}

}  // namespace mvrl
