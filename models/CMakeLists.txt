add_library(mvrl_models STATIC
  actor_critic.cpp
  distributions.cpp
  heads.cpp
  mlp.cpp
  normalizer.cpp
)
add_library(mvrl::models ALIAS mvrl_models)
target_link_libraries(mvrl_models PUBLIC mvrl::core)
mvrl_reuse_torch_pch(mvrl_models)
