# ctest install.downstream_project: installs mvrl into a fresh prefix,
# configures and builds examples/downstream against it with find_package(mvrl)
# alone (CMAKE_PREFIX_PATH = the prefix), runs it, and checks that PPO
# learned its own env in both of its own views.
#   cmake -DMVRL_BUILD=... -DMVRL_SOURCE=... -DWORK=... -P install_downstream.cmake
foreach(v MVRL_BUILD MVRL_SOURCE WORK)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "install_downstream.cmake: -D${v}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/out)

function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

step("install" ${CMAKE_COMMAND} --install ${MVRL_BUILD} --prefix ${WORK}/prefix)
# The installed headers must not point back into the source tree.
file(GLOB_RECURSE _config ${WORK}/prefix/lib/cmake/mvrl/*.cmake)
foreach(f ${_config})
  file(READ ${f} text)
  string(FIND "${text}" "${MVRL_SOURCE}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "${f} names the source tree ${MVRL_SOURCE}")
  endif()
  # Nor the building machine's dependencies: mvrlConfig.cmake finds them where the package is used.
  foreach(dependency libgloo BulletDynamics libc10 libopencv_core)
    string(FIND "${text}" "${dependency}" at)
    if(NOT at EQUAL -1 AND NOT f MATCHES "mvrlConfig")
      message(FATAL_ERROR "${f} names this machine's ${dependency}; the package should find it")
    endif()
  endforeach()
endforeach()
step("configure" ${CMAKE_COMMAND} -S ${MVRL_SOURCE}/examples/downstream -B ${WORK}/build
     -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${WORK}/prefix)
step("build" ${CMAKE_COMMAND} --build ${WORK}/build)
step("run" ${WORK}/build/corridor_ppo ${WORK}/out)
message("${step_output}")
file(READ ${WORK}/out/run/ppo/seed_0/summary.json summary)
string(JSON plain GET "${summary}" final_eval_return plain)
string(JSON mirrored GET "${summary}" final_eval_return mirrored)
# 0.8 is the best return (three steps right); a policy that learned nothing walks for 20 steps.
if(plain LESS 0.5 OR mirrored LESS 0.5)
  message(FATAL_ERROR "PPO did not learn the downstream env: plain ${plain}, mirrored ${mirrored}")
endif()
file(REMOVE_RECURSE ${WORK})
