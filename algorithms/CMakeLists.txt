add_library(mvrl_algorithms STATIC
  evaluation.cpp
  policy_learning.cpp
  random_trainer.cpp
  trainer_registry.cpp
)
add_library(mvrl::algorithms ALIAS mvrl_algorithms)
target_link_libraries(mvrl_algorithms PUBLIC mvrl::envs mvrl::core)
mvrl_reuse_torch_pch(mvrl_algorithms)
