// The compiled half of the Python package `mvrl` (python/mvrl/ is the other).
#include <pybind11/pybind11.h>

#include "core/config.h"

namespace py = pybind11;

namespace mvrl::python {
void bind_envs(py::module_& m);
void bind_policy(py::module_& m);
}

PYBIND11_MODULE(_mvrl, m) {
  m.doc() = "mvrl's C++ core: multi-view envs, the vectorised env and trained policies (the API is python/mvrl/__init__.py)";
  // A bad config names its JSON path; Python sees it as a ValueError.
  py::register_exception<mvrl::ConfigError>(m, "ConfigError", PyExc_ValueError);
  mvrl::python::bind_envs(m);
  mvrl::python::bind_policy(m);
}
