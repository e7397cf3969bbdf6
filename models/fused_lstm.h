// A one-layer LSTM over a whole sequence with a hand-written backward, for
// training on the CPU. torch's LSTM steps through ~12 autograd ops per
// time step forward and as many backward; at the multi-view model's sizes
// (32 sequences x 8 steps, 64 hidden) that dispatch, not arithmetic, is
// what the memory costs. Here a step forward is one matrix product, one
// sigmoid over all gates and two loops; a step backward one matrix product
// and one loop; the weight gradients are three products over all steps.
//
// The maths is torch's LSTM (gates i, f, g, o; c' = f c + i g; h' = o tanh c'),
// rounded differently: tanh(x) is computed as 2 sigmoid(2x) - 1 (within
// about 1e-7 of tanh), so results agree with torch::nn::LSTM to float
// rounding, not to the bit.
#pragma once

#include <tuple>

#include <torch/torch.h>

namespace mvrl {

// x: float [B, T, I] (batch first); h0, c0: [B, H]; weights as torch's LSTM
// names them (weight_ih_l0 [4H, I], weight_hh_l0 [4H, H], the biases [4H]).
// Returns (outputs [B, T, H], h_T [B, H], c_T [B, H]); differentiable in
// every input. CPU float32 only (throws otherwise).
std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> fused_lstm(const torch::Tensor& x, const torch::Tensor& h0,
                                                                   const torch::Tensor& c0, const torch::Tensor& w_ih,
                                                                   const torch::Tensor& w_hh, const torch::Tensor& b_ih,
                                                                   const torch::Tensor& b_hh);

}  // namespace mvrl
