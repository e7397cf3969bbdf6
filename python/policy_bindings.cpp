// mvrl._mvrl.Policy: a trained policy-learning run's policy, acting on
// numpy observations (the Python side is mvrl.load_policy).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>

#include "algorithms/trained_run.h"
#include "core/runtime.h"
#include "python/numpy_tensor.h"

namespace mvrl::python {
namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

torch::Tensor copy_to_tensor(const FloatArray& a) {
  std::vector<int64_t> shape(a.shape(), a.shape() + a.ndim());
  return torch::from_blob(const_cast<float*>(a.data()), shape, torch::kFloat32).clone();
}

class PyPolicy {
 public:
  PyPolicy(const std::string& run_dir, const std::string& checkpoint, int threads) {
    if (threads < 1) throw std::invalid_argument("threads must be at least 1, got " + std::to_string(threads));
    init_runtime(threads, "cpu");
    run_ = load_trained_run(run_dir, checkpoint);
  }

  // views: one float32 array [N, *shape] per view; present uint8 [N, V]; active int64 [N].
  py::array act(const py::list& views, const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& present,
                const py::array_t<int64_t, py::array::c_style | py::array::forcecast>& active, int view,
                bool deterministic) {
    check_view(view);
    VecObs o;
    for (const auto& v : views) o.views.push_back(copy_to_tensor(v.cast<FloatArray>()));
    if (static_cast<int>(o.views.size()) != static_cast<int>(run_.env.view_names.size()))
      throw std::invalid_argument("act: expected " + std::to_string(run_.env.view_names.size()) +
                                  " views' observations, got " + std::to_string(o.views.size()));
    o.present = torch::from_blob(const_cast<uint8_t*>(present.data()), {present.shape(0), present.shape(1)},
                                 torch::kUInt8).clone();
    o.active = torch::from_blob(const_cast<int64_t*>(active.data()), {active.shape(0)}, torch::kInt64).clone();
    torch::Tensor a;
    {
      py::gil_scoped_release unlocked;
      torch::NoGradGuard no_grad;
      a = run_.trainer->policy_for_view(view).act(o, deterministic);
    }
    return tensor_to_numpy(a.to(torch::kCPU));
  }

  void episode_start(int view, const py::array_t<bool, py::array::c_style | py::array::forcecast>& starts) {
    check_view(view);
    torch::Tensor s = torch::from_blob(const_cast<bool*>(starts.data()), {starts.shape(0)}, torch::kBool).clone();
    run_.trainer->policy_for_view(view).episode_start(s);
  }

  // The schedule the experiment tests `view` with, as the configs write it.
  std::string eval_schedule(int view) const {
    check_view(view);
    const ViewSchedule s = run_.trainer->eval_schedule(view);
    json j;
    if (s.kind == ViewSchedule::Kind::Fixed) j = {{"mode", "fixed"}, {"view", s.fixed_view}};
    else if (s.kind == ViewSchedule::Kind::All) j = {{"mode", "all"}};
    else throw std::logic_error("eval_schedule: the method tests with a schedule the Python module cannot describe");
    return j.dump();
  }

  std::string config() const { return run_.config.dump(); }
  const std::string& method() const { return run_.method; }
  uint64_t seed() const { return run_.seed; }
  const std::string& checkpoint() const { return run_.checkpoint; }
  const std::string& run_dir() const { return run_.dir; }
  int64_t interactions() const { return run_.trainer->interactions(); }

 private:
  void check_view(int view) const {
    const int n = static_cast<int>(run_.env.view_names.size());
    if (view < 0 || view >= n)
      throw std::invalid_argument("view " + std::to_string(view) + " is not one of the run's " + std::to_string(n) +
                                  " views");
  }

  TrainedRun run_;
};

}  // namespace

void bind_policy(py::module_& m) {
  m.def("find_run_dir",
        [](const std::string& path, const std::string& method, std::optional<uint64_t> seed) {
          return find_run_dir(path, method, seed);
        },
        "The method/seed run directory under an experiment's run directory.", py::arg("path"),
        py::arg("method") = "", py::arg("seed") = py::none());
  py::class_<PyPolicy>(m, "Policy", "A trained run's policy (use mvrl.load_policy).")
      .def(py::init<const std::string&, const std::string&, int>(), py::arg("run_dir"), py::arg("checkpoint") = "",
           py::arg("threads") = 1)
      .def("act", &PyPolicy::act, py::arg("views"), py::arg("present"), py::arg("active"), py::arg("view"),
           py::arg("deterministic") = true)
      .def("episode_start", &PyPolicy::episode_start, py::arg("view"), py::arg("starts"))
      .def("eval_schedule", &PyPolicy::eval_schedule, py::arg("view"))
      .def("config", &PyPolicy::config)
      .def("method", &PyPolicy::method)
      .def("seed", &PyPolicy::seed)
      .def("checkpoint", &PyPolicy::checkpoint)
      .def("run_dir", &PyPolicy::run_dir)
      .def("interactions", &PyPolicy::interactions);
}

}  // namespace mvrl::python
