#include "algorithms/gradient_step.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

torch::nn::Sequential make_net() {
  torch::manual_seed(7);
  return torch::nn::Sequential(torch::nn::Linear(3, 8), torch::nn::Tanh(), torch::nn::Linear(8, 2));
}

}  // namespace

TEST_CASE("gradient_step: the flat-buffer Adam follows torch's Adam, clipping included", "[gradient_step]") {
  auto a = make_net(), b = make_net();
  torch::optim::Adam ref(a->parameters(), torch::optim::AdamOptions(1e-2).eps(1e-5));
  FlatAdam flat(b->parameters(), FlatAdamOptions{1e-2, 0.9, 0.999, 1e-5});
  torch::manual_seed(1);
  for (int i = 0; i < 25; ++i) {
    const auto x = torch::randn({16, 3}) * 3, y = torch::randn({16, 2});
    const double na = gradient_step(ref, (a->forward(x) - y).pow(2).sum(), a->parameters(), GradientClip{0.5, 0.0});
    const double nb = gradient_step(flat, (b->forward(x) - y).pow(2).sum(), GradientClip{0.5, 0.0});
    REQUIRE(nb == Approx(na).epsilon(1e-4));  // the norm before clipping
  }
  const auto pa = a->parameters(), pb = b->parameters();
  for (size_t i = 0; i < pa.size(); ++i) REQUIRE(torch::allclose(pa[i], pb[i], 1e-4, 1e-5));
  REQUIRE(flat.steps() == 25);
}

TEST_CASE("gradient_step: a parameter the loss does not reach stays where it is", "[gradient_step]") {
  // Adam with zero-filled (not undefined) gradients would move b on its momentum in the second step.
  const auto a = torch::ones({2}, torch::requires_grad()), b = torch::ones({2}, torch::requires_grad());
  torch::optim::Adam adam({a, b}, torch::optim::AdamOptions(0.1));
  gradient_step(adam, (a * a).sum() + (b * b).sum(), {a, b}, GradientClip{});
  const auto a1 = a.detach().clone(), b1 = b.detach().clone();
  gradient_step(adam, (a * a).sum(), {a, b}, GradientClip{});
  REQUIRE_FALSE(torch::equal(a.detach(), a1));
  REQUIRE(torch::equal(b.detach(), b1));
  REQUIRE_FALSE(b.grad().defined());
  // The same through the several-optimiser form.
  torch::optim::Adam adam_b({b}, torch::optim::AdamOptions(0.1));
  gradient_step({OptimizerPart{&adam_b, {b}, GradientClip{}}}, (b * b).sum());
  const auto b2 = b.detach().clone();
  torch::optim::Adam adam_a({a}, torch::optim::AdamOptions(0.1));
  gradient_step({OptimizerPart{&adam_a, {a}, GradientClip{}}, OptimizerPart{&adam_b, {b}, GradientClip{}}},
                (a * a).sum());
  REQUIRE(torch::equal(b.detach(), b2));
}

TEST_CASE("gradient_step: a non-finite loss stops with a clear error", "[gradient_step]") {
  auto net = make_net();
  FlatAdam flat(net->parameters(), FlatAdamOptions{});
  const auto before = net->parameters()[0].clone();
  const auto loss = net->forward(torch::randn({2, 3})).sum() * std::numeric_limits<float>::infinity();
  MVRL_REQUIRE_THROWS_CONTAINING(gradient_step(flat, loss, GradientClip{}), "non-finite loss");
  REQUIRE(torch::equal(net->parameters()[0], before));
}

TEST_CASE("gradient_step: flat Adam state round trips through a checkpoint", "[gradient_step]") {
  const std::string f = mvrl_test::temp_dir("flat_adam") + "/ckpt.pt";
  auto a = make_net();
  FlatAdam fa(a->parameters(), FlatAdamOptions{1e-2, 0.9, 0.999, 1e-8});
  const auto x = torch::randn({4, 3});
  for (int i = 0; i < 3; ++i) gradient_step(fa, a->forward(x).pow(2).sum(), GradientClip{});
  CheckpointWriter w("test");
  w.add_module("net", *a);
  fa.save(w, "opt");
  w.save(f);
  auto b = make_net();
  FlatAdam fb(b->parameters(), FlatAdamOptions{});
  CheckpointReader r(f);
  r.load_module("net", *b);
  fb.load(r, "opt");
  REQUIRE(fb.lr() == Approx(1e-2));
  gradient_step(fa, a->forward(x).pow(2).sum(), GradientClip{});
  gradient_step(fb, b->forward(x).pow(2).sum(), GradientClip{});
  for (size_t i = 0; i < a->parameters().size(); ++i) REQUIRE(torch::allclose(a->parameters()[i], b->parameters()[i]));
}

TEST_CASE("gradient_step: flat Adam takes over a torch Adam's moments, and finds gradients a torch optimiser reset",
          "[gradient_step]") {
  // A checkpoint of torch's Adam (the multi-view learner's before the flat
  // ones) continues as the flat Adam: the next steps are torch's.
  auto a = make_net(), b = make_net();
  torch::optim::Adam ref(a->parameters(), torch::optim::AdamOptions(1e-2));
  torch::optim::Adam old(b->parameters(), torch::optim::AdamOptions(1e-2));
  const auto x = torch::randn({8, 3});
  for (int i = 0; i < 3; ++i) {
    gradient_step(ref, a->forward(x).pow(2).sum(), a->parameters(), GradientClip{});
    gradient_step(old, b->forward(x).pow(2).sum(), b->parameters(), GradientClip{});
  }
  FlatAdam flat(b->parameters(), FlatAdamOptions{1e-2, 0.9, 0.999, 1e-8});
  flat.load_torch_adam_state(old);
  REQUIRE(flat.steps() == 3);
  for (int i = 0; i < 3; ++i) {
    gradient_step(ref, a->forward(x).pow(2).sum(), a->parameters(), GradientClip{});
    gradient_step(flat, b->forward(x).pow(2).sum(), GradientClip{});
  }
  for (size_t i = 0; i < a->parameters().size(); ++i)
    REQUIRE(torch::allclose(a->parameters()[i], b->parameters()[i], 1e-5, 1e-7));
  // A torch optimiser over the same parameters resets their gradients
  // (MV-PT's correspondence steps); the flat Adam's next step still reads
  // the new backward's gradient, not a stale or zero buffer.
  gradient_step(old, b->forward(x).pow(2).sum(), b->parameters(), GradientClip{});
  for (const auto& p : b->parameters()) p.mutable_grad().reset();
  const double norm = gradient_step(flat, b->forward(x).pow(2).sum(), GradientClip{});
  REQUIRE(norm > 0);
  // Several flat parts, one backward.
  auto c = make_net();
  const auto cp = c->parameters();
  FlatAdam first({cp[0], cp[1]}, FlatAdamOptions{}), second({cp[2], cp[3]}, FlatAdamOptions{});
  const auto before = cp[3].detach().clone();
  const auto norms = gradient_step({FlatAdamPart{&first, GradientClip{}}, FlatAdamPart{&second, GradientClip{0.0, 1e-3}}},
                                   c->forward(x).pow(2).sum());
  REQUIRE(norms.size() == 2);
  REQUIRE(norms[0] > 0);
  REQUIRE(norms[1] > 0);
  // The second part clips its values to 1e-3, so Adam's first step moves each of its weights by lr.
  REQUIRE(torch::allclose((cp[3].detach() - before).abs(), torch::full_like(before, 3e-4), 1e-3, 1e-7));
}
