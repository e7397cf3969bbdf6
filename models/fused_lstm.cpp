#include "models/fused_lstm.h"

namespace mvrl {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Time-major buffers throughout ([T, B, ...]): a step's rows are contiguous.
struct FusedLstmFunction : public torch::autograd::Function<FusedLstmFunction> {
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& h0,
                               const torch::Tensor& c0, const torch::Tensor& w_ih, const torch::Tensor& w_hh,
                               const torch::Tensor& b_ih, const torch::Tensor& b_hh) {
    const int64_t b = x.size(0), t_len = x.size(1), in = x.size(2), hidden = w_hh.size(1);
    const torch::Tensor xt = x.transpose(0, 1).contiguous();
    // The g gate's rows doubled, so that one sigmoid over all gates gives
    // sigmoid(2 a_g), and tanh(a_g) = 2 sigmoid(2 a_g) - 1.
    const torch::Tensor scale = torch::ones({4 * hidden}, x.options());
    scale.narrow(0, 2 * hidden, hidden).fill_(2.0);
    const torch::Tensor w_ih_scaled = w_ih * scale.unsqueeze(1), w_hh_scaled_t = (w_hh * scale.unsqueeze(1)).t();
    // acts[t]: the gates' pre-activations, then (in place) i, f, g, o.
    torch::Tensor acts = torch::addmm((b_ih + b_hh) * scale, xt.view({t_len * b, in}), w_ih_scaled.t())
                             .view({t_len, b, 4 * hidden});
    torch::Tensor hs = torch::empty({t_len + 1, b, hidden}, x.options());
    torch::Tensor cs = torch::empty({t_len + 1, b, hidden}, x.options());
    torch::Tensor tanh_cs = torch::empty({t_len, b, hidden}, x.options());
    torch::Tensor twice_c = torch::empty({b, hidden}, x.options());
    hs[0].copy_(h0);
    cs[0].copy_(c0);
    float* tc2 = twice_c.data_ptr<float>();
    float* const acts_p = acts.data_ptr<float>();
    float* const hs_p = hs.data_ptr<float>();
    float* const cs_p = cs.data_ptr<float>();
    float* const tanh_p = tanh_cs.data_ptr<float>();
    const int64_t step = b * hidden;
    for (int64_t t = 0; t < t_len; ++t) {
      torch::Tensor gates = acts[t];
      gates.addmm_(hs[t], w_hh_scaled_t).sigmoid_();
      float* g = acts_p + t * 4 * step;
      const float* c_prev = cs_p + t * step;
      float* c_next = cs_p + (t + 1) * step;
      for (int64_t r = 0; r < b; ++r) {
        float* row = g + r * 4 * hidden;
        for (int64_t j = 0; j < hidden; ++j) {
          const float gg = 2.0f * row[2 * hidden + j] - 1.0f;
          row[2 * hidden + j] = gg;
          const float c = row[hidden + j] * c_prev[r * hidden + j] + row[j] * gg;
          c_next[r * hidden + j] = c;
          tc2[r * hidden + j] = 2.0f * c;
        }
      }
      torch::Tensor tanh_c = tanh_cs[t];
      torch::sigmoid_out(tanh_c, twice_c);
      float* tc = tanh_p + t * step;
      float* h_next = hs_p + (t + 1) * step;
      for (int64_t r = 0; r < b; ++r) {
        const float* row = g + r * 4 * hidden;
        for (int64_t j = 0; j < hidden; ++j) {
          const float v = 2.0f * tc[r * hidden + j] - 1.0f;
          tc[r * hidden + j] = v;
          h_next[r * hidden + j] = row[3 * hidden + j] * v;
        }
      }
    }
    ctx->saved_data["xt"] = xt;
    ctx->saved_data["w_ih"] = w_ih;
    ctx->saved_data["w_hh"] = w_hh;
    ctx->saved_data["acts"] = acts;
    ctx->saved_data["hs"] = hs;
    ctx->saved_data["cs"] = cs;
    ctx->saved_data["tanh_cs"] = tanh_cs;
    // Copies: the outputs must not alias the buffers backward reads (with
    // T = 1 the transposed slice would already count as contiguous).
    return {hs.narrow(0, 1, t_len).transpose(0, 1).clone(at::MemoryFormat::Contiguous), hs[t_len].clone(),
            cs[t_len].clone()};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const torch::Tensor xt = ctx->saved_data["xt"].toTensor(), w_ih = ctx->saved_data["w_ih"].toTensor(),
                        w_hh = ctx->saved_data["w_hh"].toTensor(), acts = ctx->saved_data["acts"].toTensor(),
                        hs = ctx->saved_data["hs"].toTensor(), cs = ctx->saved_data["cs"].toTensor(),
                        tanh_cs = ctx->saved_data["tanh_cs"].toTensor();
    const int64_t t_len = acts.size(0), b = acts.size(1), hidden = hs.size(2), in = xt.size(2);
    const torch::Tensor d_out = grads[0].defined() ? grads[0].transpose(0, 1).contiguous() : torch::Tensor();
    torch::Tensor dh = grads[1].defined() ? grads[1].contiguous().clone() : torch::zeros({b, hidden}, hs.options());
    torch::Tensor dc = grads[2].defined() ? grads[2].contiguous().clone() : torch::zeros({b, hidden}, hs.options());
    torch::Tensor d_gates = torch::empty({t_len, b, 4 * hidden}, hs.options());
    float* dcp = dc.data_ptr<float>();
    const float* const acts_p = acts.data_ptr<float>();
    const float* const tanh_p = tanh_cs.data_ptr<float>();
    const float* const cs_p = cs.data_ptr<float>();
    const float* const dy_p = d_out.defined() ? d_out.data_ptr<float>() : nullptr;
    float* const dg_p = d_gates.data_ptr<float>();
    const int64_t step = b * hidden;
    for (int64_t t = t_len - 1; t >= 0; --t) {
      const float* a = acts_p + t * 4 * step;
      const float* tc = tanh_p + t * step;
      const float* c_prev = cs_p + t * step;
      const float* dy = dy_p ? dy_p + t * step : nullptr;
      const float* dhp = dh.data_ptr<float>();
      float* dg = dg_p + t * 4 * step;
      for (int64_t r = 0; r < b; ++r) {
        const float* row = a + r * 4 * hidden;
        float* drow = dg + r * 4 * hidden;
        for (int64_t j = 0; j < hidden; ++j) {
          const int64_t k = r * hidden + j;
          const float i = row[j], f = row[hidden + j], g = row[2 * hidden + j], o = row[3 * hidden + j];
          const float d_h = dhp[k] + (dy ? dy[k] : 0.0f);
          const float d_c = dcp[k] + d_h * o * (1.0f - tc[k] * tc[k]);
          drow[j] = d_c * g * i * (1.0f - i);
          drow[hidden + j] = d_c * c_prev[k] * f * (1.0f - f);
          drow[2 * hidden + j] = d_c * i * (1.0f - g * g);
          drow[3 * hidden + j] = d_h * tc[k] * o * (1.0f - o);
          dcp[k] = d_c * f;
        }
      }
      dh = torch::mm(d_gates[t], w_hh);
    }
    const torch::Tensor flat = d_gates.view({t_len * b, 4 * hidden});
    torch::Tensor d_x;
    if (ctx->needs_input_grad(0)) d_x = torch::mm(flat, w_ih).view({t_len, b, in}).transpose(0, 1);
    const torch::Tensor flat_t = flat.t();
    const torch::Tensor d_w_ih = ctx->needs_input_grad(3) ? torch::mm(flat_t, xt.view({t_len * b, in})) : torch::Tensor();
    const torch::Tensor d_w_hh =
        ctx->needs_input_grad(4) ? torch::mm(flat_t, hs.narrow(0, 0, t_len).reshape({t_len * b, hidden})) : torch::Tensor();
    const torch::Tensor d_b = flat.sum(0);
    return {d_x, dh, dc, d_w_ih, d_w_hh, d_b, d_b};
  }
};

}  // namespace

