add_library(mvrl_models STATIC
  actor_critic.cpp
  conv_vae.cpp
  distributions.cpp
  fused_lstm.cpp
  gp/gp.cpp
  heads.cpp
  latent_memory.cpp
  mlp.cpp
  mdn_rnn.cpp
  mlp_vae.cpp
  multi_view_model.cpp
  normalizer.cpp
)
add_library(mvrl::models ALIAS mvrl_models)
target_link_libraries(mvrl_models PUBLIC mvrl::core)
mvrl_reuse_torch_pch(mvrl_models)
