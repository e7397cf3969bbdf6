#include "algorithms/multi_view_model/analysis.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/run_dir.h"
#include "models/conv_vae.h"
#include "models/mlp_vae.h"

namespace mvrl {

torch::Tensor flatten_sequences(const torch::Tensor& f) {
  TORCH_CHECK(f.dim() == 5, "flatten_sequences: expected [B, T, C, H, W], got ", f.sizes());
  return f.reshape({-1, f.size(2), f.size(3), f.size(4)});
}

std::vector<double> to_doubles(const torch::Tensor& t) {
  const auto c = t.detach().cpu().to(torch::kDouble).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

torch::Tensor mean_log_variance(ViewModel& view, const torch::Tensor& obs) {
  torch::NoGradGuard no_grad;
  return (2.0 * view.encode(obs).log_std).mean(0);
}

torch::Tensor mean_abs_mean_gap(ViewModel& a, const torch::Tensor& obs_a, ViewModel& b, const torch::Tensor& obs_b) {
  torch::NoGradGuard no_grad;
  TORCH_CHECK(obs_a.size(0) == obs_b.size(0), "mean_abs_mean_gap: ", obs_a.size(0), " and ", obs_b.size(0),
              " observations are not paired");
  return (a.encode(obs_a).mean - b.encode(obs_b).mean).abs().mean(0);
}

std::vector<int64_t> low_variance_dims(const torch::Tensor& log_variance, double threshold) {
  const auto lv = log_variance.detach().cpu().to(torch::kDouble).contiguous();
  std::vector<int64_t> out;
  for (int64_t k = 0; k < lv.numel(); ++k)
    if (lv[k].item<double>() < threshold) out.push_back(k);
  return out;
}

std::vector<int64_t> intersect(const std::vector<int64_t>& a, const std::vector<int64_t>& b) {
  std::vector<int64_t> out;
  for (int64_t k : a)
    if (std::find(b.begin(), b.end(), k) != b.end()) out.push_back(k);
  return out;
}

double jaccard(const std::vector<int64_t>& a, const std::vector<int64_t>& b) {
  const size_t both = intersect(a, b).size();
  const size_t either = a.size() + b.size() - both;
  return either == 0 ? 1.0 : static_cast<double>(both) / static_cast<double>(either);
}

torch::Tensor decoder_weight_mass(torch::nn::Module& view) {
  torch::NoGradGuard no_grad;
  if (auto* conv = dynamic_cast<ConvVAEImpl*>(&view)) return conv->decoder_input->weight.abs().sum(0);  // [1024, K]
  // An MLP VAE: the first parameter of the decoder whose input width is K.
  if (auto* mlp = dynamic_cast<MlpVAEImpl*>(&view)) {
    for (const auto& item : mlp->named_parameters())
      if (item.key().find("decoder") != std::string::npos && item.value().dim() == 2 &&
          item.value().size(1) == mlp->latent_dim())
        return item.value().abs().sum(0);
  }
  throw std::invalid_argument("decoder_weight_mass: not a ConvVAE or MlpVAE");
}

torch::Tensor decoder_sensitivity(ViewModel& view, const torch::Tensor& z, double eps) {
  torch::NoGradGuard no_grad;
  const int64_t k = z.size(1);
  std::vector<torch::Tensor> out;
  for (int64_t d = 0; d < k; ++d) {
    auto step = torch::zeros_like(z);
    step.select(1, d).fill_(eps);
    const auto diff = (view.reconstruct(z + step) - view.reconstruct(z - step)) / (2 * eps);
    out.push_back(diff.abs().mean());
  }
  return torch::stack(out);
}

void write_frame_grid(const std::string& file, const std::vector<torch::Tensor>& rows,
                      const std::vector<std::string>& labels, int scale, const std::string& title) {
  TORCH_CHECK(!rows.empty() && rows.size() == labels.size(), "write_frame_grid: ", rows.size(), " rows and ",
              labels.size(), " labels");
  const int64_t n = rows[0].size(0), h = rows[0].size(2), w = rows[0].size(3);
  const int gap = 4, label_w = 190, top = title.empty() ? gap : 24;
  const int cell_h = static_cast<int>(h) * scale, cell_w = static_cast<int>(w) * scale;
  cv::Mat canvas(top + static_cast<int>(rows.size()) * (cell_h + gap), label_w + static_cast<int>(n) * (cell_w + gap),
                 CV_8UC1, cv::Scalar(64));
  if (!title.empty())
    cv::putText(canvas, title, {gap, 17}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255), 1, cv::LINE_AA);
  for (size_t r = 0; r < rows.size(); ++r) {
    const auto frames = rows[r].detach().cpu().to(torch::kFloat).clamp(0, 1).contiguous();
    TORCH_CHECK(frames.dim() == 4 && frames.size(0) == n && frames.size(1) == 1 && frames.size(2) == h &&
                    frames.size(3) == w,
                "write_frame_grid: row ", r, " is ", frames.sizes(), ", expected [", n, ", 1, ", h, ", ", w, "]");
    const int y = top + static_cast<int>(r) * (cell_h + gap);
    cv::putText(canvas, labels[r], {gap, y + cell_h / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(255), 1,
                cv::LINE_AA);
    for (int64_t i = 0; i < n; ++i) {
      const auto img = (frames[i][0] * 255).round().to(torch::kUInt8).contiguous();
      cv::Mat m(static_cast<int>(h), static_cast<int>(w), CV_8UC1, const_cast<uint8_t*>(img.data_ptr<uint8_t>()));
      cv::Mat big;
      cv::resize(m, big, {cell_w, cell_h}, 0, 0, cv::INTER_NEAREST);
      big.copyTo(canvas(cv::Rect(label_w + static_cast<int>(i) * (cell_w + gap), y, cell_w, cell_h)));
    }
  }
  const auto parent = std::filesystem::path(file).parent_path();
  if (!parent.empty()) make_dirs(parent.string());
  if (!cv::imwrite(file, canvas)) throw std::runtime_error("write_frame_grid: cannot write " + file);
}

}  // namespace mvrl
