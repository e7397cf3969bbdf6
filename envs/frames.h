// Pictures of a multi-view env for people to look at: the env's render()
// with every image view beside it, each panel labelled, and a caption.
// Used by `mvrl_env frames` and by the evaluation videos of trained agents.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

#include "envs/multi_view_env.h"

namespace mvrl {

// BGR (for cv::imwrite and cv::VideoWriter). `raw_rgb` is what the env
// rendered; views shaped [1, H, W] or [3, H, W] (values in [0, 1]) are drawn
// beside it at `view_scale`, others are left out. With an empty caption the
// picture has only the panels' labels.
cv::Mat frame_with_views(const cv::Mat& raw_rgb, const MultiViewObs& obs, const MultiViewEnv& env,
                         const std::string& caption = "", int view_scale = 3);

// Whether frame_with_views draws view j (an image view).
bool is_image_view(const Space& space);

}  // namespace mvrl
