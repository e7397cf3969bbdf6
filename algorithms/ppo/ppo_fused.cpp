#include "algorithms/ppo/ppo_fused.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace mvrl {

namespace {
constexpr double kLog2Pi = 1.8378770664093453;

std::vector<torch::nn::Linear> linear_layers(const Mlp& mlp) {
  std::vector<torch::nn::Linear> out;
  for (size_t i = 0; i < mlp->layers->size(); ++i)
    out.push_back(torch::nn::Linear(mlp->layers->ptr<torch::nn::LinearImpl>(i)));
  return out;
}
// A float [B] tensor read in place, whatever its stride.
struct Column {
  Column(const torch::Tensor& t, int64_t rows) : data(t.data_ptr<float>()), stride(t.stride(0)) {
    TORCH_CHECK(t.dim() == 1 && t.size(0) == rows, "FusedPpo: expected [", rows, "] got ", t.sizes());
  }
  float operator[](int64_t i) const { return data[i * stride]; }
  const float* data;
  int64_t stride;
};

// Eigen's vectorised rational tanh (a few ulp): measured 3 ns per element
// for LibTorch's Sleef tanh on this machine, ~10 for glibc's scalar one,
// and it was a quarter of a CleanRL-sized PPO run.
void tanh_in_place(float* x, int64_t n) {
  Eigen::Map<Eigen::ArrayXf> a(x, n);
  a = a.tanh();
}

// A hidden layer's activation, in place (the rollout's and the update's).
void activate(bool relu, float* y, int64_t n) {
  if (relu)
    for (int64_t k = 0; k < n; ++k) y[k] = std::max(y[k], 0.f);
  else
    tanh_in_place(y, n);
}

// y [rows, width] = b + x [rows, in] W^T, with W^T given as [in, width]:
// the rollout's forward pass for a few envs, matrix-vector work that a BLAS
// call's overhead would dominate. 16 outputs at a time are accumulated in
// registers from rows of W^T (so the compiler vectorises without
// reassociating sums).
void dense_rows_generic(const float* x, int64_t rows, int64_t in, const float* wt, const float* b, int64_t width,
                        float* y) {
  constexpr int64_t kBlock = 16;
  for (int64_t r = 0; r < rows; ++r, x += in, y += width) {
    int64_t k0 = 0;
    for (; k0 + kBlock <= width; k0 += kBlock) {
      float acc[kBlock];
      for (int64_t k = 0; k < kBlock; ++k) acc[k] = b[k0 + k];
      for (int64_t i = 0; i < in; ++i) {
        const float xi = x[i];
        const float* wi = wt + i * width + k0;
        for (int64_t k = 0; k < kBlock; ++k) acc[k] += xi * wi[k];
      }
      for (int64_t k = 0; k < kBlock; ++k) y[k0 + k] = acc[k];
    }
    for (int64_t k = k0; k < width; ++k) {
      float acc = b[k];
      for (int64_t i = 0; i < in; ++i) acc += x[i] * wt[i * width + k];
      y[k] = acc;
    }
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
// The same with AVX2 + FMA, R rows at a time so that each load of W^T serves
// R rows (4 rows x 16 outputs = 8 accumulator registers). Written with
// intrinsics: GCC's auto-vectoriser turned the plain-loop form of this
// block into code 5x slower than the one-row loop. 7x the generic kernel on
// 4 x 64 x 64 here.
template <int R>
__attribute__((target("avx2,fma"), always_inline)) inline void dense_block_avx2(const float* x, int64_t in,
                                                                                const float* wt, const float* b,
                                                                                int64_t width, float* y) {
  int64_t k0 = 0;
  for (; k0 + 16 <= width; k0 += 16) {
    __m256 lo[R], hi[R];
    const __m256 b0 = _mm256_loadu_ps(b + k0), b1 = _mm256_loadu_ps(b + k0 + 8);
    for (int r = 0; r < R; ++r) lo[r] = b0, hi[r] = b1;
    for (int64_t i = 0; i < in; ++i) {
      const __m256 w0 = _mm256_loadu_ps(wt + i * width + k0), w1 = _mm256_loadu_ps(wt + i * width + k0 + 8);
      for (int r = 0; r < R; ++r) {
        const __m256 xi = _mm256_broadcast_ss(x + r * in + i);
        lo[r] = _mm256_fmadd_ps(xi, w0, lo[r]);
        hi[r] = _mm256_fmadd_ps(xi, w1, hi[r]);
      }
    }
    for (int r = 0; r < R; ++r) {
      _mm256_storeu_ps(y + r * width + k0, lo[r]);
      _mm256_storeu_ps(y + r * width + k0 + 8, hi[r]);
    }
  }
  for (int r = 0; r < R; ++r)
    for (int64_t k = k0; k < width; ++k) {
      float acc = b[k];
      for (int64_t i = 0; i < in; ++i) acc += x[r * in + i] * wt[i * width + k];
      y[r * width + k] = acc;
    }
}

__attribute__((target("avx2,fma"))) void dense_rows_avx2(const float* x, int64_t rows, int64_t in, const float* wt,
                                                         const float* b, int64_t width, float* y) {
  int64_t r = 0;
  for (; r + 4 <= rows; r += 4) dense_block_avx2<4>(x + r * in, in, wt, b, width, y + r * width);
  for (; r < rows; ++r) dense_block_avx2<1>(x + r * in, in, wt, b, width, y + r * width);
}
#endif

// The build targets plain x86-64; the AVX2 kernel is chosen where the CPU has it.
void dense_rows(const float* x, int64_t rows, int64_t in, const float* wt, const float* b, int64_t width, float* y) {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2) return dense_rows_avx2(x, rows, in, wt, b, width, y);
#endif
  dense_rows_generic(x, rows, in, wt, b, width, y);
}

// Layers too thin for a BLAS call to pay for itself (the observation's few
// inputs, a head of a few outputs): their products in plain loops, each
// inner loop over contiguous memory so that it vectorises. A BLAS call on
// these shapes was mostly its fixed cost.
constexpr int64_t kThin = 8;
bool is_thin(int64_t in, int64_t out) { return in <= kThin || out <= kThin; }

// y [B, out] = b + x [B, in] W^T for a layer of few outputs (W [out, in]):
// dot products with 8 partial sums.
void thin_out_forward(const float* x, int64_t B, int64_t in, const float* w, const float* b, int64_t out, float* y) {
  for (int64_t r = 0; r < B; ++r)
    for (int64_t o = 0; o < out; ++o) {
      const float* xr = x + r * in;
      const float* wo = w + o * in;
      float part[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      int64_t i = 0;
      for (; i + 8 <= in; i += 8)
        for (int k = 0; k < 8; ++k) part[k] += xr[i + k] * wo[i + k];
      float acc = b[o];
      for (int k = 0; k < 8; ++k) acc += part[k];
      for (; i < in; ++i) acc += xr[i] * wo[i];
      y[r * out + o] = acc;
    }
}

// gw [out, in] = d^T a and gb [out] = column sums of d, for d [B, out] and
// a [B, in], when the layer is thin: accumulated row by row, along
// whichever of in and out is the wider (scratch holds [in, out] then).
void thin_weight_grads(const float* d, const float* a, int64_t B, int64_t in, int64_t out, float* gw, float* gb,
                       std::vector<float>& scratch) {
  std::fill(gb, gb + out, 0.f);
  for (int64_t r = 0; r < B; ++r)
    for (int64_t o = 0; o < out; ++o) gb[o] += d[r * out + o];
  if (out <= in) {
    std::fill(gw, gw + out * in, 0.f);
    for (int64_t r = 0; r < B; ++r)
      for (int64_t o = 0; o < out; ++o) {
        const float dro = d[r * out + o];
        const float* ar = a + r * in;
        float* g = gw + o * in;
        for (int64_t i = 0; i < in; ++i) g[i] += dro * ar[i];
      }
    return;
  }
  scratch.assign(static_cast<size_t>(in * out), 0.f);  // [in, out]
  for (int64_t r = 0; r < B; ++r)
    for (int64_t i = 0; i < in; ++i) {
      const float ari = a[r * in + i];
      const float* dr = d + r * out;
      float* g = scratch.data() + i * out;
      for (int64_t o = 0; o < out; ++o) g[o] += ari * dr[o];
    }
  for (int64_t o = 0; o < out; ++o)
    for (int64_t i = 0; i < in; ++i) gw[o * in + i] = scratch[static_cast<size_t>(i * out + o)];
}

// dh [B, in] = d [B, out] W [out, in] for a layer of few outputs.
void thin_out_input_grad(const float* d, const float* w, int64_t B, int64_t in, int64_t out, float* dh) {
  for (int64_t r = 0; r < B; ++r) {
    float* h = dh + r * in;
    std::fill(h, h + in, 0.f);
    for (int64_t o = 0; o < out; ++o) {
      const float dro = d[r * out + o];
      const float* wo = w + o * in;
      for (int64_t i = 0; i < in; ++i) h[i] += dro * wo[i];
    }
  }
}
}  // namespace

void FusedPpo::prepare_act() {
  for (Net* net : {&actor_, &critic_}) {
    net->weight_t.resize(net->layers.size());
    net->rows.resize(net->layers.size());
    for (size_t l = 0; l < net->layers.size(); ++l) {
      const torch::Tensor w = net->layers[l].weight.detach().t().contiguous();  // [in, out]
      net->weight_t[l].assign(w.data_ptr<float>(), w.data_ptr<float>() + w.numel());
    }
  }
}

void FusedPpo::forward_rows(Net& net, const float* x, int64_t rows, float* out) {
  for (size_t l = 0; l < net.layers.size(); ++l) {
    const int64_t in = net.layers[l].weight.size(1), width = net.layers[l].weight.size(0);
    const bool hidden = l + 1 < net.layers.size();
    if (hidden) net.rows[l].resize(static_cast<size_t>(rows * width));
    float* y = hidden ? net.rows[l].data() : out;
    dense_rows(x, rows, in, net.weight_t[l].data(), net.layers[l].bias.data_ptr<float>(), width, y);
    if (hidden) activate(relu_, y, rows * width);
    x = y;
  }
}

FusedPpo::Act FusedPpo::act(const torch::Tensor& obs, bool deterministic, c10::optional<at::Generator> generator) {
  const int64_t N = obs.size(0);
  Act r;
  r.log_prob = torch::empty({N});
  r.value = torch::empty({N});
  r.action = discrete_ ? torch::empty({N}, torch::kInt64) : torch::empty({N, action_dim_});
  act_into(obs, deterministic, r.action.data_ptr(), r.log_prob.data_ptr<float>(), r.value.data_ptr<float>(), generator);
  return r;
}

void FusedPpo::act_into(const torch::Tensor& obs_in, bool deterministic, void* action, float* lp, float* v,
                        c10::optional<at::Generator> generator) {
  torch::NoGradGuard no_grad;
  TORCH_CHECK(!actor_.weight_t.empty(), "FusedPpo::act: call prepare_act() first");
  const torch::Tensor obs = obs_in.contiguous();
  const int64_t N = obs.size(0), D = obs.size(1), A = action_dim_;
  TORCH_CHECK(D == actor_.layers[0].weight.size(1), "FusedPpo::act: observations have ", D, " features, the model ",
              actor_.layers[0].weight.size(1));
  // One uniform per row (inverse-CDF sampling) or one normal per dimension:
  // the numbers torch::rand / torch::randn of that shape would draw.
  if (!deterministic) {
    const bool sized = noise_.defined() && noise_.size(0) == N && (discrete_ || noise_.size(1) == A);
    if (!sized) noise_ = discrete_ ? torch::empty({N}) : torch::empty({N, A});
    if (discrete_)
      noise_.uniform_(0, 1, generator);
    else
      noise_.normal_(0, 1, generator);
  }
  const torch::Tensor& noise = noise_;
  heads_.resize(static_cast<size_t>(N * A));
  const float* x = obs.data_ptr<float>();
  forward_rows(actor_, x, N, heads_.data());
  forward_rows(critic_, x, N, v);
  for (int64_t n = 0; n < N; ++n) {
    const float* head = heads_.data() + n * A;
    if (discrete_) {
      float m = head[0];
      for (int64_t j = 1; j < A; ++j) m = std::max(m, head[j]);
      double z = 0;
      for (int64_t j = 0; j < A; ++j) z += std::exp(static_cast<double>(head[j] - m));
      int64_t a = 0;
      if (deterministic) {
        for (int64_t j = 1; j < A; ++j) a = head[j] > head[a] ? j : a;
      } else {
        const double u = noise.data_ptr<float>()[n] * z;
        double c = 0;
        for (a = 0; a + 1 < A; ++a) {
          c += std::exp(static_cast<double>(head[a] - m));
          if (u < c) break;
        }
      }
      static_cast<int64_t*>(action)[n] = a;
      lp[n] = static_cast<float>(head[a] - m - std::log(z));
    } else {
      const float* s = log_std_.data_ptr<float>();
      float* out = static_cast<float*>(action) + n * A;
      double logp = 0;
      for (int64_t j = 0; j < A; ++j) {
        const double ls = std::clamp<double>(s[j], min_log_std_, max_log_std_);
        const double eps = deterministic ? 0.0 : noise.data_ptr<float>()[n * A + j];
        out[j] = static_cast<float>(head[j] + std::exp(ls) * eps);
        logp += -0.5 * eps * eps - ls - 0.5 * kLog2Pi;
      }
      lp[n] = static_cast<float>(logp);
    }
  }
}

bool FusedPpo::supports(const ActorCriticImpl& model, const PpoConfig& config) {
  if (!fused_ppo_unsupported(config).empty()) return false;
  // The model itself, which need not have been built from `config`.
  const auto& o = model.options;
  if (o.recurrent() || o.shared_trunk() || o.state_dependent_std()) return false;
  if (o.activation() != Activation::kTanh && o.activation() != Activation::kRelu) return false;
  if (model.actor_trunk->options.out() != 0 || model.critic_trunk->options.out() != 0) return false;
  const auto p = model.actor_trunk->layers->parameters();
  if (p.empty() || !p[0].device().is_cpu() || p[0].scalar_type() != torch::kFloat32) return false;
  return true;
}

FusedPpo::FusedPpo(ActorCriticImpl& model, const PpoConfig& config)
    : config_(config),
      discrete_(model.options.discrete()),
      relu_(model.options.activation() == Activation::kRelu),
      action_dim_(model.options.action_dim()) {
  TORCH_CHECK(supports(model, config), "FusedPpo: unsupported actor-critic");
  for (const auto& l : linear_layers(model.actor_trunk)) actor_.layers.push_back({l->weight, l->bias});
  for (const auto& l : linear_layers(model.critic_trunk)) critic_.layers.push_back({l->weight, l->bias});
  if (discrete_) {
    actor_.layers.push_back({model.categorical->logits->weight, model.categorical->logits->bias});
  } else {
    actor_.layers.push_back({model.gaussian->mean->weight, model.gaussian->mean->bias});
    log_std_ = model.gaussian->log_std;
    min_log_std_ = model.gaussian->options.min_log_std();
    max_log_std_ = model.gaussian->options.max_log_std();
  }
  critic_.layers.push_back({model.value_head->weight, model.value_head->bias});
  for (Net* net : {&actor_, &critic_})
    for (const auto& l : net->layers)
      TORCH_CHECK(l.weight.grad().defined() && l.bias.grad().defined(),
                  "FusedPpo: parameters need gradient buffers (construct the FlatAdam first)");
}

void FusedPpo::allocate(Net& net, int64_t batch) {
  const auto opts = torch::TensorOptions().dtype(torch::kFloat32);
  net.activations.clear();
  net.d_hidden.clear();
  for (size_t l = 0; l + 1 < net.layers.size(); ++l) {
    net.activations.push_back(torch::empty({batch, net.layers[l].weight.size(0)}, opts));
    net.d_hidden.push_back(torch::empty({batch, net.layers[l].weight.size(0)}, opts));
  }
  net.output = torch::empty({batch, net.layers.back().weight.size(0)}, opts);
  net.d_output = torch::empty_like(net.output);
}

void FusedPpo::forward(Net& net, const torch::Tensor& obs) {
  torch::Tensor x = obs;
  for (size_t l = 0; l < net.layers.size(); ++l) {
    const bool hidden = l + 1 < net.layers.size();
    torch::Tensor& out = hidden ? net.activations[l] : net.output;
    const torch::Tensor& w = net.layers[l].weight;
    const int64_t B = x.size(0), in = w.size(1), width = w.size(0);
    const bool plain = w.is_contiguous() && x.is_contiguous();
    if (plain && width <= kThin) {
      thin_out_forward(x.data_ptr<float>(), B, in, w.data_ptr<float>(), net.layers[l].bias.data_ptr<float>(), width,
                       out.data_ptr<float>());
    } else if (plain && in <= kThin) {  // the rollout's kernel, with W^T of the current weights
      net.thin.resize(static_cast<size_t>(in * width));
      const float* wp = w.data_ptr<float>();
      for (int64_t o = 0; o < width; ++o)
        for (int64_t i = 0; i < in; ++i) net.thin[static_cast<size_t>(i * width + o)] = wp[o * in + i];
      dense_rows(x.data_ptr<float>(), B, in, net.thin.data(), net.layers[l].bias.data_ptr<float>(), width,
                 out.data_ptr<float>());
    } else {
      torch::addmm_out(out, net.layers[l].bias, x, w.t());
    }
    if (hidden) activate(relu_, out.data_ptr<float>(), out.numel());
    x = out;
  }
}

void FusedPpo::backward(Net& net, const torch::Tensor& obs) {
  torch::Tensor d = net.d_output;
  for (size_t l = net.layers.size(); l-- > 0;) {
    const torch::Tensor& input = l == 0 ? obs : net.activations[l - 1];
    auto& layer = net.layers[l];
    torch::Tensor gw = layer.weight.mutable_grad(), gb = layer.bias.mutable_grad();
    const int64_t B = d.size(0), in = layer.weight.size(1), out = layer.weight.size(0);
    const bool thin = is_thin(in, out) && gw.is_contiguous() && gb.is_contiguous() && input.is_contiguous();
    if (thin) {
      thin_weight_grads(d.data_ptr<float>(), input.data_ptr<float>(), B, in, out, gw.data_ptr<float>(),
                        gb.data_ptr<float>(), net.thin);
    } else {
      torch::mm_out(gw, d.t(), input);
      torch::sum_out(gb, d, {0});
    }
    if (l == 0) break;
    torch::Tensor& dh = net.d_hidden[l - 1];  // d loss / d activation of layer l-1
    if (out <= kThin && layer.weight.is_contiguous())
      thin_out_input_grad(d.data_ptr<float>(), layer.weight.data_ptr<float>(), B, in, out, dh.data_ptr<float>());
    else
      torch::mm_out(dh, d, layer.weight);
    // Through the activation, written in terms of its output.
    float* g = dh.data_ptr<float>();
    const float* a = input.data_ptr<float>();
    const int64_t n = dh.numel();
    if (relu_) {
      for (int64_t i = 0; i < n; ++i) g[i] = a[i] > 0.f ? g[i] : 0.f;
    } else {
      for (int64_t i = 0; i < n; ++i) g[i] *= 1.f - a[i] * a[i];
    }
    d = dh;
  }
}

double FusedPpo::loss_and_grad(const torch::Tensor& obs_in, const torch::Tensor& actions_in,
                                   const torch::Tensor& old_log_probs, const torch::Tensor& old_values,
                                   const torch::Tensor& advantages, const torch::Tensor& returns,
                                   std::map<std::string, double>& acc, const AdvantageNorm* norm) {
  torch::NoGradGuard no_grad;
  const int64_t B = obs_in.size(0);
  if (B != batch_) {
    allocate(actor_, B);
    allocate(critic_, B);
    batch_ = B;
  }
  const torch::Tensor obs = obs_in.contiguous();
  forward(actor_, obs);
  forward(critic_, obs);

  // Per-row terms of the loss and d loss / d (head outputs), in plain loops:
  // the head is [B, a few] and per-op dispatch would dominate.
  // Read in place: the caller passes columns of one gathered [B, 4] block.
  const Column olp(old_log_probs, B), ov(old_values, B), rt(returns, B), av(advantages, B);
  double adv_mean = 0, adv_scale = 1;
  if (config_.normalize_advantages && norm != nullptr) {
    adv_mean = norm->mean;
    adv_scale = norm->scale;
  } else if (config_.normalize_advantages && B > 1) {
    for (int64_t i = 0; i < B; ++i) adv_mean += av[i];
    adv_mean /= static_cast<double>(B);
    double ss = 0;
    for (int64_t i = 0; i < B; ++i) ss += (av[i] - adv_mean) * (av[i] - adv_mean);
    adv_scale = 1.0 / (std::sqrt(ss / static_cast<double>(B - 1)) + 1e-8);
  }

  const float* out = actor_.output.data_ptr<float>();
  float* d_out = actor_.d_output.data_ptr<float>();
  const float* v = critic_.output.data_ptr<float>();
  float* d_v = critic_.d_output.data_ptr<float>();
  const double clip = config_.clip, inv_b = 1.0 / static_cast<double>(B);
  const double ec = config_.entropy_coef, vc = config_.value_coef;
  const int64_t A = action_dim_;

  const torch::Tensor actions = discrete_ ? actions_in.to(torch::kInt64).contiguous() : actions_in.contiguous();
  std::vector<double> log_std(discrete_ ? 0 : A), d_log_std(discrete_ ? 0 : A, 0.0);
  std::vector<bool> log_std_free(discrete_ ? 0 : A);
  double entropy_sum = 0;
  if (!discrete_) {
    const float* s = log_std_.data_ptr<float>();
    for (int64_t j = 0; j < A; ++j) {
      log_std[j] = std::clamp<double>(s[j], min_log_std_, max_log_std_);
      log_std_free[j] = s[j] >= min_log_std_ && s[j] <= max_log_std_;  // clamp passes the gradient
      entropy_sum += log_std[j] + 0.5 * (1.0 + kLog2Pi);
    }
  }

  double pg_sum = 0, v_sum = 0, ent_sum = 0, kl_sum = 0, clipped = 0;
  std::vector<double> lp_all(discrete_ ? A : 0);
  for (int64_t i = 0; i < B; ++i) {
    const float* o = out + i * A;
    float* d = d_out + i * A;
    double logp = 0, entropy = 0;
    if (discrete_) {
      const int64_t a = actions.data_ptr<int64_t>()[i];
      TORCH_CHECK(a >= 0 && a < A, "FusedPpo: action ", a, " outside [0, ", A, ")");
      double m = o[0];
      for (int64_t j = 1; j < A; ++j) m = std::max<double>(m, o[j]);
      double z = 0;
      for (int64_t j = 0; j < A; ++j) z += std::exp(o[j] - m);
      const double lse = m + std::log(z);
      for (int64_t j = 0; j < A; ++j) {
        lp_all[j] = o[j] - lse;
        entropy -= std::exp(lp_all[j]) * lp_all[j];
      }
      logp = lp_all[a];
    } else {
      const float* x = actions.data_ptr<float>() + i * A;
      for (int64_t j = 0; j < A; ++j) {
        const double zj = (x[j] - o[j]) * std::exp(-log_std[j]);
        logp += -0.5 * zj * zj - log_std[j] - 0.5 * kLog2Pi;
      }
      entropy = entropy_sum;
    }

    // Clipped surrogate, as torch::max(-adv * r, -adv * clamp(r)) differentiates.
    const double adv = (av[i] - adv_mean) * adv_scale;
    const double log_ratio = logp - olp[i], r = std::exp(log_ratio);
    const double rc = std::clamp(r, 1.0 - clip, 1.0 + clip);
    const double unclipped = -adv * r, clipped_term = -adv * rc;
    pg_sum += std::max(unclipped, clipped_term);
    const bool in_range = r >= 1.0 - clip && r <= 1.0 + clip;
    const double g_logp = (unclipped > clipped_term || in_range) ? -adv * r * inv_b : 0.0;
    kl_sum += (r - 1.0) - log_ratio;
    if (std::abs(r - 1.0) > clip) clipped += 1;
    ent_sum += entropy;

    if (discrete_) {
      const int64_t a = actions.data_ptr<int64_t>()[i];
      for (int64_t j = 0; j < A; ++j) {
        const double p = std::exp(lp_all[j]);
        // d logp / d o_j = [j = a] - p_j;  d entropy / d o_j = -p_j (log p_j + H).
        d[j] = static_cast<float>(g_logp * ((j == a ? 1.0 : 0.0) - p) + ec * inv_b * p * (lp_all[j] + entropy));
      }
    } else {
      const float* x = actions.data_ptr<float>() + i * A;
      for (int64_t j = 0; j < A; ++j) {
        const double inv_var = std::exp(-2.0 * log_std[j]);
        const double diff = x[j] - o[j];
        d[j] = static_cast<float>(g_logp * diff * inv_var);
        d_log_std[j] += g_logp * (diff * diff * inv_var - 1.0);
      }
    }

    // Value loss, as torch::max of the two squared errors differentiates.
    const double d1 = v[i] - rt[i];
    double g_v;
    if (clip > 0 && config_.clip_value_loss) {
      const double dv = v[i] - ov[i];
      const double d2 = ov[i] + std::clamp(dv, -clip, clip) - rt[i];
      const double pass = (dv >= -clip && dv <= clip) ? 1.0 : 0.0;
      const double s1 = d1 * d1, s2 = d2 * d2;
      v_sum += 0.5 * std::max(s1, s2);
      g_v = s1 > s2 ? d1 : s1 < s2 ? d2 * pass : 0.5 * (d1 + d2 * pass);
    } else {
      v_sum += 0.5 * d1 * d1;
      g_v = d1;
    }
    d_v[i] = static_cast<float>(vc * g_v * inv_b);
  }
  if (!discrete_) {
    float* g = log_std_.mutable_grad().data_ptr<float>();
    for (int64_t j = 0; j < A; ++j) g[j] = log_std_free[j] ? static_cast<float>(d_log_std[j] - ec) : 0.f;
  }

  backward(actor_, obs);
  backward(critic_, obs);

  const double pg = pg_sum * inv_b, vl = v_sum * inv_b, ent = ent_sum * inv_b;
  acc["policy_loss"] += pg;
  acc["value_loss"] += vl;
  acc["entropy"] += ent;
  acc["approx_kl"] += kl_sum * inv_b;
  acc["clip_fraction"] += clipped * inv_b;
  return pg - ec * ent + vc * vl;
}

}  // namespace mvrl