std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> fused_lstm(const torch::Tensor& x, const torch::Tensor& h0,
                                                                   const torch::Tensor& c0, const torch::Tensor& w_ih,
                                                                   const torch::Tensor& w_hh, const torch::Tensor& b_ih,
                                                                   const torch::Tensor& b_hh) {
  TORCH_CHECK(x.device().is_cpu() && x.scalar_type() == torch::kFloat32, "fused_lstm: CPU float32 only, got ",
              x.device(), " ", x.scalar_type());
  TORCH_CHECK(x.dim() == 3, "fused_lstm: expected x [B, T, I], got ", x.sizes());
  const int64_t b = x.size(0), hidden = w_hh.size(1);
  TORCH_CHECK(w_ih.dim() == 2 && w_ih.size(0) == 4 * hidden && w_ih.size(1) == x.size(2) && w_hh.size(0) == 4 * hidden &&
                  b_ih.numel() == 4 * hidden && b_hh.numel() == 4 * hidden,
              "fused_lstm: weights ", w_ih.sizes(), " and ", w_hh.sizes(), " do not fit x ", x.sizes());
  TORCH_CHECK(h0.sizes() == torch::IntArrayRef({b, hidden}) && c0.sizes() == h0.sizes(), "fused_lstm: expected states [",
              b, ", ", hidden, "], got ", h0.sizes(), " and ", c0.sizes());
  const variable_list out = FusedLstmFunction::apply(x, h0, c0, w_ih, w_hh, b_ih, b_hh);
  return {out[0], out[1], out[2]};
}

}  // namespace mvrl
