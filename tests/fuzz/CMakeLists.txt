# libFuzzer targets (clang only): configure with -DCMAKE_CXX_COMPILER=clang++ -DREMAPDP_FUZZ=ON.
# tools/run-fuzzers builds them and runs each for a bounded time on its seed corpus.
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE remapdp::remapdp)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
