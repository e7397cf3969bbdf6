#include "envs/vec_env.h"

#include <cstring>
#include <stdexcept>

#include "core/rng.h"

namespace mvrl {

VecEnv::VecEnv(const MultiViewEnvFactory& factory, int num_envs, int threads)
    : pool_(std::min(threads, num_envs)) {
  if (num_envs <= 0) throw std::invalid_argument("VecEnv: num_envs must be positive");
  for (int i = 0; i < num_envs; ++i) envs_.push_back(factory());
  was_reset_.assign(static_cast<size_t>(num_envs), 0);
  returns_.assign(static_cast<size_t>(num_envs), 0.0);
  lengths_.assign(static_cast<size_t>(num_envs), 0);
  const Space& as = action_space();
  action_width_ = as.is_discrete() ? 1 : as.flat_size();
  actions_.resize(static_cast<size_t>(num_envs));
  steps_.resize(static_cast<size_t>(num_envs));
  ends_.resize(static_cast<size_t>(num_envs));
  ended_.assign(static_cast<size_t>(num_envs), 0);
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
  was_reset_.assign(envs_.size(), 1);  // their streams are the saved ones
  returns_ = s.at("returns").get<std::vector<double>>();
  lengths_ = s.at("lengths").get<std::vector<int64_t>>();
}

VecObs VecEnv::allocate(bool zero) const {
  VecObs o;
  const int64_t n = num_envs();
  for (const auto& s : view_spaces()) {
    std::vector<int64_t> shape{n};
    shape.insert(shape.end(), s.shape.begin(), s.shape.end());
    o.views.push_back(zero ? torch::zeros(shape, torch::kFloat32) : torch::empty(shape, torch::kFloat32));
  }
  o.present = zero ? torch::zeros({n, num_views()}, torch::kUInt8) : torch::empty({n, num_views()}, torch::kUInt8);
  o.active = torch::full({n}, -1, torch::kInt64);
  return o;
}

VecEnv::ObsRows VecEnv::rows_of(VecObs& o) const {
  ObsRows r;
  for (size_t j = 0; j < o.views.size(); ++j) {
    r.views.push_back(o.views[j].data_ptr<float>());
    r.view_size.push_back(view_spaces()[j].flat_size());
  }
  r.present = o.present.data_ptr<uint8_t>();
  r.active = o.active.data_ptr<int64_t>();
  return r;
}

void VecEnv::write_obs(const ObsRows& out, int i, const MultiViewObs& o) const {
  for (size_t j = 0; j < o.views.size(); ++j)
    std::memcpy(out.views[j] + i * out.view_size[j], o.views[j].data(), o.views[j].size() * sizeof(float));
  std::memcpy(out.present + static_cast<int64_t>(i) * num_views(), o.present.data(), o.present.size());
  out.active[i] = o.active;
}

void VecEnv::clear_row(const ObsRows& out, int i) const {
  for (size_t j = 0; j < out.views.size(); ++j)
    std::memset(out.views[j] + i * out.view_size[j], 0, static_cast<size_t>(out.view_size[j]) * sizeof(float));
  std::memset(out.present + static_cast<int64_t>(i) * num_views(), 0, static_cast<size_t>(num_views()));
  out.active[i] = -1;
}

void VecEnv::ensure_buffers() {
  if (buffers_ready_) return;
  const int64_t n = num_envs();
  const VecObs final_obs = allocate(/*zero=*/true);
  const torch::Tensor reward = torch::zeros({n}, torch::kFloat32), terminated = torch::zeros({n}, torch::kBool),
                      truncated = torch::zeros({n}, torch::kBool);
  for (int k = 0; k < 2; ++k) {
    buffers_[k].obs = allocate(/*zero=*/true);
    buffers_[k].final_obs = final_obs;
    buffers_[k].reward = reward;
    buffers_[k].terminated = terminated;
    buffers_[k].truncated = truncated;
    obs_rows_[k] = rows_of(buffers_[k].obs);
  }
  final_rows_ = rows_of(buffers_[0].final_obs);
  final_written_.assign(static_cast<size_t>(n), 0);
  buffers_ready_ = true;
}

void VecEnv::reset_rows(std::optional<uint64_t> seed, int64_t first_index, const ObsRows& rows) {
  pool_.parallel_for(num_envs(), [&](int i) {
    const size_t k = static_cast<size_t>(i);
    std::optional<uint64_t> s;
    if (seed || !was_reset_[k]) s = derive_seed(seed.value_or(0), static_cast<uint64_t>(first_index + i));
    was_reset_[k] = 1;
    envs_[k]->reset_into(s, steps_[k].obs);
    write_obs(rows, i, steps_[k].obs);
    returns_[k] = 0.0;
    lengths_[k] = 0;
  });
}

VecObs VecEnv::reset(std::optional<uint64_t> seed, int64_t first_index) {
  VecObs out = allocate(/*zero=*/false);
  reset_rows(seed, first_index, rows_of(out));
  return out;
}

const VecObs& VecEnv::reset_in_place(uint64_t seed, int64_t first_index) {
  ensure_buffers();
  current_ = 1 - current_;
  reset_rows(seed, first_index, obs_rows_[current_]);
  return buffers_[current_].obs;
}

const float* VecEnv::action_rows(const torch::Tensor& actions_in) {
  const int n = num_envs();
  const Space& as = action_space();
  const bool cpu = actions_in.device().is_cpu();
  if (as.is_discrete()) {
    const bool shaped = (actions_in.dim() == 1 && actions_in.size(0) == n) ||
                        (actions_in.dim() == 2 && actions_in.size(0) == n && actions_in.size(1) == 1);
    if (!shaped)
      throw std::invalid_argument("VecEnv::step: expected " + std::to_string(n) + " discrete actions shaped [" +
                                  std::to_string(n) + "], got " + c10::str(actions_in.sizes()));
    if (cpu && actions_in.is_contiguous() && actions_in.scalar_type() == torch::kInt64) {
      const int64_t* p = actions_in.data_ptr<int64_t>();
      converted_actions_.resize(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) converted_actions_[static_cast<size_t>(i)] = static_cast<float>(p[i]);
      return converted_actions_.data();
    }
  } else {
    const int64_t a = action_width_;
    const bool shaped = (actions_in.dim() == 2 && actions_in.size(0) == n && actions_in.size(1) == a) ||
                        (actions_in.dim() == 1 && a == 1 && actions_in.size(0) == n);
    if (!shaped)
      throw std::invalid_argument("VecEnv::step: expected actions shaped [" + std::to_string(n) + ", " +
                                  std::to_string(a) + "], got " + c10::str(actions_in.sizes()));
  }
  if (cpu && actions_in.is_contiguous() && actions_in.scalar_type() == torch::kFloat32)
    return actions_in.data_ptr<float>();
  // Another dtype or device: one conversion, kept alive until the step is done.
  converted_keepalive_ = actions_in.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  return converted_keepalive_.data_ptr<float>();
}

void VecEnv::step_rows(const float* ap, const ObsRows& obs, const ObsRows& final_obs, float* rp, bool* tp,
                       bool* up, std::vector<EpisodeEnd>& episodes) {
  const int n = num_envs();
  const int64_t a = action_width_;
  // Every action is checked before any env steps: a bad one in env 5 must
  // not leave envs 0-4 a step ahead of the caller.
  for (int i = 0; i < n; ++i) {
    Vec& act = actions_[static_cast<size_t>(i)];
    act.assign(ap + i * a, ap + (i + 1) * a);
    const std::string bad = envs_[static_cast<size_t>(i)]->env().check_action(act);
    if (!bad.empty()) throw std::invalid_argument("VecEnv::step: env " + std::to_string(i) + ": " + bad);
  }
  pool_.parallel_for(n, [&](int i) {
    const size_t k = static_cast<size_t>(i);
    MultiViewEnv& e = *envs_[k];
    MultiViewStep& s = steps_[k];
    e.step_into(actions_[k], s);
    rp[i] = static_cast<float>(s.reward);
    tp[i] = s.terminated;
    up[i] = s.truncated;
    returns_[k] += s.reward;
    lengths_[k] += 1;
    ended_[k] = s.terminated || s.truncated;
    if (ended_[k]) {
      ends_[k] = {i, returns_[k], lengths_[k], s.truncated && !s.terminated};
      write_obs(final_obs, i, s.obs);
      returns_[k] = 0.0;
      lengths_[k] = 0;
      e.reset_into(std::nullopt, s.obs);
    }
    write_obs(obs, i, s.obs);
  });
  episodes.clear();
  for (size_t k = 0; k < ended_.size(); ++k)
    if (ended_[k]) episodes.push_back(ends_[k]);
}

VecStep VecEnv::step(const torch::Tensor& actions) {
  const float* ap = action_rows(actions);
  const int64_t n = num_envs();
  VecStep out;
  out.obs = allocate(/*zero=*/false);
  out.final_obs = allocate(/*zero=*/true);
  out.reward = torch::empty({n}, torch::kFloat32);
  out.terminated = torch::empty({n}, torch::kBool);
  out.truncated = torch::empty({n}, torch::kBool);
  step_rows(ap, rows_of(out.obs), rows_of(out.final_obs), out.reward.data_ptr<float>(),
            out.terminated.data_ptr<bool>(), out.truncated.data_ptr<bool>(), out.episodes);
  return out;
}

const VecStep& VecEnv::step_in_place(const torch::Tensor& actions) { return step_in_place(action_rows(actions)); }

const VecStep& VecEnv::step_in_place(const float* actions) {
  ensure_buffers();
  // final_obs rows are zero except for envs that ended: undo the last step's.
  for (int i = 0; i < num_envs(); ++i)
    if (final_written_[static_cast<size_t>(i)]) clear_row(final_rows_, i);
  const int next = 1 - current_;
  VecStep& b = buffers_[next];
  step_rows(actions, obs_rows_[next], final_rows_, b.reward.data_ptr<float>(), b.terminated.data_ptr<bool>(),
            b.truncated.data_ptr<bool>(), b.episodes);
  current_ = next;
  final_written_ = ended_;
  return b;
}

}  // namespace mvrl
