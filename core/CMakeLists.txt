add_library(mvrl_core STATIC
  cli.cpp
  config.cpp
  checkpoint.cpp
  plot.cpp
  progress.cpp
  resume.cpp
  rng.cpp
  run_dir.cpp
  run_loop.cpp
  runtime.cpp
  scalars.cpp
  signals.cpp
)
add_library(mvrl::core ALIAS mvrl_core)
target_include_directories(mvrl_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mvrl_core PUBLIC mvrl::torch nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS})
mvrl_reuse_torch_pch(mvrl_core)
