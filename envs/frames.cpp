#include "envs/frames.h"

#include <algorithm>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace mvrl {

bool is_image_view(const Space& s) {
  return !s.is_discrete() && s.shape.size() == 3 && (s.shape[0] == 1 || s.shape[0] == 3);
}

cv::Mat frame_with_views(const cv::Mat& raw_rgb, const MultiViewObs& obs, const MultiViewEnv& env,
                         const std::string& caption, int view_scale) {
  const int gap = 8, label = 22, caption_h = caption.empty() ? 0 : 24;
  int width = gap + raw_rgb.cols + gap, height = raw_rgb.rows;
  for (const auto& s : env.view_spaces())
    if (is_image_view(s)) {
      width += static_cast<int>(s.shape[2]) * view_scale + gap;
      height = std::max(height, static_cast<int>(s.shape[1]) * view_scale);
    }
  cv::Mat canvas(caption_h + label + height + gap, width, CV_8UC3, cv::Scalar(48, 48, 48));
  const int top = caption_h + label;
  cv::Mat raw_bgr;
  cv::cvtColor(raw_rgb, raw_bgr, cv::COLOR_RGB2BGR);
  raw_bgr.copyTo(canvas(cv::Rect(gap, top, raw_rgb.cols, raw_rgb.rows)));
  auto text = [&](const std::string& t, int x, int y, double size) {
    cv::putText(canvas, t, {x, y}, cv::FONT_HERSHEY_SIMPLEX, size, cv::Scalar(235, 235, 235), 1, cv::LINE_AA);
  };
  if (!caption.empty()) text(caption, gap, caption_h - 6, 0.5);
  text("raw " + std::to_string(raw_rgb.rows) + "x" + std::to_string(raw_rgb.cols), gap, top - 7, 0.45);
  int x = gap + raw_rgb.cols + gap;
  for (int j = 0; j < env.num_views(); ++j) {
    const auto& s = env.view_spaces()[static_cast<size_t>(j)];
    if (!is_image_view(s)) continue;
    const int c = static_cast<int>(s.shape[0]), h = static_cast<int>(s.shape[1]), w = static_cast<int>(s.shape[2]);
    // [C, H, W] floats -> H x W x C bytes.
    const float* p = obs.views[static_cast<size_t>(j)].data();
    std::vector<cv::Mat> planes;
    for (int k = 0; k < c; ++k) planes.emplace_back(h, w, CV_32F, const_cast<float*>(p + static_cast<size_t>(k) * h * w));
    cv::Mat v, v8, big, big3;
    cv::merge(planes, v);
    v.convertTo(v8, CV_8U, 255.0);
    cv::resize(v8, big, cv::Size(w * view_scale, h * view_scale), 0, 0, cv::INTER_NEAREST);
    if (c == 1) cv::cvtColor(big, big3, cv::COLOR_GRAY2BGR);
    else cv::cvtColor(big, big3, cv::COLOR_RGB2BGR);
    big3.copyTo(canvas(cv::Rect(x, top, big3.cols, big3.rows)));
    std::string name = env.view_names()[static_cast<size_t>(j)];
    if (!obs.present.empty() && !obs.present[static_cast<size_t>(j)]) name += " (absent)";
    text(name, x, top - 7, 0.45);
    x += big3.cols + gap;
  }
  return canvas;
}

}  // namespace mvrl
