#include "algorithms/episode_video.h"

#include <cstdio>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/rng.h"
#include "envs/frames.h"

namespace mvrl {
namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// One env's observation as the batch of one a Policy acts on.
VecObs batch_of_one(const MultiViewObs& o, const MultiViewEnv& env) {
  VecObs out;
  for (size_t j = 0; j < o.views.size(); ++j) {
    std::vector<int64_t> shape{1};
    const auto& s = env.view_spaces()[j].shape;
    shape.insert(shape.end(), s.begin(), s.end());
    out.views.push_back(torch::from_blob(const_cast<float*>(o.views[j].data()), shape, torch::kFloat32).clone());
  }
  out.present = torch::from_blob(const_cast<uint8_t*>(o.present.data()), {1, static_cast<int64_t>(o.present.size())},
                                 torch::kUInt8).clone();
  out.active = torch::full({1}, static_cast<int64_t>(o.active), torch::kInt64);
  return out;
}

}  // namespace

EpisodeVideo record_episode(Policy& policy, const EnvConfig& env, const ViewSchedule& schedule, uint64_t seed,
                            const EpisodeVideoOptions& options, bool deterministic) {
  if (!options.video_file.empty() && !ends_with(options.video_file, ".avi") && !ends_with(options.video_file, ".mp4"))
    throw std::invalid_argument("video: " + options.video_file + " must end in .avi or .mp4");
  // Env `env_index` of evaluate()'s VecEnv, stepped directly so the last frame shows the end.
  if (options.env_index < 0) throw std::invalid_argument("video: env_index must be >= 0");
  std::unique_ptr<MultiViewEnv> e = make_multi_view_env(env, schedule);
  MultiViewObs obs = e->reset(derive_seed(seed, static_cast<uint64_t>(options.env_index)));
  torch::NoGradGuard no_grad;
  policy.episode_start(torch::ones({1}, torch::kBool));

  cv::VideoWriter video;
  const bool mp4 = ends_with(options.video_file, ".mp4");
  // For a PNG of the middle step, frames are kept PNG-encoded (about 1/20 of
  // their size) until the episode's length is known.
  std::vector<std::vector<uchar>> encoded;
  cv::Mat chosen;
  EpisodeVideo result;
  auto draw = [&](const MultiViewObs& o, int64_t step, double ret) {
    const cv::Mat raw = e->env().render();
    if (raw.empty()) throw std::invalid_argument("video: env \"" + env.name + "\" cannot render");
    char text[160];
    std::snprintf(text, sizeof text, "%s  step %lld  return %.1f", options.caption.c_str(),
                  static_cast<long long>(step), ret);
    const cv::Mat frame = frame_with_views(raw, o, *e, text);
    if (!options.video_file.empty()) {
      if (!video.isOpened()) {
        const int fourcc = mp4 ? cv::VideoWriter::fourcc('m', 'p', '4', 'v') : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
        if (!video.open(options.video_file, fourcc, options.fps, frame.size()))
          throw std::invalid_argument("video: OpenCV cannot write " + options.video_file + (mp4 ? " (try .avi)" : ""));
      }
      video.write(frame);
    }
    if (!options.png_file.empty()) {
      if (options.png_step < 0) {
        encoded.emplace_back();
        cv::imencode(".png", frame, encoded.back());
      } else if (step <= options.png_step) {
        chosen = frame.clone();  // ends as the requested step, or the last one of a shorter episode
      }
    }
  };
  draw(obs, 0, 0.0);
  while (true) {
    const torch::Tensor action = policy.act(batch_of_one(obs, *e), deterministic).to(torch::kFloat32).contiguous();
    MultiViewStep s = e->step(Vec(action.data_ptr<float>(), action.data_ptr<float>() + action.numel()));
    result.ret += s.reward;
    ++result.length;
    obs = std::move(s.obs);
    draw(obs, result.length, result.ret);
    if (s.terminated || s.truncated) break;
  }
  if (!options.png_file.empty()) {
    if (options.png_step < 0) chosen = cv::imdecode(encoded[static_cast<size_t>(result.length / 2)], cv::IMREAD_COLOR);
    if (!cv::imwrite(options.png_file, chosen)) throw std::invalid_argument("frame: cannot write " + options.png_file);
  }
  return result;
}

}  // namespace mvrl
