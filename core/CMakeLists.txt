add_library(mvrl_core STATIC
  cli.cpp
  config.cpp
  checkpoint.cpp
  distributed.cpp
  op_profile.cpp
  plot.cpp
  progress.cpp
  resume.cpp
  rng.cpp
  run_dir.cpp
  run_loop.cpp
  runtime.cpp
  scalars.cpp
  signals.cpp
  worker_pool.cpp
)
add_library(mvrl::core ALIAS mvrl_core)
target_include_directories(mvrl_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/mvrl>)
# c10d's ProcessGroupGloo (core/distributed.cpp) needs gloo's headers and library: Debian's libgloo-dev.
find_path(MVRL_GLOO_INCLUDE gloo/allreduce.h)
find_library(MVRL_GLOO_LIBRARY gloo)
if(NOT MVRL_GLOO_INCLUDE OR NOT MVRL_GLOO_LIBRARY)
  message(FATAL_ERROR "gloo not found (data-parallel training on c10d needs it): apt-get install libgloo-dev")
endif()
target_include_directories(mvrl_core SYSTEM PRIVATE ${MVRL_GLOO_INCLUDE})
# A glue target, so that the installed package finds gloo where it is installed (mvrlConfig.cmake).
add_library(mvrl_gloo INTERFACE)
target_link_libraries(mvrl_gloo INTERFACE $<BUILD_INTERFACE:${MVRL_GLOO_LIBRARY}>)
add_library(mvrl::gloo ALIAS mvrl_gloo)
target_link_libraries(mvrl_core PUBLIC mvrl::torch nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS}
                      PRIVATE mvrl::gloo)
mvrl_reuse_torch_pch(mvrl_core)
