// The activations of Mlp and the networks built from it, as an enum parsed
// once from a config (ConfigReader::choice), so no forward pass compares strings.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace mvrl {

enum class Activation { kTanh, kRelu, kElu, kIdentity };

// Config names: "tanh", "relu", "elu", "identity".
inline const std::vector<std::pair<std::string, Activation>>& activation_names() {
  static const std::vector<std::pair<std::string, Activation>> names{
      {"tanh", Activation::kTanh}, {"relu", Activation::kRelu}, {"elu", Activation::kElu}, {"identity", Activation::kIdentity}};
  return names;
}

// The ones a config may pick for hidden layers (identity is for output layers).
inline const std::vector<std::pair<std::string, Activation>>& hidden_activation_names() {
  static const std::vector<std::pair<std::string, Activation>> names{
      {"tanh", Activation::kTanh}, {"relu", Activation::kRelu}, {"elu", Activation::kElu}};
  return names;
}

}  // namespace mvrl
