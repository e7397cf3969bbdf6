// mvrl._mvrl.Env and mvrl._mvrl.VecEnv: the C++ multi-view env and the
// vectorised env behind a thin layer of numpy conversions. The Gymnasium
// shape of the API (spaces, dict observations, info) is built in Python
// (python/mvrl/__init__.py) on top of these.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "core/cli.h"
#include "core/config.h"
#include "envs/registry.h"
#include "envs/vec_env.h"
#include "python/numpy_tensor.h"

namespace mvrl::python {
namespace {

// An "env" section as JSON text -> the parsed section and its resolved form.
struct ParsedEnv {
  EnvConfig config;
  std::string resolved;
};

ParsedEnv parse_env_section(const std::string& text) {
  const json section = parse_json_strict(text, "the env config");
  ConfigReader r(section, "env");
  ParsedEnv p;
  p.config = read_env_config(r);
  p.resolved = r.resolved().dump();
  return p;
}

py::dict space_dict(const Space& s) {
  py::dict d;
  d["kind"] = s.is_discrete() ? "discrete" : "box";
  d["shape"] = py::tuple(py::cast(s.shape));
  d["n"] = s.n;
  if (!s.is_discrete()) {
    d["low"] = vec_to_numpy(s.low, s.shape);
    d["high"] = vec_to_numpy(s.high, s.shape);
  }
  return d;
}

py::dict spec_dict(const EnvSpec& s) {
  py::dict d;
  d["id"] = s.id;
  d["max_episode_steps"] = s.max_episode_steps;
  d["reward_threshold"] = s.reward_threshold;
  d["obs_mean"] = vec_to_numpy(s.obs_mean, {static_cast<int64_t>(s.obs_mean.size())});
  d["obs_std"] = vec_to_numpy(s.obs_std, {static_cast<int64_t>(s.obs_std.size())});
  return d;
}

py::list view_space_list(const std::vector<Space>& spaces) {
  py::list out;
  for (const auto& s : spaces) out.append(space_dict(s));
  return out;
}

py::array_t<uint8_t> present_array(const std::vector<uint8_t>& present) {
  py::array_t<uint8_t> out(static_cast<py::ssize_t>(present.size()));
  std::copy(present.begin(), present.end(), out.mutable_data());
  return out;
}

py::list view_arrays(const MultiViewEnv& env, const MultiViewObs& o) {
  py::list out;
  for (size_t j = 0; j < o.views.size(); ++j) out.append(vec_to_numpy(o.views[j], env.view_spaces()[j].shape));
  return out;
}

py::object render_array(const cv::Mat& frame) {
  if (frame.empty()) return py::none();
  if (frame.depth() != CV_8U || (frame.channels() != 3 && frame.channels() != 1))
    throw std::logic_error("render(): the env drew a frame that is not 8-bit RGB or grey");
  cv::Mat m = frame.isContinuous() ? frame : frame.clone();
  std::vector<py::ssize_t> shape{m.rows, m.cols};
  if (m.channels() == 3) shape.push_back(3);
  py::array_t<uint8_t> out(shape);
  std::memcpy(out.mutable_data(), m.data, m.total() * m.elemSize());
  return std::move(out);
}

class PyEnv {
 public:
  explicit PyEnv(const std::string& section) : parsed_(parse_env_section(section)) {
    env_ = make_multi_view_env(parsed_.config);
  }

  py::tuple reset(std::optional<uint64_t> seed) { return observation(env_->reset(seed)); }

  py::tuple step(const py::array_t<float, py::array::c_style | py::array::forcecast>& action) {
    MultiViewStep s = env_->step(Vec(action.data(), action.data() + action.size()));
    py::dict info;
    for (const auto& [k, v] : s.info) info[py::str(k)] = v;
    return py::make_tuple(view_arrays(*env_, s.obs), s.reward, s.terminated, s.truncated, info,
                          present_array(s.obs.present), s.obs.active);
  }

  py::array_t<double> state() const {
    const std::vector<double> s = env_->env().state();
    py::array_t<double> out(static_cast<py::ssize_t>(s.size()));
    std::copy(s.begin(), s.end(), out.mutable_data());
    return out;
  }

  py::object render() const { return render_array(env_->env().render()); }
  std::string save_state() const { return env_->save_state().dump(); }
  void load_state(const std::string& s) { env_->load_state(parse_json_strict(s, "the saved env state")); }
  const std::string& config() const { return parsed_.resolved; }
  py::list view_spaces() const { return view_space_list(env_->view_spaces()); }
  py::dict action_space() const { return space_dict(env_->action_space()); }
  py::dict spec() const { return spec_dict(env_->spec()); }
  const std::vector<std::string>& view_names() const { return env_->view_names(); }
  int64_t elapsed_steps() const { return env_->env().elapsed_steps(); }

 private:
  py::tuple observation(const MultiViewObs& o) const {
    return py::make_tuple(view_arrays(*env_, o), present_array(o.present), o.active);
  }

  ParsedEnv parsed_;
  std::unique_ptr<MultiViewEnv> env_;
};

py::list tensor_list(const std::vector<torch::Tensor>& ts) {
  py::list out;
  for (const auto& t : ts) out.append(tensor_to_numpy(t));
  return out;
}

class PyVecEnv {
 public:
  PyVecEnv(const std::string& section, int num_envs, int threads) : parsed_(parse_env_section(section)) {
    if (num_envs < 1) throw std::invalid_argument("num_envs must be at least 1, got " + std::to_string(num_envs));
    if (threads < 1) throw std::invalid_argument("threads must be at least 1, got " + std::to_string(threads));
    const EnvConfig config = parsed_.config;
    vec_ = std::make_unique<VecEnv>([config] { return make_multi_view_env(config); }, num_envs, threads);
  }

