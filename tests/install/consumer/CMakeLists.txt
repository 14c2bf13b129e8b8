cmake_minimum_required(VERSION 3.22)
project(remapdp_consumer LANGUAGES CXX)
find_package(remapdp CONFIG REQUIRED)
# The core SDK alone must not need the scene component's assimp.
if(TARGET assimp::assimp)
  message(FATAL_ERROR "find_package(remapdp) without COMPONENTS brought in assimp")
endif()

# The policy's implementation in one file of its own; main.cpp includes only its declarations.
add_library(consumer_policy OBJECT policy_implementation.cpp)
add_executable(consumer main.cpp $<TARGET_OBJECTS:consumer_policy>)
foreach(target consumer_policy consumer)
  target_link_libraries(${target} PRIVATE remapdp::remapdp)
  target_compile_definitions(${target} PRIVATE REMAPDP_SEPARATE_IMPLEMENTATION)
endforeach()
