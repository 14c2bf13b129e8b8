# The examples: small programs, each showing one use of the SDK. They build in-tree or, as a
# user's project would, against an installed package (tests/install builds them that way).
cmake_minimum_required(VERSION 3.22)
project(remapdp_examples LANGUAGES CXX)
if(NOT TARGET remapdp::remapdp)
  find_package(remapdp CONFIG REQUIRED)
endif()

file(GLOB example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${example_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(example_${name} ${source})
  set_target_properties(example_${name} PROPERTIES OUTPUT_NAME ${name})
  # In-tree they share the project's compiled policy; against a package they include it whole.
  target_link_libraries(example_${name} PRIVATE remapdp::remapdp $<TARGET_NAME_IF_EXISTS:remapdp_build_flags>
                        $<TARGET_NAME_IF_EXISTS:remapdp_policy_implementation>)
endforeach()
