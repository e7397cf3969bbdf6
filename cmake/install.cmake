# What `cmake --install` puts under the prefix, and the package that
# find_package(mvrl) reads (cmake/mvrlConfig.cmake.in):
#   include/mvrl/{core,envs,models,algorithms}/...   the headers, included as "core/config.h"
#   lib/libmvrl_*.a, lib/cmake/mvrl/                  the libraries and the package
#   bin/mvrl_*                                        the executables (experiments/CMakeLists.txt)
#   lib/python3.X/dist-packages/mvrl/                 the Python module (python/CMakeLists.txt)
include(CMakePackageConfigHelpers)
set(MVRL_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/mvrl)

foreach(_lib core envs models algorithms)
  set_target_properties(mvrl_${_lib} PROPERTIES EXPORT_NAME ${_lib})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${_lib}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/mvrl/${_lib}
          FILES_MATCHING PATTERN "*.h")
endforeach()
# The glue targets (third_party/dependencies.cmake, core's gloo) travel with
# them, because the libraries' link interfaces name them; mvrlConfig.cmake
# then points them at the dependencies find_dependency finds where the
# package is used, so no path of the building machine is baked in.
set_target_properties(mvrl_torch PROPERTIES EXPORT_NAME torch)
set_target_properties(mvrl_opencv PROPERTIES EXPORT_NAME opencv)
set_target_properties(mvrl_bullet PROPERTIES EXPORT_NAME bullet)
set_target_properties(mvrl_gloo PROPERTIES EXPORT_NAME gloo)
install(TARGETS mvrl_core mvrl_envs mvrl_models mvrl_algorithms mvrl_torch mvrl_opencv mvrl_bullet mvrl_gloo
        EXPORT mvrlTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT mvrlTargets NAMESPACE mvrl:: DESTINATION ${MVRL_INSTALL_CMAKEDIR})

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/mvrlConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/mvrlConfig.cmake INSTALL_DESTINATION ${MVRL_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mvrlConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mvrlConfig.cmake ${PROJECT_BINARY_DIR}/mvrlConfigVersion.cmake
        DESTINATION ${MVRL_INSTALL_CMAKEDIR})
