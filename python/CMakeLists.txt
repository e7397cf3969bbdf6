# The Python module `mvrl` (docs/python.md): envs with views, the vectorised
# env, and trained policies, for /usr/bin/python3 with Debian's numpy. Built
# into <build>/python/mvrl (PYTHONPATH=build/python) and
# installed into Python's site-packages under the install prefix.
set(PYBIND11_FINDPYTHON ON)
# Debian's Python (with python3-numpy and python3-torch) unless told otherwise:
# a pyenv or virtualenv python3 earlier in PATH rarely has either.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(WARNING "mvrl: pybind11 not found, the Python module is not built (apt-get install pybind11-dev, "
                  "or -DMVRL_PYTHON=OFF to silence this)")
  return()
endif()
message(STATUS "mvrl: Python module for ${Python_EXECUTABLE} (${Python_VERSION})")

# NO_EXTRAS: no LTO or stripping forced on the module (the libraries it links are built without).
pybind11_add_module(mvrl_python MODULE NO_EXTRAS
  module.cpp
  env_bindings.cpp
  numpy_tensor.cpp
  policy_bindings.cpp
)
target_link_libraries(mvrl_python PRIVATE mvrl::algorithms mvrl::envs mvrl::core)
# No shared PCH: the module's hidden visibility makes its flags differ from it.
set(MVRL_PYTHON_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "where the built Python package lies")
set_target_properties(mvrl_python PROPERTIES
  OUTPUT_NAME _mvrl
  LIBRARY_OUTPUT_DIRECTORY ${MVRL_PYTHON_DIR}/mvrl
  CXX_VISIBILITY_PRESET hidden)

# The pure-Python part of the package, copied next to the module (a changed
# file is copied again by the next build).
set(_mvrl_py_sources __init__.py spaces.py)
foreach(_f ${_mvrl_py_sources})
  add_custom_command(OUTPUT ${MVRL_PYTHON_DIR}/mvrl/${_f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/mvrl/${_f} ${MVRL_PYTHON_DIR}/mvrl/${_f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mvrl/${_f})
  list(APPEND _mvrl_py_outputs ${MVRL_PYTHON_DIR}/mvrl/${_f})
endforeach()
add_custom_target(mvrl_python_package ALL DEPENDS ${_mvrl_py_outputs})
add_dependencies(mvrl_python mvrl_python_package)

# ctest: each tests/python/test_*.py is one entry, run by the same Python.
set(MVRL_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "the Python the module is built for")

# Installed as a package beside the others of that Python under the prefix
# (/usr/local/lib/python3.11/dist-packages is on Debian's path).
set(MVRL_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "where cmake --install puts the Python package mvrl, relative to the prefix")
install(TARGETS mvrl_python LIBRARY DESTINATION ${MVRL_PYTHON_INSTALL_DIR}/mvrl)
list(TRANSFORM _mvrl_py_sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/mvrl/)
install(FILES ${_mvrl_py_sources} DESTINATION ${MVRL_PYTHON_INSTALL_DIR}/mvrl)
