# `cpack -G DEB` in a build directory: one Debian package of everything `cmake --install` installs
# (headers, CMake and pkg-config files, the remapdp tool, the converter, the bundled data).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME remapdp)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_CONTACT "remapdp maintainers")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION devel)
# The headers' dependencies, as Debian's -dev packages; the tool's shared libraries are found by
# dpkg-shlibdeps. The components and the converter need more only when used.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libeigen3-dev (>= 3.4), libopencv-dev, nlohmann-json3-dev (>= 3.10)")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "libassimp-dev, libblosc-dev, python3-torch, python3-dill, python3-omegaconf")
include(CPack)
