# Ubuntu 22.04's CMake: the build uses nothing newer (the build_cmake_minimum test checks it).
cmake_minimum_required(VERSION 3.22)
file(STRINGS include/remapdp/version.hpp remapdp_version REGEX "define REMAPDP_VERSION_STRING")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" remapdp_version "${remapdp_version}")
project(remapdp VERSION ${remapdp_version} DESCRIPTION "ReMAP-DP robot policies in native C++" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(REMAPDP_BUILD_TESTS "Build the test suite" ON)
option(REMAPDP_BUILD_BENCHMARKS "Build the Google Benchmark microbenchmarks" ON)
option(REMAPDP_BUILD_TOOLS "Build the remapdp command-line tool" ON)
option(REMAPDP_BUILD_EXAMPLES "Build the examples in-tree" ON)
option(REMAPDP_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(REMAPDP_SANITIZE "Build with sanitizers (REMAPDP_SANITIZERS)" OFF)
set(REMAPDP_SANITIZERS "address,undefined" CACHE STRING "-fsanitize= list of a REMAPDP_SANITIZE build, e.g. thread")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(RemapdpDependencies)

# The SDK itself: headers only.
add_library(remapdp INTERFACE)
add_library(remapdp::remapdp ALIAS remapdp)
target_include_directories(remapdp INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(remapdp INTERFACE cxx_std_17)
# Eigen aligns its fixed-size types to the widest vectors a file is compiled for (16 bytes for
# SSE, 32 for AVX, 64 for AVX-512), so a struct holding a pose changes layout with -march. One
# bound for every includer lets files built with different flags share the SDK's types.
target_compile_definitions(remapdp INTERFACE EIGEN_MAX_ALIGN_BYTES=16)
target_link_libraries(remapdp INTERFACE ${REMAPDP_DEPENDENCY_TARGETS})

# The SDK with geometry/scene.hpp's assimp (the mesh scenes of the demo, tools and tests).
add_library(remapdp_scene INTERFACE)
add_library(remapdp::scene ALIAS remapdp_scene)
set_target_properties(remapdp_scene PROPERTIES EXPORT_NAME scene)
target_link_libraries(remapdp_scene INTERFACE remapdp assimp::assimp)

# The tabletop task simulator of sim/ (docs/simulator.md): it renders with the scene component.
add_library(remapdp_sim INTERFACE)
add_library(remapdp::sim ALIAS remapdp_sim)
set_target_properties(remapdp_sim PROPERTIES EXPORT_NAME sim)
target_link_libraries(remapdp_sim INTERFACE remapdp_scene)

# The SDK with io/zarr.hpp's libblosc, so that only zarr readers need it.
add_library(remapdp_zarr INTERFACE)
add_library(remapdp::zarr ALIAS remapdp_zarr)
set_target_properties(remapdp_zarr PROPERTIES EXPORT_NAME zarr)
target_link_libraries(remapdp_zarr INTERFACE remapdp PkgConfig::BLOSC)

# Flags for the code this project compiles itself (tools, tests, benchmarks, examples).
add_library(remapdp_build_flags INTERFACE)
target_compile_options(remapdp_build_flags INTERFACE -Wall -Wextra)
if(REMAPDP_SANITIZE)
  # GCC 12's -Wmaybe-uninitialized misfires on std::optional copies once ASan instruments them.
  target_compile_options(remapdp_build_flags INTERFACE -fsanitize=${REMAPDP_SANITIZERS} -fno-omit-frame-pointer
                         -fno-sanitize-recover=all $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  target_link_options(remapdp_build_flags INTERFACE -fsanitize=${REMAPDP_SANITIZERS})
endif()

# The Policy's implementation compiled once for this project's own programs, which include
# policy.hpp with REMAPDP_SEPARATE_IMPLEMENTATION (as a consumer may, docs/getting-started.md).
if(REMAPDP_BUILD_TOOLS OR REMAPDP_BUILD_TESTS OR REMAPDP_BUILD_BENCHMARKS OR REMAPDP_BUILD_EXAMPLES)
  set(policy_unit ${CMAKE_CURRENT_BINARY_DIR}/generated/policy_implementation.cpp)
  file(CONFIGURE OUTPUT ${policy_unit} CONTENT "#include \"remapdp/policy_implementation.hpp\"\n")
  add_library(remapdp_policy_implementation STATIC ${policy_unit})
  target_compile_definitions(remapdp_policy_implementation PUBLIC REMAPDP_SEPARATE_IMPLEMENTATION)
  target_link_libraries(remapdp_policy_implementation PUBLIC remapdp PRIVATE remapdp_build_flags)

  # The seeded-model writer of init-model, the demo and the benchmarks: a tool, not installed.
  add_library(remapdp_seeded_model INTERFACE)
  target_include_directories(remapdp_seeded_model INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/tools/common)
  target_link_libraries(remapdp_seeded_model INTERFACE remapdp)
endif()

if(REMAPDP_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(REMAPDP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(REMAPDP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(REMAPDP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(REMAPDP_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

include(RemapdpInstall)
include(RemapdpPackage)
