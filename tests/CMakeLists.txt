find_package(Catch2 REQUIRED)  # Debian's catch2 (2.x: single header + Catch.cmake)
include(Catch)

# The Catch2 main is compiled once, apart from the torch-heavy test files.
add_library(mvrl_catch_main STATIC catch_main.cpp)
target_link_libraries(mvrl_catch_main PUBLIC Catch2::Catch2)

# One test file per module, all in one executable (each file costs a compile;
# one link keeps the build short on 2 cores). ctest sees every TEST_CASE.
add_executable(mvrl_tests
  test_bullet_envs.cpp
  test_checkpoint.cpp
  test_cartpole.cpp
  test_config.cpp
  test_ddpg_her.cpp
  test_distributed.cpp
  test_elbo.cpp
  test_extension.cpp
  test_experiment.cpp
  test_export.cpp
  test_gp.cpp
  test_gradient_step.cpp
  test_hostile_inputs.cpp
  test_models.cpp
  test_multi_view_model.cpp
  test_multi_view_training.cpp
  test_mvm_analysis.cpp
  test_parallel_runs.cpp
  test_parking.cpp
  test_mv_pt.cpp
  test_pendulum.cpp
  test_planning.cpp
  test_plot.cpp
  test_ppo.cpp
  test_ppo_fused.cpp
  test_rl_math.cpp
  test_pong_dataset.cpp
  test_pong_game.cpp
  test_pong_views.cpp
  test_rng.cpp
  test_run_loop.cpp
  test_scalars.cpp
  test_vec_env.cpp
  test_views.cpp
)
target_link_libraries(mvrl_tests PRIVATE mvrl_catch_main mvrl::algorithms mvrl::envs mvrl::core ${MVRL_MALLOC_LIB})
set_target_properties(mvrl_tests PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${MVRL_BIN_DIR})
mvrl_reuse_torch_pch(mvrl_tests)
target_compile_definitions(mvrl_tests PRIVATE MVRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              MVRL_BIN_DIR="${MVRL_BIN_DIR}")
# test_hostile_inputs.cpp runs the executables.
add_dependencies(mvrl_tests mvrl_policy_learning mvrl_model_based mvrl_pong_model mvrl_pong_collect mvrl_env
                 mvrl_plot mvrl_gp_bench mvrl_eval mvrl_export)
# `-w NoTests`: an entry whose name matches no TEST_CASE (a name holding `;`
# is split by CMake into such entries) fails instead of passing with
# "No tests ran". scripts/check_test_count.sh checks the counts agree.
# Tests write their scratch directories under build/test_tmp (TMPDIR), not
# the system's /tmp: a full run leaves 1-2 GB there (the Pong runs'
# checkpoints), and scripts/test.sh empties it before each run, so repeated
# local runs cannot fill the disk.
set(MVRL_TEST_TMP ${PROJECT_BINARY_DIR}/test_tmp)
file(MAKE_DIRECTORY ${MVRL_TEST_TMP})
catch_discover_tests(mvrl_tests WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
  EXTRA_ARGS -w NoTests
  PROPERTIES TIMEOUT 300 ENVIRONMENT "TMPDIR=${MVRL_TEST_TMP}")

# The Python module's tests: one ctest entry per tests/python/test_*.py, run
# by the Python the module was built for (scripts/check_test_count.sh counts
# these files too).
if(TARGET mvrl_python)
  set(MVRL_PYTHON_TESTS test_envs test_vec_env test_policy test_export test_example_ppo)
  foreach(_t ${MVRL_PYTHON_TESTS})
    add_test(NAME python.${_t} COMMAND ${MVRL_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/${_t}.py
             WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
    set_tests_properties(python.${_t} PROPERTIES TIMEOUT 300
      ENVIRONMENT "PYTHONPATH=${MVRL_PYTHON_DIR}:${CMAKE_CURRENT_SOURCE_DIR}/python;MVRL_BIN_DIR=${MVRL_BIN_DIR};OMP_NUM_THREADS=1;TMPDIR=${MVRL_TEST_TMP}")
  endforeach()
  add_dependencies(mvrl_tests mvrl_python)
endif()

# The installed package used by a project of its own (examples/downstream),
# one ctest entry (scripts/check_test_count.sh counts tests/install_*.cmake).
add_test(NAME install.downstream_project
         COMMAND ${CMAKE_COMMAND} -DMVRL_BUILD=${PROJECT_BINARY_DIR} -DMVRL_SOURCE=${PROJECT_SOURCE_DIR}
                 -DWORK=${PROJECT_BINARY_DIR}/downstream_test "-DMVRL_PYTHON=$<$<TARGET_EXISTS:mvrl_python>:${MVRL_PYTHON_EXECUTABLE}>"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_downstream.cmake)
set_tests_properties(install.downstream_project PROPERTIES TIMEOUT 600)
# mvrl inside another project (add_subdirectory), configured only.
add_test(NAME install.parent_project
         COMMAND ${CMAKE_COMMAND} -DMVRL_SOURCE=${PROJECT_SOURCE_DIR} -DWORK=${PROJECT_BINARY_DIR}/parent_test
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_parent_project.cmake)
set_tests_properties(install.parent_project PROPERTIES TIMEOUT 300)
