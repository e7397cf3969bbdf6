#include "algorithms/policy_export.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace mvrl {

std::string script_number(double x) {
  if (!std::isfinite(x)) throw std::invalid_argument("script_number: not finite");
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  std::string s = buf;
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

PolicyScript::PolicyScript(std::vector<Space> view_spaces, Space action_space)
    : view_spaces_(std::move(view_spaces)), action_space_(std::move(action_space)) {}

std::string PolicyScript::tensor(const std::string& name, const torch::Tensor& t) {
  for (const auto& b : buffers_)
    if (b.first == name) throw std::logic_error("PolicyScript: two buffers named " + name);
  buffers_.emplace_back(name, t.detach().to(torch::kCPU).clone().contiguous());
  return "self." + name;
}

std::string PolicyScript::let(const std::string& stem, const std::string& expression) {
  const std::string name = stem + std::to_string(locals_++);
  lines_.push_back(name + " = " + expression);
  return name;
}

std::string PolicyScript::linear(const std::string& name, torch::nn::LinearImpl& layer, const std::string& x) {
  const std::string w = tensor(name + "_w", layer.weight);
  if (!layer.bias.defined()) return let("h", "torch.linear(" + x + ", " + w + ")");
  return let("h", "torch.linear(" + x + ", " + w + ", " + tensor(name + "_b", layer.bias) + ")");
}

std::string PolicyScript::mlp(const std::string& name, MlpImpl& mlp, const std::string& x_in) {
  std::string x = x_in;
  const size_t n = mlp.layers->size();
  for (size_t i = 0; i < n; ++i) {
    x = linear(name + "_" + std::to_string(i), *mlp.layers->ptr<torch::nn::LinearImpl>(i), x);
    const bool is_output = mlp.options.out() > 0 && i + 1 == n;
    if (is_output && !mlp.options.activate_output()) continue;
    switch (mlp.options.activation()) {
      case Activation::kTanh: x = let("h", "torch.tanh(" + x + ")"); break;
      case Activation::kRelu: x = let("h", "torch.relu(" + x + ")"); break;
      case Activation::kElu: x = let("h", "torch.elu(" + x + ")"); break;
      case Activation::kIdentity: break;
    }
  }
  return x;
}

void PolicyScript::returns(const std::string& expression) {
  result_ = on_action_.empty() ? expression : let("action", expression);
  // A hook may add more (a state step), never another result.
  auto hooks = std::move(on_action_);
  on_action_.clear();
  for (auto& hook : hooks) hook(*this, result_);
}

void PolicyScript::on_action(std::function<void(PolicyScript&, const std::string& action)> hook) {
  on_action_.push_back(std::move(hook));
}

int PolicyScript::add_state(int64_t width) {
  state_widths_.push_back(width);
  state_out_.emplace_back();
  return static_cast<int>(state_widths_.size()) - 1;
}

std::string PolicyScript::state_in(int slot) const { return "state[" + std::to_string(slot) + "]"; }

void PolicyScript::set_state_out(int slot, const std::string& expression) {
  state_out_.at(static_cast<size_t>(slot)) = expression;
}

std::pair<std::string, std::string> PolicyScript::lstm_cell(const std::string& name, const torch::Tensor& w_ih,
                                                            const torch::Tensor& w_hh, const torch::Tensor& b_ih,
                                                            const torch::Tensor& b_hh, const std::string& x,
                                                            const std::string& h, const std::string& c) {
  // As ATen's LSTMCell on the CPU: linear_hh(h) + linear_ih(x), the gates in
  // the order i, f, g, o, c' = f c + i g, h' = o tanh(c').
  const std::string gates = let("gates", "torch.linear(" + h + ", " + tensor(name + "_w_hh", w_hh) + ", " +
                                             tensor(name + "_b_hh", b_hh) + ") + torch.linear(" + x + ", " +
                                             tensor(name + "_w_ih", w_ih) + ", " + tensor(name + "_b_ih", b_ih) + ")");
  const std::string g = let("g", gates + ".chunk(4, 1)");
  const std::string c2 =
      let("c", "torch.sigmoid(" + g + "[1]) * " + c + " + torch.sigmoid(" + g + "[0]) * torch.tanh(" + g + "[2])");
  const std::string h2 = let("h", "torch.sigmoid(" + g + "[3]) * torch.tanh(" + c2 + ")");
  return {h2, c2};
}

std::string PolicyScript::normalized(const std::string& name, const ObsNormalizerImpl& norm, const std::string& x) {
  // As ObsNormalizerImpl::normalize, with the scale computed the same way.
  const std::string mean = tensor(name + "_mean", norm.mean.to(torch::kFloat32));
  const std::string scale = tensor(name + "_scale", torch::sqrt(norm.var + norm.options.epsilon()).to(torch::kFloat32));
  const std::string clip = script_number(norm.options.clip());
  return let("x", "torch.clamp((" + x + " - " + mean + ") / " + scale + ", -" + clip + ", " + clip + ")");
}

std::string PolicyScript::adapted(const ObservationAdapter& adapter, const std::vector<std::string>& views) {
  switch (adapter.kind) {
    case ObservationAdapter::Kind::SingleView:
      return let("x", views.at(static_cast<size_t>(adapter.view)));
    case ObservationAdapter::Kind::Concat: {
      std::string parts;
      for (size_t j = 0; j < views.size(); ++j) parts += (j ? ", " : "") + views[j];
      if (adapter.indicator) parts += ", present.float()";
      return let("x", "torch.cat([" + parts + "], 1)");
    }
    case ObservationAdapter::Kind::Custom:
      break;
  }
  throw std::invalid_argument("a policy on a learned representation cannot be exported without it");
}

std::string PolicyScript::source() const {
  std::ostringstream s;
  if (!stateful()) {
    s << "def forward(self, views: List[Tensor], present: Tensor) -> Tensor:\n";
  } else {
    s << "def initial_state(self, n: int) -> List[Tensor]:\n    return [";
    for (size_t i = 0; i < state_widths_.size(); ++i) s << (i ? ", " : "") << "torch.zeros(n, " << state_widths_[i] << ")";
    s << "]\n\n";
    s << "def forward(self, views: List[Tensor], present: Tensor, state: List[Tensor]) -> Tuple[Tensor, List[Tensor]]:\n";
  }
  s << "    n = present.size(0)\n";
  for (const auto& l : lines_) s << "    " << l << "\n";
  if (!stateful()) {
    s << "    return " << result_ << "\n";
  } else {
    s << "    return (" << result_ << ", [";
    for (size_t i = 0; i < state_out_.size(); ++i) s << (i ? ", " : "") << state_out_[i];
    s << "])\n";
  }
  return s.str();
}

torch::jit::Module PolicyScript::module(const std::vector<std::string>& view_names) const {
  if (result_.empty()) throw std::logic_error("PolicyScript: the policy wrote no result");
  for (size_t i = 0; i < state_out_.size(); ++i)
    if (state_out_[i].empty()) throw std::logic_error("PolicyScript: state " + std::to_string(i) + " has no next value");
  torch::jit::Module m("mvrl_policy");
  for (const auto& [name, t] : buffers_) m.register_buffer(name, t);
  c10::List<std::string> names;
  for (const auto& v : view_names) names.push_back(v);
  m.register_attribute("view_names", c10::ListType::create(c10::StringType::get()), names);
  m.register_attribute("discrete_actions", c10::BoolType::get(), action_space_.is_discrete());
  m.register_attribute("stateful", c10::BoolType::get(), stateful());
  try {
    m.define(source());
  } catch (const std::exception& e) {
    throw std::logic_error(std::string("PolicyScript: the script does not compile: ") + e.what() + "\n" + source());
  }
  m.eval();
  return m;
}

void export_policy(Policy& policy, const std::vector<Space>& view_spaces, const Space& action_space,
                   const std::vector<std::string>& view_names, const std::string& file) {
  PolicyScript script(view_spaces, action_space);
  policy.to_script(script);
  torch::jit::Module m = script.module(view_names);
  try {
    m.save(file);
  } catch (const std::exception& e) {
    throw std::invalid_argument("cannot write " + file + ": " + e.what());
  }
}

}  // namespace mvrl
