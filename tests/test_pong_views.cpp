#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "envs/multi_view_env.h"
#include "envs/pong/pong_env.h"
#include "envs/registry.h"
#include "envs/views/pong_views.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

// A hand-built 1x2x3 image with distinct values:  0.0 0.1 0.2 / 0.3 0.4 0.5
const Vec kImage{0.0f, 0.1f, 0.2f, 0.3f, 0.4f, 0.5f};

Vec apply_view(ImageTransform t, const Vec& x, const std::vector<int64_t>& shape, Space* out_space = nullptr) {
  ImageTransformView v(t);
  const Space s = v.bind(Space::box(shape, 0.0f, 1.0f), EnvSpec{});
  if (out_space) *out_space = s;
  Rng rng(0);
  return v.observe(x, rng);
}

Vec gamma_o(const PongEnv& env) {
  std::vector<uint8_t> frame(pong::kFrameBytes);
  env.render_into(frame.data());
  Vec out(64 * 64);
  pong::preprocess(frame.data(), out.data());
  return out;
}

}  // namespace

TEST_CASE("pong views: each transform is pixel-exact on a hand-built frame", "[pong][views]") {
  Space s;
  REQUIRE(apply_view(ImageTransform::Transpose, kImage, {1, 2, 3}, &s) == Vec{0.0f, 0.3f, 0.1f, 0.4f, 0.2f, 0.5f});
  REQUIRE(s.shape == std::vector<int64_t>{1, 3, 2});
  REQUIRE(apply_view(ImageTransform::Mirror, kImage, {1, 2, 3}) == Vec{0.2f, 0.1f, 0.0f, 0.5f, 0.4f, 0.3f});
  // Halves [0, W/2) and [W/2, W) exchanged: odd width 3 -> right part (2 columns) first.
  REQUIRE(apply_view(ImageTransform::HSwap, kImage, {1, 2, 3}) == Vec{0.1f, 0.2f, 0.0f, 0.4f, 0.5f, 0.3f});
  REQUIRE(apply_view(ImageTransform::HSwap, Vec{1, 2, 3, 4}, {1, 1, 4}) == Vec{3, 4, 1, 2});
  REQUIRE(apply_view(ImageTransform::Invert, kImage, {1, 2, 3}) ==
          Vec{1.0f - 0.0f, 1.0f - 0.1f, 1.0f - 0.2f, 1.0f - 0.3f, 1.0f - 0.4f, 1.0f - 0.5f});
  // A 2-D Box works too, and two channels are transformed separately.
  REQUIRE(apply_view(ImageTransform::Mirror, Vec{1, 2, 3, 4}, {2, 2}) == Vec{2, 1, 4, 3});
  REQUIRE(apply_view(ImageTransform::Mirror, Vec{1, 2, 3, 4}, {2, 1, 2}) == Vec{2, 1, 4, 3});

  ImageTransformView bad(ImageTransform::Transpose);
  MVRL_REQUIRE_THROWS_CONTAINING(bad.bind(Space::box({4}, 0, 1), EnvSpec{}), "[C, H, W]");
  ImageTransformView unbounded(ImageTransform::Invert);
  MVRL_REQUIRE_THROWS_CONTAINING(unbounded.bind(Space::box({1, 2, 2}, -kInf, kInf), EnvSpec{}), "finite bounds");
}

TEST_CASE("pong views: transpose is the paper's rotate clockwise then flip, mirror a flip", "[pong][views]") {
  cv::Mat img(64, 64, CV_32F);
  cv::randu(img, 0.0f, 1.0f);
  const Vec x(img.begin<float>(), img.end<float>());
  cv::Mat rotated, expected_t, expected_m;
  cv::rotate(img, rotated, cv::ROTATE_90_CLOCKWISE);
  cv::flip(rotated, expected_t, 1);
  cv::flip(img, expected_m, 1);
  REQUIRE(apply_view(ImageTransform::Transpose, x, {1, 64, 64}) == Vec(expected_t.begin<float>(), expected_t.end<float>()));
  REQUIRE(apply_view(ImageTransform::Mirror, x, {1, 64, 64}) == Vec(expected_m.begin<float>(), expected_m.end<float>()));
}

