// The paper's Pong views (appendix C.1, shared/specs/multi_view_model.md):
//   Γo  "pong_preprocess": crop rows 35..194, binarise (background 0,
//       anything else 1), keep every second pixel (80x80), resize to 64x64
//       by area averaging; [1, 64, 64] in [0, 1].
//   Γt  "pong_transposed", Γh "pong_hswapped", Γc "pong_inverse",
//   Γm  "pong_mirror": Γo followed by the image transform of image_views.h.
// Each accepts the env's raw frame {210, 160, 3} or, when the env already
// delivers Γo (PongOptions::obs = "preprocessed"), that [1, 64, 64] frame.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "envs/view.h"
#include "envs/views/image_views.h"

namespace mvrl {
namespace pong {

constexpr int kPreprocessedSize = 64;
constexpr int kCropTop = 35, kCropBottom = 195;  // rows [35, 195): the playfield without the score
constexpr int kSubsampled = 80;                   // (195 - 35) / 2 = 160 / 2

// Γo of a raw RGB frame [210][160][3] into out[64 * 64].
void preprocess(const uint8_t* rgb, float* out);
void preprocess(const float* rgb, float* out);  // the same frame as floats 0..255 (an Env observation)

// The view names of the paper, in its order, and the transform each applies
// to Γo: original, transposed, hswapped, inverse, mirror.
const std::vector<std::string>& paper_view_names();
ImageTransform paper_view_transform(const std::string& name);  // throws naming the known names
// View config objects ({"name", "type"}) for those names; {"all"} = every one.
std::vector<std::pair<std::string, std::string>> paper_view_types(const std::vector<std::string>& names);

}  // namespace pong

class PongPreprocessView : public InPlaceView {
 public:
  std::string type() const override { return "pong_preprocess"; }
  Space bind(const Space& input, const EnvSpec& env) override;
  void observe_into(const Vec& input, Rng& rng, Vec& out) override;
  std::unique_ptr<View> clone() const override { return std::make_unique<PongPreprocessView>(*this); }

 private:
  bool already_preprocessed_ = false;
};

// Γo followed by `t` (Identity = Γo itself), named by its paper view type.
std::unique_ptr<View> make_pong_view(ImageTransform t);

// The image and Pong view factories, for the view registry (envs/view.cpp).
void add_image_view_factories(std::map<std::string, ViewFactory>& registry);

}  // namespace mvrl
