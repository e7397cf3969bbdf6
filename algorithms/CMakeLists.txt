add_library(mvrl_algorithms STATIC
  ddpg_her/ddpg_her_agent.cpp
  ddpg_her/ddpg_her_config.cpp
  ddpg_her/her_buffer.cpp
  episode_video.cpp
  evaluation.cpp
  gradient_step.cpp
  multi_view_model/analysis.cpp
  multi_view_model/learner.cpp
  multi_view_model/losses.cpp
  multi_view_model/pong_model.cpp
  multi_view_model/world_models.cpp
  model_based/gp_dynamics.cpp
  model_based/learned_dynamics.cpp
  model_based/mlp_dynamics.cpp
  model_based/model_based_experiment.cpp
  model_based/model_based_trainers.cpp
  mv_mb/latent_dynamics.cpp
  mv_mb/mv_mb_trainer.cpp
  mv_pt/episode_buffer.cpp
  mv_pt/latent_model.cpp
  mv_pt/mv_pt_trainer.cpp
  mv_pt/random_rollouts.cpp
  policy_export.cpp
  policy_learning.cpp
  policy_learning_parallel.cpp
  policy_learning_run.cpp
  trained_run.cpp
  flat_adam.cpp
  planning/planners.cpp
  obs_adapter.cpp
  ppo/ppo_agent.cpp
  ppo/ppo_config.cpp
  ppo/ppo_fused.cpp
  model_free_trainers.cpp
  rl_math.cpp
  random_trainer.cpp
  trainer_registry.cpp
)
add_library(mvrl::algorithms ALIAS mvrl_algorithms)
target_link_libraries(mvrl_algorithms PUBLIC mvrl::models mvrl::envs mvrl::core)
# Eigen's vectorised tanh in PPO's hand-written path (ppo/ppo_fused.cpp).
target_link_libraries(mvrl_algorithms PRIVATE Eigen3::Eigen)
mvrl_reuse_torch_pch(mvrl_algorithms)
