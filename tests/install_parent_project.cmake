# ctest install.parent_project: mvrl included into another project with
# add_subdirectory, configured only: it sets none of the parent's settings
# (build type, output directories, compiler launcher, compile options),
# builds neither its tests nor its Python module, and gives the parent the
# mvrl:: targets.
#   cmake -DMVRL_SOURCE=... -DWORK=... -P install_parent_project.cmake
foreach(v MVRL_SOURCE WORK)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "install_parent_project.cmake: -D${v}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/parent)
file(WRITE ${WORK}/parent/CMakeLists.txt [=[
cmake_minimum_required(VERSION 3.18)
project(parent LANGUAGES CXX)
add_subdirectory(${MVRL_SOURCE} mvrl)
foreach(t mvrl::core mvrl::envs mvrl::models mvrl::algorithms)
  if(NOT TARGET ${t})
    message(FATAL_ERROR "add_subdirectory(mvrl) gives no ${t}")
  endif()
endforeach()
foreach(t mvrl_tests mvrl_python)
  if(TARGET ${t})
    message(FATAL_ERROR "mvrl builds ${t} inside a parent project without being asked")
  endif()
endforeach()
get_directory_property(_options COMPILE_OPTIONS)
file(WRITE ${CMAKE_BINARY_DIR}/seen.txt
     "build_type=[${CMAKE_BUILD_TYPE}] launcher=[${CMAKE_CXX_COMPILER_LAUNCHER}] runtime=[${CMAKE_RUNTIME_OUTPUT_DIRECTORY}] archive=[${CMAKE_ARCHIVE_OUTPUT_DIRECTORY}] library=[${CMAKE_LIBRARY_OUTPUT_DIRECTORY}] options=[${_options}]")
]=])
execute_process(COMMAND ${CMAKE_COMMAND} -S ${WORK}/parent -B ${WORK}/build -DMVRL_SOURCE=${MVRL_SOURCE}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring a parent project with add_subdirectory(mvrl) failed (${rc}):\n${out}\n${err}")
endif()
file(READ ${WORK}/build/seen.txt seen)
message("${seen}")
set(expected "build_type=[] launcher=[] runtime=[] archive=[] library=[] options=[]")
if(NOT seen STREQUAL expected)
  message(FATAL_ERROR "mvrl changed the parent's settings: ${seen} (expected ${expected})")
endif()
file(REMOVE_RECURSE ${WORK})
