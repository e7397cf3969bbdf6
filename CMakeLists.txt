cmake_minimum_required(VERSION 3.18)
project(mvrl VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MVRL_BUILD_TESTS "Build the Catch2 unit tests" ON)

# Every external dependency and the shared precompiled torch header. Included
# (not add_subdirectory) so the imported targets are visible everywhere.
include(third_party/dependencies.cmake)

add_subdirectory(core)
add_subdirectory(envs)
add_subdirectory(models)
add_subdirectory(algorithms)
add_subdirectory(experiments)

if(MVRL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
