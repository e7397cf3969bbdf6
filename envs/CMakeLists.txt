add_library(mvrl_envs STATIC
  cartpole.cpp
  env.cpp
  multi_view_env.cpp
  pendulum.cpp
  pong/collect.cpp
  pong/dataset.cpp
  pong/game.cpp
  pong/pong_env.cpp
  pong/sequence_loader.cpp
  registry.cpp
  space.cpp
  task_model.cpp
  thread_pool.cpp
  vec_env.cpp
  view.cpp
  views/image_views.cpp
  views/pong_views.cpp
)
add_library(mvrl::envs ALIAS mvrl_envs)
target_link_libraries(mvrl_envs PUBLIC mvrl::core mvrl::opencv)
mvrl_reuse_torch_pch(mvrl_envs)
