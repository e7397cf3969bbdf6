function(mvrl_executable name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE mvrl::algorithms mvrl::envs mvrl::core)
  mvrl_reuse_torch_pch(${name})
endfunction()

mvrl_executable(mvrl_plot mvrl_plot.cpp)
mvrl_executable(mvrl_env mvrl_env.cpp)
mvrl_executable(mvrl_policy_learning mvrl_policy_learning.cpp)
