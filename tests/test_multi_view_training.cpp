// A tiny multi-view model trained on synthetic two-view data: a hidden point
// in the plane moved by four discrete actions, seen as a vector (view 0) and
// as a fixed linear transform of that vector (view 1). The views share only
// the memory (the dynamics) and the alignment term; if they learn one latent
// state, view 0's latent rendered by view 1's decoder is view 1's observation.
#include <cmath>

#include "algorithms/gradient_step.h"
#include "algorithms/multi_view_model/losses.h"
#include "models/multi_view_model.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

struct TwoViewBatch {
  torch::Tensor view0, view1, actions;  // [B, L+1, 4], [B, L+1, 4], int64 [B, L]
};

TwoViewBatch synthetic_batch(int64_t batch, int64_t length, const torch::Tensor& embed,
                             const torch::Tensor& transform) {
  const auto steps = torch::tensor({{0.4, 0.0}, {-0.4, 0.0}, {0.0, 0.4}, {0.0, -0.4}});
  const auto actions = torch::randint(0, 4, {batch, length}, torch::kInt64);
  std::vector<torch::Tensor> points{torch::randn({batch, 2})};
  for (int64_t t = 0; t < length; ++t) points.push_back(points.back() + steps.index_select(0, actions.select(1, t)));
  const auto hidden = torch::stack(points, 1);  // [B, L+1, 2]
  const auto view0 = hidden.matmul(embed);      // [B, L+1, 4]
  return {view0, view0.matmul(transform), actions};
}

}  // namespace

TEST_CASE("multi-view model: training on two synthetic views makes cross-view reconstruction work",
          "[multi_view_model][training]") {
  torch::manual_seed(11);
  const auto embed = torch::randn({2, 4}) / std::sqrt(2.0);
  // A well-conditioned fixed transform: a random rotation times a diagonal scale.
  const auto rotation = std::get<0>(torch::linalg_qr(torch::randn({4, 4})));
  const auto transform = rotation.matmul(torch::diag(torch::tensor({1.5, 1.0, 0.8, 1.2})));
  MultiViewModel model(MultiViewModelOptions({ViewSpec::vector_view(4, {32}), ViewSpec::vector_view(4, {32})}, 4,
                                             /*discrete=*/true)
                           .latent_dim(2)
                           .memory_hidden(32));
  MultiViewLossOptions options;
  options.free_bits_per_dim = 0.0;  // a 2-d latent with no slack to give away
  const double alignment_weight = 0.5;
  FrozenReference reference(*model->view_module(0));
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(3e-3));

  torch::manual_seed(12);
  const auto test = synthetic_batch(256, 1, embed, transform);
  const auto cross_error = [&] {
    return transformation_loss(*model, 1, test.view0.select(1, 0), test.view1.select(1, 0)).item<double>();
  };
  const double untrained = cross_error();
  for (int iteration = 0; iteration < 600; ++iteration) {
    const auto b = synthetic_batch(32, 6, embed, transform);
    auto loss = reconstruction_loss(*model, 0, b.view0, options).total +
                reconstruction_loss(*model, 1, b.view1, options).total +
                prediction_loss(*model, 0, b.view0, b.actions, options).total +
                prediction_loss(*model, 1, b.view1, b.actions, options).total;
    const auto q1 = model->encode(1, b.view1.reshape({-1, 4}));
    const auto q_ref = reference.encode(b.view0.reshape({-1, 4}));
    loss = loss + alignment_weight * alignment_loss(q1, q_ref, options.alignment_alpha, options.alignment_beta);
    gradient_step(adam, loss, model->parameters(), GradientClip{1.0, 0.0});
    reference.refresh(*model->view_module(0));
  }
  const double trained = cross_error();
  INFO("cross-view squared error: untrained " << untrained << ", trained " << trained);
  REQUIRE(trained < 0.25 * untrained);
}
