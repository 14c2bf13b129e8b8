# Install rules: headers, the INTERFACE targets with their package config, and the default data.
include(CMakePackageConfigHelpers)

install(DIRECTORY include/remapdp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS remapdp EXPORT remapdpTargets)
install(EXPORT remapdpTargets NAMESPACE remapdp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)
# The components, each with the one dependency it adds: scene (assimp), zarr (libblosc).
foreach(component scene zarr)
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
