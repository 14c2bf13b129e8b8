# Install rules: headers, the INTERFACE target with its package config, and the default data.
include(CMakePackageConfigHelpers)

install(DIRECTORY include/remapdp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS remapdp EXPORT remapdpTargets)
install(EXPORT remapdpTargets NAMESPACE remapdp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)
install(TARGETS remapdp_zarr EXPORT remapdpZarrTargets)
install(EXPORT remapdpZarrTargets NAMESPACE remapdp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)

configure_package_config_file(cmake/remapdpConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/remapdpConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/remapdpConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/remapdpConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/remapdpConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/remapdp)

install(DIRECTORY examples/data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/remapdp)
