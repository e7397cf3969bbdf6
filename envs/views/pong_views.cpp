#include "envs/views/pong_views.h"

#include <array>
#include <stdexcept>

#include "envs/pong/game.h"

namespace mvrl {
namespace pong {

namespace {

// Area resize 80 -> 64 as OpenCV's INTER_AREA computes it: output pixel o
// averages the input interval [1.25 o, 1.25 (o + 1)), which always touches
// exactly two input pixels. Separable, so one table serves rows and columns.
struct AreaTap {
  int first;
  float w0, w1;  // weights of pixels first and first + 1
};

const std::array<AreaTap, kPreprocessedSize>& area_taps() {
  static const std::array<AreaTap, kPreprocessedSize> taps = [] {
    std::array<AreaTap, kPreprocessedSize> t{};
    const double scale = static_cast<double>(kSubsampled) / kPreprocessedSize;  // 1.25
    for (int o = 0; o < kPreprocessedSize; ++o) {
      const double a = o * scale, b = (o + 1) * scale;
      const int first = static_cast<int>(a);
      const double w0 = (std::min<double>(first + 1, b) - a) / scale;
      t[static_cast<size_t>(o)] = {first, static_cast<float>(w0), static_cast<float>(1.0 - w0)};
    }
    return t;
  }();
  return taps;
}

template <typename Pixel>
void preprocess_impl(const Pixel* rgb, float* out) {
  // Binarise every second pixel of the crop: rows 35, 37, ..., 193; columns 0, 2, ..., 158.
  float bin[kSubsampled][kSubsampled];
  for (int i = 0; i < kSubsampled; ++i) {
    const Pixel* row = rgb + static_cast<size_t>((kCropTop + 2 * i) * kWidth * kChannels);
    for (int j = 0; j < kSubsampled; ++j) {
      const Pixel* p = row + 2 * j * kChannels;
      const bool background = p[0] == kBackground.r && p[1] == kBackground.g && p[2] == kBackground.b;
      bin[i][j] = background ? 0.0f : 1.0f;
    }
  }
  const auto& taps = area_taps();
  float rows[kPreprocessedSize][kSubsampled];  // vertical pass
  for (int o = 0; o < kPreprocessedSize; ++o) {
    const AreaTap& t = taps[static_cast<size_t>(o)];
    for (int j = 0; j < kSubsampled; ++j) rows[o][j] = t.w0 * bin[t.first][j] + t.w1 * bin[t.first + 1][j];
  }
  for (int o = 0; o < kPreprocessedSize; ++o)
    for (int q = 0; q < kPreprocessedSize; ++q) {
      const AreaTap& t = taps[static_cast<size_t>(q)];
      out[o * kPreprocessedSize + q] = t.w0 * rows[o][t.first] + t.w1 * rows[o][t.first + 1];
    }
}

}  // namespace

void preprocess(const uint8_t* rgb, float* out) { preprocess_impl(rgb, out); }
void preprocess(const float* rgb, float* out) { preprocess_impl(rgb, out); }

const std::vector<std::string>& paper_view_names() {
  static const std::vector<std::string> names = {"original", "transposed", "hswapped", "inverse", "mirror"};
  return names;
}

ImageTransform paper_view_transform(const std::string& name) {
  static const std::map<std::string, ImageTransform> m = {{"original", ImageTransform::Identity},
                                                          {"transposed", ImageTransform::Transpose},
                                                          {"hswapped", ImageTransform::HSwap},
                                                          {"inverse", ImageTransform::Invert},
                                                          {"mirror", ImageTransform::Mirror}};
  auto it = m.find(name);
  if (it == m.end())
    throw std::invalid_argument("unknown Pong view \"" + name +
                                "\" (known: original, transposed, hswapped, inverse, mirror)");
  return it->second;
}

std::vector<std::pair<std::string, std::string>> paper_view_types(const std::vector<std::string>& names) {
  std::vector<std::string> list = names;
  if (list.size() == 1 && list[0] == "all") list = paper_view_names();
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& n : list) out.emplace_back(n, make_pong_view(paper_view_transform(n))->type());
  return out;
}

}  // namespace pong

Space PongPreprocessView::bind(const Space& input, const EnvSpec&) {
  const std::vector<int64_t> raw{pong::kHeight, pong::kWidth, pong::kChannels};
  const std::vector<int64_t> done{1, pong::kPreprocessedSize, pong::kPreprocessedSize};
  if (input.is_discrete() || (input.shape != raw && input.shape != done))
    throw std::invalid_argument("pong_preprocess view needs the Pong frame Box(210, 160, 3) or Box(1, 64, 64), got " +
                                input.describe());
  already_preprocessed_ = input.shape == done;
  return Space::box(done, 0.0f, 1.0f);
}

Vec PongPreprocessView::observe(const Vec& x, Rng&) {
  if (already_preprocessed_) return x;
  Vec y(static_cast<size_t>(pong::kPreprocessedSize * pong::kPreprocessedSize));
  pong::preprocess(x.data(), y.data());
  return y;
}

std::unique_ptr<View> make_pong_view(ImageTransform t) {
  std::vector<std::unique_ptr<View>> parts;
  parts.push_back(std::make_unique<PongPreprocessView>());
  if (t == ImageTransform::Identity) return std::move(parts.front());
  parts.push_back(std::make_unique<ImageTransformView>(t));
  const char* type = t == ImageTransform::Transpose ? "pong_transposed"
                     : t == ImageTransform::HSwap   ? "pong_hswapped"
                     : t == ImageTransform::Invert  ? "pong_inverse"
                                                    : "pong_mirror";
  return std::make_unique<ComposeView>(std::move(parts), type);
}

void add_image_view_factories(std::map<std::string, ViewFactory>& r) {
  for (ImageTransform t : {ImageTransform::Transpose, ImageTransform::HSwap, ImageTransform::Invert,
                           ImageTransform::Mirror}) {
    r["image_" + transform_name(t)] = [t](ConfigReader&) { return std::make_unique<ImageTransformView>(t); };
    r[make_pong_view(t)->type()] = [t](ConfigReader&) { return make_pong_view(t); };
  }
  r["pong_preprocess"] = [](ConfigReader&) { return std::make_unique<PongPreprocessView>(); };
}

}  // namespace mvrl
