#include "envs/views/pong_views.h"

#include <array>
#include <cstring>
#include <stdexcept>

#include "envs/pong/game.h"

namespace mvrl {
namespace pong {

namespace {

// Area resize 80 -> 64 as OpenCV's INTER_AREA computes it: output pixel o
// averages the input interval [1.25 o, 1.25 (o + 1)), which always touches
// exactly two input pixels, with weights in fifths (4+1, 3+2, 2+3, 1+4).
// Separable, so one table serves rows and columns; in integers, every Γo
// value is exactly k / 25.
struct AreaTap {
  int first;
  int w0, w1;  // weights of pixels first and first + 1, in fifths
};

const std::array<AreaTap, kPreprocessedSize>& area_taps() {
  static_assert(kSubsampled * 4 == kPreprocessedSize * 5, "the taps assume a 5:4 resize");
  static const std::array<AreaTap, kPreprocessedSize> taps = [] {
    std::array<AreaTap, kPreprocessedSize> t{};
    for (int o = 0; o < kPreprocessedSize; ++o) {
      // In quarter-pixels the interval is [5 o, 5 o + 5); pixel i is [4 i, 4 i + 4).
      const int a = 5 * o, first = a / 4, w0 = 4 * (first + 1) - a;  // quarters inside pixel `first`
      t[static_cast<size_t>(o)] = {first, w0, 5 - w0};  // quarters of overlap = fifths of weight
    }
    return t;
  }();
  return taps;
}

const std::array<float, 26>& twenty_fifths() {
  static const std::array<float, 26> v = [] {
    std::array<float, 26> a{};
    for (int k = 0; k <= 25; ++k) a[static_cast<size_t>(k)] = static_cast<float>(k) / 25.0f;
    return a;
  }();
  return v;
}

bool is_object(const float* p) { return p[0] != kBackground.r || p[1] != kBackground.g || p[2] != kBackground.b; }

bool is_object(const uint8_t* p) {
  // One 4-byte load and compare instead of three (the 4th byte, the next
  // pixel's red, is masked off; the crop never ends at the frame's last byte).
  uint32_t v;
  std::memcpy(&v, p, 4);
  constexpr uint32_t background = kBackground.r | kBackground.g << 8 | kBackground.b << 16;
  return (v & 0x00ffffffu) != background;  // little-endian, as the dataset format
}

template <typename Pixel>
void preprocess_impl(const Pixel* rgb, float* out) {
  // Binarise every second pixel of the crop: rows 35, 37, ..., 193; columns 0, 2, ..., 158.
  uint8_t bin[kSubsampled][kSubsampled];
  for (int i = 0; i < kSubsampled; ++i) {
    const Pixel* row = rgb + static_cast<size_t>((kCropTop + 2 * i) * kWidth * kChannels);
    for (int j = 0; j < kSubsampled; ++j) bin[i][j] = is_object(row + 2 * j * kChannels) ? 1 : 0;
  }
  const auto& taps = area_taps();
  uint8_t rows[kPreprocessedSize][kSubsampled];  // vertical pass, in fifths
  for (int o = 0; o < kPreprocessedSize; ++o) {
    const AreaTap& t = taps[static_cast<size_t>(o)];
    for (int j = 0; j < kSubsampled; ++j)
      rows[o][j] = static_cast<uint8_t>(t.w0 * bin[t.first][j] + t.w1 * bin[t.first + 1][j]);
  }
  const auto& value = twenty_fifths();
  for (int o = 0; o < kPreprocessedSize; ++o)
    for (int q = 0; q < kPreprocessedSize; ++q) {
      const AreaTap& t = taps[static_cast<size_t>(q)];
      out[o * kPreprocessedSize + q] = value[static_cast<size_t>(t.w0 * rows[o][t.first] + t.w1 * rows[o][t.first + 1])];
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

void PongPreprocessView::observe_into(const Vec& x, Rng&, Vec& y) {
  if (already_preprocessed_) {
    y.assign(x.begin(), x.end());
    return;
  }
  y.resize(static_cast<size_t>(pong::kPreprocessedSize * pong::kPreprocessedSize));
  pong::preprocess(x.data(), y.data());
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
