#include "models/actor_critic.h"

#include <cmath>

namespace mvrl {

torch::Tensor ActionDist::sample(c10::optional<at::Generator> generator) const {
  return categorical ? categorical->sample(generator) : gaussian->sample(generator);
}
torch::Tensor ActionDist::mode() const { return categorical ? categorical->mode() : gaussian->mode(); }
torch::Tensor ActionDist::log_prob(const torch::Tensor& a) const {
  return categorical ? categorical->log_prob(a) : gaussian->log_prob(a);
}
torch::Tensor ActionDist::entropy() const { return categorical ? categorical->entropy() : gaussian->entropy(); }

RecurrentState RecurrentState::index(const torch::Tensor& rows) const {
  if (!defined()) return {};
  return {actor_h.index_select(0, rows), actor_c.index_select(0, rows), critic_h.index_select(0, rows),
          critic_c.index_select(0, rows)};
}

RecurrentState RecurrentState::detach() const {
  if (!defined()) return {};
  return {actor_h.detach(), actor_c.detach(), critic_h.detach(), critic_c.detach()};
}

RecurrentState RecurrentState::reset_where(const torch::Tensor& starts) const {
  if (!defined()) return {};
  const auto keep = (~starts).to(actor_h.dtype()).unsqueeze(1);
  return {actor_h * keep, actor_c * keep, critic_h * keep, critic_c * keep};
}

ActorCriticImpl::ActorCriticImpl(ActorCriticOptions o) : options(std::move(o)) { reset(); }

void ActorCriticImpl::reset() {
  const auto& o = options;
  const int64_t in = o.recurrent() ? o.lstm_hidden() : o.obs_dim();
  if (o.recurrent()) {
    actor_lstm = register_module("actor_lstm", torch::nn::LSTMCell(o.obs_dim(), o.lstm_hidden()));
    if (!o.shared_trunk())
      critic_lstm = register_module("critic_lstm", torch::nn::LSTMCell(o.obs_dim(), o.lstm_hidden()));
  }
  actor_trunk = register_module("actor_trunk", Mlp(MlpOptions(in, o.hidden(), 0).activation(o.activation())));
  if (!o.shared_trunk())
    critic_trunk = register_module("critic_trunk", Mlp(MlpOptions(in, o.hidden(), 0).activation(o.activation())));
  const int64_t features = actor_trunk->out_features();
  if (o.discrete()) {
    categorical = register_module("categorical", CategoricalHead(CategoricalHeadOptions(features, o.action_dim())));
  } else {
    gaussian = register_module(
        "gaussian", GaussianHead(GaussianHeadOptions(features, o.action_dim())
                                     .state_dependent_std(o.state_dependent_std())
                                     .init_log_std(o.init_log_std())));
  }
  value_head = register_module("value_head", torch::nn::Linear(features, 1));
  init_linear(value_head, 1.0);
}

RecurrentState ActorCriticImpl::initial_state(int64_t batch) const {
  if (!options.recurrent()) return {};
  auto z = [&] { return torch::zeros({batch, options.lstm_hidden()}, actor_trunk->layers->parameters()[0].options()); };
  return {z(), z(), z(), z()};
}

ActionDist ActorCriticImpl::head(const torch::Tensor& f) {
  ActionDist d;
  if (options.discrete())
    d.categorical = categorical(f);
  else
    d.gaussian = gaussian(f);
  return d;
}

std::pair<ActionDist, torch::Tensor> ActorCriticImpl::forward(const torch::Tensor& obs, RecurrentState* state) {
  torch::Tensor xa = obs, xc = obs;
  if (options.recurrent()) {
    TORCH_CHECK(state && state->defined(), "recurrent actor-critic needs a RecurrentState");
    auto a = actor_lstm(obs, std::make_tuple(state->actor_h, state->actor_c));
    state->actor_h = std::get<0>(a);
    state->actor_c = std::get<1>(a);
    xa = state->actor_h;
    if (options.shared_trunk()) {
      xc = xa;
    } else {
      auto c = critic_lstm(obs, std::make_tuple(state->critic_h, state->critic_c));
      state->critic_h = std::get<0>(c);
      state->critic_c = std::get<1>(c);
      xc = state->critic_h;
    }
  }
  const torch::Tensor fa = actor_trunk(xa);
  const torch::Tensor fc = options.shared_trunk() ? fa : critic_trunk(xc);
  return {head(fa), value_head(fc).squeeze(-1)};
}

torch::Tensor ActorCriticImpl::value(const torch::Tensor& obs, RecurrentState* state) {
  if (options.recurrent() || options.shared_trunk()) return forward(obs, state).second;
  return value_head(critic_trunk(obs)).squeeze(-1);
}

std::pair<ActionDist, torch::Tensor> ActorCriticImpl::forward_sequence(const torch::Tensor& obs,
                                                                       const torch::Tensor& starts,
                                                                       RecurrentState state) {
  const int64_t T = obs.size(0), B = obs.size(1);
  if (!options.recurrent()) return forward(obs.reshape({T * B, -1}));
  std::vector<torch::Tensor> fa, fc;
  for (int64_t t = 0; t < T; ++t) {
    state = state.reset_where(starts[t]);
    auto a = actor_lstm(obs[t], std::make_tuple(state.actor_h, state.actor_c));
    state.actor_h = std::get<0>(a);
    state.actor_c = std::get<1>(a);
    fa.push_back(state.actor_h);
    if (!options.shared_trunk()) {
      auto c = critic_lstm(obs[t], std::make_tuple(state.critic_h, state.critic_c));
      state.critic_h = std::get<0>(c);
      state.critic_c = std::get<1>(c);
      fc.push_back(state.critic_h);
    }
  }
  const torch::Tensor xa = torch::cat(fa, 0);  // [T*B, H], time-major like obs.reshape
  const torch::Tensor ha = actor_trunk(xa);
  const torch::Tensor hc = options.shared_trunk() ? ha : critic_trunk(torch::cat(fc, 0));
  return {head(ha), value_head(hc).squeeze(-1)};
}

}  // namespace mvrl