  py::tuple reset(std::optional<uint64_t> seed, int64_t first_index) {
    VecObs o;
    {
      py::gil_scoped_release unlocked;
      o = vec_->reset(seed, first_index);
    }
    return py::make_tuple(tensor_list(o.views), tensor_to_numpy(o.present), tensor_to_numpy(o.active));
  }

  py::tuple step(const py::array_t<float, py::array::c_style | py::array::forcecast>& actions) {
    std::vector<int64_t> shape(actions.shape(), actions.shape() + actions.ndim());
    // The numpy buffer outlives the call (the argument holds it), so a view of it is enough.
    torch::Tensor a = torch::from_blob(const_cast<float*>(actions.data()), shape, torch::kFloat32);
    VecStep s;
    {
      py::gil_scoped_release unlocked;
      s = vec_->step(a);
    }
    const int64_t n = vec_->num_envs();
    py::array_t<double> ep_return(n), ep_length(n);
    py::array_t<bool> ended(n), ep_truncated(n);
    std::fill(ep_return.mutable_data(), ep_return.mutable_data() + n, std::nan(""));
    std::fill(ep_length.mutable_data(), ep_length.mutable_data() + n, 0.0);
    std::fill(ended.mutable_data(), ended.mutable_data() + n, false);
    std::fill(ep_truncated.mutable_data(), ep_truncated.mutable_data() + n, false);
    for (const auto& e : s.episodes) {
      ep_return.mutable_data()[e.env] = e.ret;
      ep_length.mutable_data()[e.env] = static_cast<double>(e.length);
      ended.mutable_data()[e.env] = true;
      ep_truncated.mutable_data()[e.env] = e.truncated;
    }
    py::dict episodes;
    episodes["ended"] = ended;
    episodes["return"] = ep_return;
    episodes["length"] = ep_length;
    episodes["truncated"] = ep_truncated;
    return py::make_tuple(tensor_list(s.obs.views), tensor_to_numpy(s.reward), tensor_to_numpy(s.terminated),
                          tensor_to_numpy(s.truncated), tensor_to_numpy(s.obs.present),
                          tensor_to_numpy(s.obs.active), tensor_list(s.final_obs.views), episodes);
  }

  std::string save_state() const { return vec_->save_state().dump(); }
  void load_state(const std::string& s) { vec_->load_state(parse_json_strict(s, "the saved vec env state")); }
  const std::string& config() const { return parsed_.resolved; }
  int num_envs() const { return vec_->num_envs(); }
  py::list view_spaces() const { return view_space_list(vec_->view_spaces()); }
  py::dict action_space() const { return space_dict(vec_->action_space()); }
  py::dict spec() const { return spec_dict(vec_->spec()); }
  const std::vector<std::string>& view_names() const { return vec_->view_names(); }

 private:
  ParsedEnv parsed_;
  std::unique_ptr<VecEnv> vec_;
};

}  // namespace

void bind_envs(py::module_& m) {
  m.def("env_names", &env_names, "The names mvrl.make() accepts.");
  m.def("load_config", [](const std::string& file) { return load_config_file(file).dump(); },
        "A config file with its \"extends\" resolved, as JSON text (raises ConfigError naming the file and key).",
        py::arg("file"));
  m.def("derive_seed", [](uint64_t seed, uint64_t stream) { return derive_seed(seed, stream); },
        "The seed of stream `stream` under `seed` (VecEnv env i is reset with derive_seed(seed, i)).",
        py::arg("seed"), py::arg("stream"));

  py::class_<PyEnv>(m, "Env", "One multi-view env (use mvrl.make).")
      .def(py::init<const std::string&>(), py::arg("section_json"))
      .def("reset", &PyEnv::reset, py::arg("seed") = py::none())
      .def("step", &PyEnv::step, py::arg("action"))
      .def("state", &PyEnv::state)
      .def("render", &PyEnv::render)
      .def("save_state", &PyEnv::save_state)
      .def("load_state", &PyEnv::load_state, py::arg("state_json"))
      .def("config", &PyEnv::config)
      .def("view_spaces", &PyEnv::view_spaces)
      .def("action_space", &PyEnv::action_space)
      .def("spec", &PyEnv::spec)
      .def("view_names", &PyEnv::view_names)
      .def("elapsed_steps", &PyEnv::elapsed_steps);

  py::class_<PyVecEnv>(m, "VecEnv", "N copies of one multi-view env stepped in C++ threads (use mvrl.make_vec).")
      .def(py::init<const std::string&, int, int>(), py::arg("section_json"), py::arg("num_envs"),
           py::arg("threads") = 1)
      .def("reset", &PyVecEnv::reset, py::arg("seed") = py::none(), py::arg("first_index") = 0)
      .def("step", &PyVecEnv::step, py::arg("actions"))
      .def("save_state", &PyVecEnv::save_state)
      .def("load_state", &PyVecEnv::load_state, py::arg("state_json"))
      .def("config", &PyVecEnv::config)
      .def("num_envs", &PyVecEnv::num_envs)
      .def("view_spaces", &PyVecEnv::view_spaces)
      .def("action_space", &PyVecEnv::action_space)
      .def("spec", &PyVecEnv::spec)
      .def("view_names", &PyVecEnv::view_names);
}

}  // namespace mvrl::python
