// Pixel rearrangements of an image observation [C, H, W] (a 2-D [H, W] Box
// counts as C = 1): the transforms behind the paper's Pong views (appendix
// C.1), usable on any image view. Each is exact: it moves or reflects values,
// it never interpolates.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "envs/view.h"

namespace mvrl {

enum class ImageTransform {
  Identity,
  Transpose,  // rotate 90 degrees clockwise, then flip left-right: out[c][i][j] = in[c][j][i]
  HSwap,      // split at the vertical centre line and swap the halves: out[., j] = in[., (j + W/2) mod W]
  Invert,     // low + high - x per element (1 - x on [0, 1]): background and objects swap colours
  Mirror,     // left-right flip: out[., j] = in[., W - 1 - j]
};

std::string transform_name(ImageTransform t);  // "identity", "transpose", "hswap", "invert", "mirror"

// Output shape of `t` on [C, H, W] (Transpose gives [C, W, H]).
void transformed_shape(ImageTransform t, int64_t C, int64_t H, int64_t W, int64_t& oh, int64_t& ow);

// out = t(in) on a [C, H, W] image; for Invert, lo and hi are the value range
// (per image, which is what Γc needs). `out` must not alias `in`.
void transform_image(ImageTransform t, const float* in, float* out, int64_t C, int64_t H, int64_t W,
                     float lo = 0.0f, float hi = 1.0f);

// A View applying one transform to an image Box. Invert needs finite bounds
// and reflects each element within its own bounds.
class ImageTransformView : public InPlaceView {
 public:
  explicit ImageTransformView(ImageTransform t) : t_(t) {}
  std::string type() const override { return "image_" + transform_name(t_); }
  Space bind(const Space& input, const EnvSpec& env) override;
  void observe_into(const Vec& input, Rng& rng, Vec& out) override;
  std::unique_ptr<View> clone() const override { return std::make_unique<ImageTransformView>(*this); }

 private:
  ImageTransform t_;
  int64_t c_ = 1, h_ = 0, w_ = 0;
  Vec low_, high_;
};

}  // namespace mvrl
