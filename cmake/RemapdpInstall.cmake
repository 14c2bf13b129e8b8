# Install rules: headers, the INTERFACE targets with their package config, and the default data.
include(CMakePackageConfigHelpers)

install(DIRECTORY include/remapdp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS remapdp EXPORT remapdpTargets)
install(EXPORT remapdpTargets NAMESPACE remapdp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)
# The components, each with the one dependency it adds: scene (assimp), zarr (libblosc), sim (scene).
foreach(component scene zarr sim)
  string(SUBSTRING ${component} 0 1 first)
  string(TOUPPER ${first} first)
  string(SUBSTRING ${component} 1 -1 rest)
  install(TARGETS remapdp_${component} EXPORT remapdp${first}${rest}Targets)
  install(EXPORT remapdp${first}${rest}Targets NAMESPACE remapdp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)
endforeach()

configure_package_config_file(cmake/remapdpConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/remapdpConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/remapdpConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/remapdpConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/remapdpConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)

install(DIRECTORY examples/data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/remapdp)

# pkg-config files for stacks built without CMake, relocatable (the prefix is found from the .pc).
file(RELATIVE_PATH REMAPDP_PC_PREFIX_FROM_PCDIR ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
string(REGEX REPLACE "/$" "" REMAPDP_PC_PREFIX_FROM_PCDIR "${REMAPDP_PC_PREFIX_FROM_PCDIR}")
set(PC_REQUIRES_core "eigen3 >= 3.4, opencv4, nlohmann_json >= 3.10")
set(PC_REQUIRES_scene "remapdp = ${PROJECT_VERSION}, assimp")
set(PC_REQUIRES_zarr "remapdp = ${PROJECT_VERSION}, blosc")
set(PC_REQUIRES_sim "remapdp-scene = ${PROJECT_VERSION}")
foreach(component core scene zarr sim)
  set(PC_REQUIRES "${PC_REQUIRES_${component}}")
  if(component STREQUAL core)
    set(PC_NAME remapdp)
    set(PC_DESCRIPTION "${PROJECT_DESCRIPTION}")
    set(PC_CFLAGS "-I\${includedir} -std=c++17 -pthread -DEIGEN_MAX_ALIGN_BYTES=16")
  else()
    set(PC_NAME remapdp-${component})
    set(PC_DESCRIPTION "remapdp with its ${component} component")
    set(PC_CFLAGS "")
  endif()
  configure_file(cmake/remapdp.pc.in ${CMAKE_CURRENT_BINARY_DIR}/pkgconfig/${PC_NAME}.pc @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pkgconfig/${PC_NAME}.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endforeach()
