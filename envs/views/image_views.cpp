#include "envs/views/image_views.h"

#include <cmath>
#include <stdexcept>

namespace mvrl {

std::string transform_name(ImageTransform t) {
  switch (t) {
    case ImageTransform::Identity: return "identity";
    case ImageTransform::Transpose: return "transpose";
    case ImageTransform::HSwap: return "hswap";
    case ImageTransform::Invert: return "invert";
    case ImageTransform::Mirror: return "mirror";
  }
  return "?";
}

void transformed_shape(ImageTransform t, int64_t, int64_t H, int64_t W, int64_t& oh, int64_t& ow) {
  oh = t == ImageTransform::Transpose ? W : H;
  ow = t == ImageTransform::Transpose ? H : W;
}

void transform_image(ImageTransform t, const float* in, float* out, int64_t C, int64_t H, int64_t W, float lo,
                     float hi) {
  const int64_t plane = H * W;
  for (int64_t c = 0; c < C; ++c) {
    const float* src = in + c * plane;
    float* dst = out + c * plane;
    switch (t) {
      case ImageTransform::Identity:
        for (int64_t k = 0; k < plane; ++k) dst[k] = src[k];
        break;
      case ImageTransform::Transpose:  // dst is [W][H]
        for (int64_t i = 0; i < W; ++i)
          for (int64_t j = 0; j < H; ++j) dst[i * H + j] = src[j * W + i];
        break;
      case ImageTransform::HSwap:
        for (int64_t i = 0; i < H; ++i)
          for (int64_t j = 0; j < W; ++j) dst[i * W + j] = src[i * W + (j + W / 2) % W];
        break;
      case ImageTransform::Invert:
        for (int64_t k = 0; k < plane; ++k) dst[k] = lo + hi - src[k];
        break;
      case ImageTransform::Mirror:
        for (int64_t i = 0; i < H; ++i)
          for (int64_t j = 0; j < W; ++j) dst[i * W + j] = src[i * W + (W - 1 - j)];
        break;
    }
  }
}

Space ImageTransformView::bind(const Space& input, const EnvSpec&) {
  const std::string name = type() + " view";
  if (input.is_discrete()) throw std::invalid_argument(name + " needs an image Box, got " + input.describe());
  if (input.shape.size() == 3) {
    c_ = input.shape[0], h_ = input.shape[1], w_ = input.shape[2];
  } else if (input.shape.size() == 2) {
    c_ = 1, h_ = input.shape[0], w_ = input.shape[1];
  } else {
    throw std::invalid_argument(name + " needs a [C, H, W] or [H, W] Box, got " + input.describe());
  }
  if (t_ == ImageTransform::Invert)
    for (size_t k = 0; k < input.low.size(); ++k)
      if (!std::isfinite(input.low[k]) || !std::isfinite(input.high[k]))
        throw std::invalid_argument(name + " needs finite bounds, got " + input.describe());
  low_ = input.low;
  high_ = input.high;
  // The bounds move with their elements (for Invert they stay where they are).
  const ImageTransform bounds_t = t_ == ImageTransform::Invert ? ImageTransform::Identity : t_;
  Vec lo(low_.size()), hi(high_.size());
  transform_image(bounds_t, low_.data(), lo.data(), c_, h_, w_);
  transform_image(bounds_t, high_.data(), hi.data(), c_, h_, w_);
  int64_t oh = 0, ow = 0;
  transformed_shape(t_, c_, h_, w_, oh, ow);
  std::vector<int64_t> shape = input.shape.size() == 3 ? std::vector<int64_t>{c_, oh, ow} : std::vector<int64_t>{oh, ow};
  return Space::box(shape, lo, hi);
}

void ImageTransformView::observe_into(const Vec& x, Rng&, Vec& y) {
  y.resize(x.size());
  if (t_ == ImageTransform::Invert) {
    for (size_t k = 0; k < x.size(); ++k) y[k] = low_[k] + high_[k] - x[k];
  } else {
    transform_image(t_, x.data(), y.data(), c_, h_, w_);
  }
}

}  // namespace mvrl
