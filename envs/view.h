// Views: the observation models P_obs^j of a multi-view MDP. A view maps the
// env's base observation to its own space, with its own RNG (noise). To add
// one, derive from View and register a factory with register_view().
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/rng.h"
#include "envs/env.h"

namespace mvrl {

class View {
 public:
  virtual ~View() = default;
  virtual std::string type() const = 0;
  // Called once with the space the view receives; returns the view's space.
  virtual Space bind(const Space& input, const EnvSpec& env) = 0;
  virtual Vec observe(const Vec& input, Rng& rng) = 0;
  // observe() written into `out`, whose capacity is reused, so a VecEnv
  // step allocates nothing. `input` and `out` are different vectors. Views
  // that do not override it pay one allocation.
  virtual void observe_into(const Vec& input, Rng& rng, Vec& out) { out = observe(input, rng); }
  // Views are copied for every env of a VecEnv (state such as running
  // statistics is copied as it is).
  virtual std::unique_ptr<View> clone() const = 0;
  // Internal state that evolves (running statistics); stateless views keep the defaults.
  virtual nlohmann::json save_state() const { return nullptr; }
  virtual void load_state(const nlohmann::json&) {}
};

// The base observation, unchanged.
// A view of vectors that writes in place: observe() is observe_into() into a new vector.
class InPlaceView : public View {
 public:
  Vec observe(const Vec& input, Rng& rng) final {
    Vec out;
    observe_into(input, rng, out);
    return out;
  }
  void observe_into(const Vec& input, Rng& rng, Vec& out) override = 0;
};

class IdentityView : public InPlaceView {
 public:
  std::string type() const override { return "identity"; }
  Space bind(const Space& input, const EnvSpec&) override { return input; }
  void observe_into(const Vec& input, Rng&, Vec& out) override { out.assign(input.begin(), input.end()); }
  std::unique_ptr<View> clone() const override { return std::make_unique<IdentityView>(*this); }
};

// (x - mean) / std, per element. mean/std come from the config or, when
// absent, from the env's measured statistics (`stats`: the pooled ones by
// default, or those of random or of trained-policy rollouts; EnvSpec).
// mode "running" instead tracks mean and variance of what it sees
// (Welford), as VecNormalize does.
class NormalizeView : public InPlaceView {
 public:
  enum class Mode { kFixed, kRunning };
  enum class Stats { kPooled, kRandom, kPolicy };
  struct Options {
    Mode mode = Mode::kFixed;
    Stats stats = Stats::kPooled;  // fixed mode without mean/std: which of the env's
    Vec mean, std;                 // fixed mode; empty = the env's
    double clip = 10.0;            // |output| <= clip (0 = no clip)
  };
  explicit NormalizeView(Options o) : o_(std::move(o)) {}
  std::string type() const override { return "normalize"; }
  Space bind(const Space& input, const EnvSpec& env) override;
  void observe_into(const Vec& input, Rng&, Vec& out) override;
  std::unique_ptr<View> clone() const override { return std::make_unique<NormalizeView>(*this); }
  nlohmann::json save_state() const override;
  void load_state(const nlohmann::json& s) override;

 private:
  Options o_;
  std::vector<double> count_mean_, m2_;
  double count_ = 0;
};

// Appends `dims` dummy elements of constant `value`.
class PadView : public InPlaceView {
 public:
  PadView(int64_t dims, float value) : dims_(dims), value_(value) {}
  std::string type() const override { return "pad"; }
  Space bind(const Space& input, const EnvSpec&) override;
  void observe_into(const Vec& input, Rng&, Vec& out) override;
  std::unique_ptr<View> clone() const override { return std::make_unique<PadView>(*this); }

 private:
  int64_t dims_;
  float value_;
};

// Adds N(0, std^2) noise to every element.
class GaussianNoiseView : public InPlaceView {
 public:
  explicit GaussianNoiseView(double std) : std_(std) {}
  std::string type() const override { return "gaussian_noise"; }
  Space bind(const Space& input, const EnvSpec&) override;
  void observe_into(const Vec& input, Rng& rng, Vec& out) override;
  std::unique_ptr<View> clone() const override { return std::make_unique<GaussianNoiseView>(*this); }

 private:
  double std_;
};

// Applies its parts in order: the output of one is the input of the next.
class ComposeView : public InPlaceView {
 public:
  explicit ComposeView(std::vector<std::unique_ptr<View>> parts, std::string type = "compose");
  std::string type() const override { return type_; }
  Space bind(const Space& input, const EnvSpec& env) override;
  void observe_into(const Vec& input, Rng& rng, Vec& out) override;
  std::unique_ptr<View> clone() const override;
  nlohmann::json save_state() const override;
  void load_state(const nlohmann::json& s) override;

 private:
  std::vector<std::unique_ptr<View>> parts_;
  std::string type_;
  std::vector<Vec> between_;  // the parts' intermediate outputs, reused every step
};

// The paper's second view for policy learning: normalised observation, plus
// 2 dummy dimensions, plus Gaussian noise of std 0.1 (on every element).
std::unique_ptr<View> make_paper_noisy_view(NormalizeView::Options norm, int64_t dummy_dims,
                                            float dummy_value, double noise_std);

// Factories by config "type". Built in: identity, normalize, pad,
// gaussian_noise, compose, paper_noisy, the image transforms image_transpose,
// image_hswap, image_invert, image_mirror, and the Pong views pong_preprocess,
// pong_transposed, pong_hswapped, pong_inverse, pong_mirror (envs/views/). The reader is positioned on the view's
// object; factories read their own keys (the caller reads "type" and "name").
using ViewFactory = std::function<std::unique_ptr<View>(ConfigReader&)>;
void register_view(const std::string& type, ViewFactory factory);
std::vector<std::string> view_types();
// Reads {"type": ..., ...}; finishes the reader (unknown keys are errors).
std::unique_ptr<View> make_view(ConfigReader& config);

}  // namespace mvrl
