# Helpers for the test suite: C++ tests (GoogleTest) and Python steps that make golden data.
find_package(GTest REQUIRED)
set(REMAPDP_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with python3-torch, numpy and open3d (Debian)")
set(REMAPDP_TEST_DATA ${CMAKE_BINARY_DIR}/testdata)
file(MAKE_DIRECTORY ${REMAPDP_TEST_DATA})
set(REMAPDP_TEST_ENV
  "REMAPDP_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "REMAPDP_TEST_DATA=${REMAPDP_TEST_DATA}"
  "REMAPDP_CLI=$<TARGET_FILE:remapdp_cli>"
  "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools/reference:${PROJECT_SOURCE_DIR}/tools"
  "PYTHONDONTWRITEBYTECODE=1")

# remapdp_add_test(NAME SOURCES src... [FIXTURES fixture...] [LABELS label...])
# One GoogleTest executable run as one CTest test; FIXTURES names Python setup steps it needs.
function(remapdp_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;FIXTURES;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE remapdp::remapdp remapdp_build_flags GTest::gtest_main GTest::gmock)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${REMAPDP_TEST_ENV}" LABELS "${ARG_LABELS}")
  if(ARG_FIXTURES)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED "${ARG_FIXTURES}")
  endif()
endfunction()

# remapdp_add_python_step(NAME SCRIPT script.py [ARGS ...] [FIXTURE name] [FIXTURES needed...])
# Runs a Python script under CTest; with FIXTURE, later tests can require what it writes.
function(remapdp_add_python_step name)
  cmake_parse_arguments(ARG "" "SCRIPT;FIXTURE" "ARGS;FIXTURES;LABELS" ${ARGN})
  add_test(NAME ${name} COMMAND ${REMAPDP_PYTHON} ${ARG_SCRIPT} ${ARG_ARGS})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${REMAPDP_TEST_ENV}" LABELS "${ARG_LABELS}")
  if(ARG_FIXTURE)
    set_tests_properties(${name} PROPERTIES FIXTURES_SETUP ${ARG_FIXTURE})
  endif()
  if(ARG_FIXTURES)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED "${ARG_FIXTURES}")
  endif()
endfunction()
