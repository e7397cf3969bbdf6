#include "envs/vec_env.h"

#include <cstring>
#include <stdexcept>

#include "core/rng.h"

namespace mvrl {

VecEnv::VecEnv(const MultiViewEnvFactory& factory, int num_envs, int threads)
    : pool_(std::min(threads, num_envs)) {
  if (num_envs <= 0) throw std::invalid_argument("VecEnv: num_envs must be positive");
  for (int i = 0; i < num_envs; ++i) envs_.push_back(factory());
  returns_.assign(static_cast<size_t>(num_envs), 0.0);
  lengths_.assign(static_cast<size_t>(num_envs), 0);
}

void VecEnv::set_schedule(const ViewSchedule& s) {
  for (auto& e : envs_) e->set_schedule(s);
}

nlohmann::json VecEnv::save_state() const {
  nlohmann::json envs = nlohmann::json::array();
  for (const auto& e : envs_) envs.push_back(e->save_state());
  return {{"envs", envs}, {"returns", returns_}, {"lengths", lengths_}};
}

void VecEnv::load_state(const nlohmann::json& s) {
  const auto& envs = s.at("envs");
  if (envs.size() != envs_.size())
    throw std::invalid_argument("saved VecEnv state has " + std::to_string(envs.size()) + " envs, this one has " +
                                std::to_string(envs_.size()));
  for (size_t i = 0; i < envs_.size(); ++i) envs_[i]->load_state(envs[i]);
  returns_ = s.at("returns").get<std::vector<double>>();
  lengths_ = s.at("lengths").get<std::vector<int64_t>>();
}

VecObs VecEnv::allocate() const {
  VecObs o;
  const int64_t n = num_envs();
  for (const auto& s : view_spaces()) {
    std::vector<int64_t> shape{n};
    shape.insert(shape.end(), s.shape.begin(), s.shape.end());
    o.views.push_back(torch::zeros(shape, torch::kFloat32));
  }
  o.present = torch::zeros({n, num_views()}, torch::kUInt8);
  o.active = torch::full({n}, -1, torch::kInt64);
  return o;
}

void VecEnv::write_obs(VecObs& out, int i, const MultiViewObs& o) const {
  for (size_t j = 0; j < o.views.size(); ++j) {
    float* dst = out.views[j].data_ptr<float>() + static_cast<int64_t>(i) * static_cast<int64_t>(o.views[j].size());
    std::memcpy(dst, o.views[j].data(), o.views[j].size() * sizeof(float));
  }
  std::memcpy(out.present.data_ptr<uint8_t>() + static_cast<int64_t>(i) * num_views(), o.present.data(),
              o.present.size());
  out.active.data_ptr<int64_t>()[i] = o.active;
}

VecObs VecEnv::reset(uint64_t seed, int64_t first_index) {
  VecObs out = allocate();
  pool_.parallel_for(num_envs(), [&](int i) {
    write_obs(out, i, envs_[static_cast<size_t>(i)]->reset(derive_seed(seed, static_cast<uint64_t>(first_index + i))));
    returns_[static_cast<size_t>(i)] = 0.0;
    lengths_[static_cast<size_t>(i)] = 0;
  });
  return out;
}

VecStep VecEnv::step(const torch::Tensor& actions_in) {
  const int n = num_envs();
  const Space& as = action_space();
  torch::Tensor actions = actions_in.detach().to(torch::kCPU);
  if (as.is_discrete()) {
    if (actions.dim() == 2 && actions.size(1) == 1) actions = actions.squeeze(1);
    if (actions.dim() != 1 || actions.size(0) != n)
      throw std::invalid_argument("VecEnv::step: expected " + std::to_string(n) +
                                  " discrete actions shaped [" + std::to_string(n) + "], got " +
                                  c10::str(actions.sizes()));
    actions = actions.to(torch::kFloat32).contiguous();
  } else {
    const int64_t a = as.flat_size();
    if (actions.dim() == 1 && a == 1 && actions.size(0) == n) actions = actions.unsqueeze(1);
    if (actions.dim() != 2 || actions.size(0) != n || actions.size(1) != a)
      throw std::invalid_argument("VecEnv::step: expected actions shaped [" + std::to_string(n) + ", " +
                                  std::to_string(a) + "], got " + c10::str(actions.sizes()));
    actions = actions.to(torch::kFloat32).contiguous();
  }
  const int64_t a = actions.dim() == 1 ? 1 : actions.size(1);
  const float* ap = actions.data_ptr<float>();
  // Every action is checked before any env steps: a bad one in env 5 must
  // not leave envs 0-4 a step ahead of the caller.
  for (int i = 0; i < n; ++i) {
    const std::string bad = envs_[static_cast<size_t>(i)]->env().check_action(Vec(ap + i * a, ap + (i + 1) * a));
    if (!bad.empty()) throw std::invalid_argument("VecEnv::step: env " + std::to_string(i) + ": " + bad);
  }

  VecStep out;
  out.obs = allocate();
  out.final_obs = allocate();
  out.reward = torch::zeros({n}, torch::kFloat32);
  out.terminated = torch::zeros({n}, torch::kBool);
  out.truncated = torch::zeros({n}, torch::kBool);
  std::vector<EpisodeEnd> ends(static_cast<size_t>(n));
  std::vector<uint8_t> ended(static_cast<size_t>(n), 0);
  float* rp = out.reward.data_ptr<float>();
  bool* tp = out.terminated.data_ptr<bool>();
  bool* up = out.truncated.data_ptr<bool>();

  pool_.parallel_for(n, [&](int i) {
    const size_t k = static_cast<size_t>(i);
    MultiViewEnv& e = *envs_[k];
    MultiViewStep s = e.step(Vec(ap + i * a, ap + (i + 1) * a));
    rp[i] = static_cast<float>(s.reward);
    tp[i] = s.terminated;
    up[i] = s.truncated;
    returns_[k] += s.reward;
    lengths_[k] += 1;
    if (s.terminated || s.truncated) {
      ends[k] = {i, returns_[k], lengths_[k], s.truncated && !s.terminated};
      ended[k] = 1;
      write_obs(out.final_obs, i, s.obs);
      returns_[k] = 0.0;
      lengths_[k] = 0;
      write_obs(out.obs, i, e.reset());
    } else {
      write_obs(out.obs, i, s.obs);
    }
  });
  for (size_t k = 0; k < ended.size(); ++k)
    if (ended[k]) out.episodes.push_back(ends[k]);
  return out;
}

}  // namespace mvrl
