#include "python/numpy_tensor.h"

#include <stdexcept>
#include <string>

namespace mvrl::python {

py::array tensor_to_numpy(const torch::Tensor& t_in) {
  torch::Tensor t = t_in.contiguous();
  if (!t.device().is_cpu()) throw std::invalid_argument("tensor_to_numpy: the tensor is not on the CPU");
  py::dtype dtype;
  switch (t.scalar_type()) {
    case torch::kFloat32: dtype = py::dtype::of<float>(); break;
    case torch::kFloat64: dtype = py::dtype::of<double>(); break;
    case torch::kInt64: dtype = py::dtype::of<int64_t>(); break;
    case torch::kUInt8: dtype = py::dtype::of<uint8_t>(); break;
    case torch::kBool: dtype = py::dtype("bool"); break;
    default: throw std::invalid_argument(std::string("tensor_to_numpy: no numpy type for ") + c10::toString(t.scalar_type()));
  }
  std::vector<py::ssize_t> shape, strides;
  for (int64_t d = 0; d < t.dim(); ++d) {
    shape.push_back(t.size(d));
    strides.push_back(t.stride(d) * static_cast<int64_t>(t.element_size()));
  }
  auto* owner = new torch::Tensor(t);
  py::capsule keep(owner, [](void* p) { delete static_cast<torch::Tensor*>(p); });
  return py::array(dtype, shape, strides, owner->data_ptr(), keep);
}

py::array_t<float> vec_to_numpy(const Vec& v, const std::vector<int64_t>& shape) {
  std::vector<py::ssize_t> dims(shape.begin(), shape.end());
  py::ssize_t n = 1;
  for (auto d : dims) n *= d;
  if (n != static_cast<py::ssize_t>(v.size()))
    throw std::logic_error("vec_to_numpy: " + std::to_string(v.size()) + " values for a shape of " + std::to_string(n));
  py::array_t<float> out(dims);
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

}  // namespace mvrl::python
