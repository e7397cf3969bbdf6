add_library(mvrl_envs STATIC
  bullet/bullet_world.cpp
  bullet/hopper.cpp
  bullet/racecar.cpp
  bullet/racecar_model.cpp
  cartpole.cpp
  env.cpp
  frames.cpp
  goal_env.cpp
  multi_view_env.cpp
  parking/parking_env.cpp
  pendulum.cpp
  pong/collect.cpp
  pong/dataset.cpp
  pong/game.cpp
  pong/pong_bench.cpp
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

# The Bullet files need neither torch nor its PCH, and must see Bullet's
# double-precision define (see third_party/dependencies.cmake). Bullet's
# headers come in as system headers, so -Wall -Wextra judge mvrl's code only.
target_link_libraries(mvrl_envs PRIVATE mvrl::bullet)
set_source_files_properties(bullet/bullet_world.cpp bullet/hopper.cpp bullet/racecar.cpp bullet/racecar_model.cpp
  PROPERTIES
  SKIP_PRECOMPILE_HEADERS ON COMPILE_DEFINITIONS BT_USE_DOUBLE_PRECISION
  COMPILE_OPTIONS "-isystem;${MVRL_BULLET_INCLUDE_DIR}")