TEST_CASE("pong views: Γo keeps the ball and both paddles, and nothing else", "[pong][views]") {
  PongOptions o;
  o.noop_max = 0;
  PongEnv env(o);
  env.reset(1);
  pong::GameState& s = env.game().mutable_state();
  s.ball_visible = true;
  s.ball_x = 80;
  s.ball_y = 100;
  s.cpu_y = 60;
  s.player_score = 13;  // the score board is cropped away
  s.paddle_pot = pong::PongGame::kPotMax;
  s.player_y = pong::paddle_y_for_pot(s.paddle_pot);  // 186: half under the bottom wall
  const Vec g = gamma_o(env);
  auto at = [&](int r, int c) { return g[static_cast<size_t>(r * 64 + c)]; };
  auto region_max = [&](int r0, int r1, int c0, int c1) {
    float m = 0;
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) m = std::max(m, at(r, c));
    return m;
  };
  for (float v : g) REQUIRE((v >= 0.0f && v <= 1.0f));
  // Ball: rows 100..103 -> subsampled rows 33, 34 -> output rows 26, 27; column 80 -> 40 -> 32.
  REQUIRE(region_max(26, 27, 31, 33) >= 0.5f);
  // CPU paddle: columns 16..19 -> 8, 9 -> output 6, 7; rows 60..75 -> output 10..16.
  REQUIRE(region_max(11, 15, 6, 7) == 1.0f);
  // Player paddle: columns 140..143 -> 70, 71 -> output 56, 57; visible rows 186..193 -> output 60..63.
  REQUIRE(region_max(61, 63, 56, 57) >= 0.5f);
  double elsewhere = 0;
  for (int r = 0; r < 64; ++r)
    for (int c = 0; c < 64; ++c) {
      const bool ball = r >= 25 && r <= 28 && c >= 31 && c <= 33;
      const bool cpu = r >= 9 && r <= 17 && c >= 5 && c <= 8;
      const bool player = r >= 59 && c >= 55 && c <= 58;
      if (!ball && !cpu && !player) elsewhere += at(r, c);
    }
  REQUIRE(elsewhere == 0.0);
}

TEST_CASE("pong views: Γo's resize is OpenCV's INTER_AREA", "[pong][views]") {
  PongEnv env;
  env.reset(2);
  for (int t = 0; t < 30; ++t) env.step({static_cast<float>(t % 6)});
  std::vector<uint8_t> frame(pong::kFrameBytes);
  env.render_into(frame.data());
  cv::Mat bin(80, 80, CV_32F);
  for (int i = 0; i < 80; ++i)
    for (int j = 0; j < 80; ++j) {
      const uint8_t* p = &frame[static_cast<size_t>(((35 + 2 * i) * 160 + 2 * j) * 3)];
      bin.at<float>(i, j) = (p[0] == 144 && p[1] == 72 && p[2] == 17) ? 0.0f : 1.0f;
    }
  cv::Mat expected;
  cv::resize(bin, expected, cv::Size(64, 64), 0, 0, cv::INTER_AREA);
  Vec got(64 * 64);
  pong::preprocess(frame.data(), got.data());
  for (int k = 0; k < 64 * 64; ++k) REQUIRE(got[static_cast<size_t>(k)] == Approx(expected.at<float>(k / 64, k % 64)).margin(1e-6));
}

TEST_CASE("pong views: the five paper views in a MultiViewEnv, raw or preprocessed base", "[pong][views]") {
  auto make = [](const std::string& obs) {
    json views = json::array();
    for (const auto& [name, type] : pong::paper_view_types({"all"})) views.push_back({{"name", name}, {"type", type}});
    json j = {{"name", "pong"}, {"options", {{"obs", obs}}}, {"views", views}};
    ConfigReader r(j, "env");
    return make_multi_view_env(read_env_config(r));
  };
  auto raw = make("raw");
  auto pre = make("preprocessed");
  REQUIRE(raw->num_views() == 5);
  REQUIRE(raw->view_names() == pong::paper_view_names());
  for (const auto& sp : raw->view_spaces()) REQUIRE(sp.shape == std::vector<int64_t>{1, 64, 64});
  MultiViewObs a = raw->reset(3), b = pre->reset(3);
  for (int t = 0; t < 50; ++t) {
    REQUIRE(a.views == b.views);
    const Vec& o = a.views[0];
    for (int j = 1; j < 5; ++j) {
      Vec expected(o.size());
      transform_image(pong::paper_view_transform(pong::paper_view_names()[static_cast<size_t>(j)]), o.data(),
                      expected.data(), 1, 64, 64);
      REQUIRE(a.views[static_cast<size_t>(j)] == expected);
    }
    const Vec act{static_cast<float>(t % 6)};
    a = raw->step(act).obs;
    b = pre->step(act).obs;
  }
  MVRL_REQUIRE_THROWS_CONTAINING(pong::paper_view_transform("sideways"), "known: original");
  json bad = {{"name", "cartpole"}, {"views", {{{"name", "x"}, {"type", "pong_mirror"}}}}};
  ConfigReader r(bad, "env");
  MVRL_REQUIRE_THROWS_CONTAINING(read_env_config(r), "pong_preprocess view needs the Pong frame");
}
