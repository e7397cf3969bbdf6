#include "algorithms/mv_pt/episode_buffer.h"

#include <stdexcept>

namespace mvrl {

EpisodeBuffer::EpisodeBuffer(std::vector<int64_t> view_dims, bool discrete, int64_t action_dim)
    : dims_(std::move(view_dims)), discrete_(discrete), action_dim_(action_dim) {}

void EpisodeBuffer::add(Episode e) {
  if (e.frames.size() != dims_.size())
    throw std::invalid_argument("episode buffer: episode has " + std::to_string(e.frames.size()) + " views, expected " +
                                std::to_string(dims_.size()));
  if (e.length() < 1) return;
  for (size_t v = 0; v < dims_.size(); ++v) {
    const auto& f = e.frames[v];
    if (f.defined() && (f.dim() != 2 || f.size(0) != e.length() + 1 || f.size(1) != dims_[v]))
      throw std::invalid_argument("episode buffer: view " + std::to_string(v) + " frames must be [T+1, " +
                                  std::to_string(dims_[v]) + "]");
  }
  episodes_.push_back(std::move(e));
}

int64_t EpisodeBuffer::transitions(int64_t view) const {
  int64_t n = 0;
  for (const auto& e : episodes_)
    if (e.frames[static_cast<size_t>(view)].defined()) n += e.length();
  return n;
}

int64_t EpisodeBuffer::richest_view() const {
  int64_t best = 0;
  for (int64_t v = 1; v < num_views(); ++v)
    if (transitions(v) > transitions(best)) best = v;
  return best;
}

SequenceBatch EpisodeBuffer::sample(int64_t batch, int64_t length) const {
  SequenceBatch out;
  out.frames.resize(dims_.size());
  out.actions.resize(dims_.size());
  for (size_t v = 0; v < dims_.size(); ++v) {
    // Windows per eligible episode, so every window is equally likely.
    std::vector<int64_t> ids;
    std::vector<double> weights;
    for (size_t i = 0; i < episodes_.size(); ++i) {
      const auto& e = episodes_[i];
      if (e.frames[v].defined() && e.length() >= length) {
        ids.push_back(static_cast<int64_t>(i));
        weights.push_back(static_cast<double>(e.length() - length + 1));
      }
    }
    if (ids.empty()) continue;
    const torch::Tensor pick =
        torch::multinomial(torch::tensor(weights, torch::kFloat64), batch, /*replacement=*/true);
    std::vector<torch::Tensor> f, a;
    for (int64_t b = 0; b < batch; ++b) {
      const auto& e = episodes_[static_cast<size_t>(ids[static_cast<size_t>(pick[b].item<int64_t>())])];
      const int64_t start = torch::randint(e.length() - length + 1, {1}, torch::kInt64).item<int64_t>();
      f.push_back(e.frames[v].slice(0, start, start + length + 1));
      a.push_back(e.actions.slice(0, start, start + length));
    }
    out.frames[v] = torch::stack(f);
    out.actions[v] = torch::stack(a);
  }
  return out;
}

std::pair<torch::Tensor, torch::Tensor> EpisodeBuffer::sample_corresponding(int64_t batch, int64_t a,
                                                                           int64_t b) const {
  auto [fa, fb] = sample_corresponding_windows(batch, 0, a, b);
  if (!fa.defined()) return {};
  return {fa.select(1, 0), fb.select(1, 0)};
}

std::pair<torch::Tensor, torch::Tensor> EpisodeBuffer::sample_corresponding_windows(int64_t batch, int64_t length,
                                                                                   int64_t a, int64_t b) const {
  std::vector<int64_t> ids;
  std::vector<double> weights;
  for (size_t i = 0; i < episodes_.size(); ++i) {
    const auto& e = episodes_[i];
    if (e.frames[static_cast<size_t>(a)].defined() && e.frames[static_cast<size_t>(b)].defined() &&
        e.length() >= length) {
      ids.push_back(static_cast<int64_t>(i));
      weights.push_back(static_cast<double>(e.length() - length + 1));
    }
  }
  if (ids.empty()) return {};
  const torch::Tensor pick = torch::multinomial(torch::tensor(weights, torch::kFloat64), batch, true);
  std::vector<torch::Tensor> fa, fb;
  for (int64_t k = 0; k < batch; ++k) {
    const auto& e = episodes_[static_cast<size_t>(ids[static_cast<size_t>(pick[k].item<int64_t>())])];
    const int64_t t = torch::randint(e.length() - length + 1, {1}, torch::kInt64).item<int64_t>();
    fa.push_back(e.frames[static_cast<size_t>(a)].slice(0, t, t + length + 1));
    fb.push_back(e.frames[static_cast<size_t>(b)].slice(0, t, t + length + 1));
  }
  return {torch::stack(fa), torch::stack(fb)};
}

void EpisodeBuffer::save(CheckpointWriter& ckpt, const std::string& prefix) const {
  // Episodes concatenated per view, with their lengths and which views each holds.
  std::vector<int64_t> lengths;
  std::vector<uint8_t> has;
  std::vector<torch::Tensor> actions;
  std::vector<std::vector<torch::Tensor>> frames(dims_.size());
  for (const auto& e : episodes_) {
    lengths.push_back(e.length());
    actions.push_back(e.actions);
    for (size_t v = 0; v < dims_.size(); ++v) {
      has.push_back(e.frames[v].defined() ? 1 : 0);
      if (e.frames[v].defined()) frames[v].push_back(e.frames[v]);
    }
  }
  ckpt.add_tensor(prefix + "lengths", torch::tensor(lengths, torch::kInt64));
  ckpt.add_tensor(prefix + "has", torch::tensor(std::vector<int64_t>(has.begin(), has.end()), torch::kInt64));
  if (!actions.empty()) ckpt.add_tensor(prefix + "actions", torch::cat(actions));
  for (size_t v = 0; v < dims_.size(); ++v)
    if (!frames[v].empty()) ckpt.add_tensor(prefix + "frames." + std::to_string(v), torch::cat(frames[v]));
}

void EpisodeBuffer::load(CheckpointReader& ckpt, const std::string& prefix) {
  episodes_.clear();
  const torch::Tensor lengths = ckpt.tensor(prefix + "lengths"), has = ckpt.tensor(prefix + "has");
  const int64_t n = lengths.size(0), V = num_views();
  if (n == 0) return;
  const torch::Tensor actions = ckpt.tensor(prefix + "actions");
  std::vector<torch::Tensor> frames(dims_.size());
  std::vector<int64_t> at(dims_.size(), 0);
  for (int64_t v = 0; v < V; ++v)
    if (ckpt.has_tensor(prefix + "frames." + std::to_string(v))) frames[static_cast<size_t>(v)] = ckpt.tensor(prefix + "frames." + std::to_string(v));
  int64_t a0 = 0;
  for (int64_t i = 0; i < n; ++i) {
    const int64_t T = lengths[i].item<int64_t>();
    Episode e;
    e.actions = actions.slice(0, a0, a0 + T).clone();
    a0 += T;
    e.frames.resize(dims_.size());
    for (int64_t v = 0; v < V; ++v) {
      if (!has[i * V + v].item<int64_t>()) continue;
      auto& pos = at[static_cast<size_t>(v)];
      e.frames[static_cast<size_t>(v)] = frames[static_cast<size_t>(v)].slice(0, pos, pos + T + 1).clone();
      pos += T + 1;
    }
    episodes_.push_back(std::move(e));
  }
}

void EpisodeRecorder::start(Open& o) const {
  o.frames.assign(static_cast<size_t>(views_), {});
  o.complete.assign(static_cast<size_t>(views_), true);
  o.actions.clear();
}

void EpisodeRecorder::clear() {
  for (auto& o : open_) start(o);
}

void EpisodeRecorder::save(CheckpointWriter& ckpt, const std::string& prefix) const {
  ckpt.add_counter(prefix + "envs", static_cast<int64_t>(open_.size()));
  for (size_t i = 0; i < open_.size(); ++i) {
    const Open& o = open_[i];
    const std::string env = prefix + std::to_string(i) + ".";
    ckpt.add_counter(env + "steps", static_cast<int64_t>(o.actions.size()));
    if (o.actions.empty()) continue;
    ckpt.add_tensor(env + "actions", torch::stack(o.actions));
    for (size_t v = 0; v < o.frames.size(); ++v) {
      ckpt.add_counter(env + "complete." + std::to_string(v), o.complete[v] ? 1 : 0);
      if (!o.frames[v].empty()) ckpt.add_tensor(env + "frames." + std::to_string(v), torch::stack(o.frames[v]));
    }
  }
}

bool EpisodeRecorder::load(CheckpointReader& ckpt, const std::string& prefix) {
  clear();
  if (!ckpt.has("counter." + prefix + "envs")) return false;
  if (ckpt.counter(prefix + "envs") != static_cast<int64_t>(open_.size()))
    throw CheckpointError("checkpoint: " + prefix + " holds " + std::to_string(ckpt.counter(prefix + "envs")) +
                          " envs' running episodes, this run has " + std::to_string(open_.size()));
  for (size_t i = 0; i < open_.size(); ++i) {
    Open& o = open_[i];
    const std::string env = prefix + std::to_string(i) + ".";
    if (ckpt.counter(env + "steps") == 0) continue;
    o.actions = ckpt.tensor(env + "actions").unbind(0);
    for (size_t v = 0; v < o.frames.size(); ++v) {
      o.complete[v] = ckpt.counter(env + "complete." + std::to_string(v)) != 0;
      const std::string f = env + "frames." + std::to_string(v);
      if (ckpt.has_tensor(f)) o.frames[v] = ckpt.tensor(f).unbind(0);
    }
  }
  return true;
}

std::vector<Episode> EpisodeRecorder::observe(const VecObs& obs, const torch::Tensor& action, const VecStep& step) {
  std::vector<Episode> done;
  const torch::Tensor act = action.to(torch::kCPU);
  auto add_frame = [&](Open& o, const VecObs& src, int64_t i) {
    for (int v = 0; v < views_; ++v) {
      if (!o.complete[static_cast<size_t>(v)]) continue;
      if (!src.present[i][v].item<bool>()) {
        o.complete[static_cast<size_t>(v)] = false;
        o.frames[static_cast<size_t>(v)].clear();
      } else {
        o.frames[static_cast<size_t>(v)].push_back(src.views[static_cast<size_t>(v)][i].reshape({-1}).clone());
      }
    }
  };
  for (size_t i = 0; i < open_.size(); ++i) {
    Open& o = open_[i];
    if (o.actions.empty() && o.frames.empty()) start(o);
    const int64_t row = static_cast<int64_t>(i);
    add_frame(o, obs, row);
    o.actions.push_back(act[row].reshape(act.dim() == 1 ? std::vector<int64_t>{} : std::vector<int64_t>{-1}));
    if (!(step.terminated[row].item<bool>() || step.truncated[row].item<bool>())) continue;
    add_frame(o, step.final_obs, row);
    Episode e;
    e.actions = torch::stack(o.actions);
    e.frames.resize(static_cast<size_t>(views_));
    for (int v = 0; v < views_; ++v)
      if (o.complete[static_cast<size_t>(v)]) e.frames[static_cast<size_t>(v)] = torch::stack(o.frames[static_cast<size_t>(v)]);
    done.push_back(std::move(e));
    start(o);
  }
  return done;
}

}  // namespace mvrl
