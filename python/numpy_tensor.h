// Arrays between mvrl and numpy. Tensors are handed over without a copy:
// the numpy array keeps the tensor (and so its memory) alive.
#pragma once

#include <pybind11/numpy.h>
#include <torch/types.h>

#include "envs/space.h"

namespace mvrl::python {

namespace py = pybind11;

// Zero-copy view of a CPU tensor (float32/64, int64, uint8, bool).
py::array tensor_to_numpy(const torch::Tensor& t);
// A copy of `v`, shaped `shape` (whose product must be v.size()).
py::array_t<float> vec_to_numpy(const Vec& v, const std::vector<int64_t>& shape);

}  // namespace mvrl::python
