cmake_minimum_required(VERSION 3.18)
project(mvrl VERSION 0.1.0 LANGUAGES CXX)
include(GNUInstallDirs)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# Inside another project (add_subdirectory or FetchContent) mvrl sets
# nothing of the parent's: no build type, output directories or compiler
# launcher, and no tests or Python module unless asked for.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(MVRL_TOP_LEVEL ON)
else()
  set(MVRL_TOP_LEVEL OFF)
endif()
if(MVRL_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()
# mvrl's executables (and its tests, which run them) go to <build>/bin.
set(MVRL_BIN_DIR ${PROJECT_BINARY_DIR}/bin)

option(MVRL_BUILD_TESTS "Build the Catch2 unit tests" ${MVRL_TOP_LEVEL})
option(MVRL_USE_CCACHE "Compile through ccache when it is installed" ${MVRL_TOP_LEVEL})
option(MVRL_PYTHON "Build the Python module mvrl (needs pybind11-dev and Python's headers)" ${MVRL_TOP_LEVEL})
option(MVRL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (scripts/sanitize.sh)" OFF)
option(MVRL_TCMALLOC "Link mvrl's executables and tests with tcmalloc_minimal when it is installed" ${MVRL_TOP_LEVEL})

# LibTorch allocates and frees many small tensors per op; tcmalloc serves
# them faster than glibc's malloc (MV-PT's model updates 13% faster, the
# same results: docs/benchmarks.md). Only executables link it, never the
# libraries, so a project that links mvrl keeps its own allocator; the
# sanitizers bring their own.
set(MVRL_MALLOC_LIB "")
if(MVRL_TCMALLOC AND NOT MVRL_SANITIZE)
  find_library(MVRL_TCMALLOC_LIB NAMES tcmalloc_minimal libtcmalloc_minimal.so.4)
  if(MVRL_TCMALLOC_LIB)
    set(MVRL_MALLOC_LIB ${MVRL_TCMALLOC_LIB})
    message(STATUS "mvrl: executables link ${MVRL_TCMALLOC_LIB}")
  else()
    message(STATUS "mvrl: tcmalloc_minimal not found (Debian: libtcmalloc-minimal4); executables use glibc's malloc")
  endif()
endif()

# Everything mvrl compiles is instrumented (LibTorch itself is not); any
# undefined behaviour aborts, so a sanitized test run fails on the first.
if(MVRL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ccache makes rebuilds in a second checkout (a git worktree) nearly free. The
# sloppiness settings are what lets it cache translation units that use the
# precompiled torch header; base_dir makes hits independent of the checkout path.
if(MVRL_USE_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(MVRL_CCACHE ccache)
  if(MVRL_CCACHE)
    get_filename_component(_mvrl_parent "${PROJECT_SOURCE_DIR}" DIRECTORY)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
        "CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime"
        "CCACHE_BASEDIR=${_mvrl_parent}" ${MVRL_CCACHE})
  endif()
endif()

# Warnings on for everything mvrl compiles (dependencies' headers are system
# headers, so theirs stay quiet); the tree builds without any.
add_compile_options(-Wall -Wextra)

# Position-independent code in every target, so that the same static
# libraries link into the executables and into the Python module (a shared
# object), and the one torch PCH sees the same flag everywhere.
# -fno-semantic-interposition keeps the inlining that -fPIE allows.
add_compile_options(-fPIC -fno-semantic-interposition)

# Every external dependency and the shared precompiled torch header. Included
# (not add_subdirectory) so the imported targets are visible everywhere.
include(third_party/dependencies.cmake)

add_subdirectory(core)
add_subdirectory(envs)
add_subdirectory(models)
add_subdirectory(algorithms)
add_subdirectory(experiments)
if(MVRL_PYTHON)
  add_subdirectory(python)
endif()

# cmake --install: libraries, headers, executables, the Python package and
# mvrlConfig.cmake (find_package(mvrl) gives mvrl::core, mvrl::envs,
# mvrl::models, mvrl::algorithms).
include(cmake/install.cmake)

if(MVRL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
