# io: .npy files, the .rmap weights format and its model check, remapdp-convert, remapdp inspect.
remapdp_add_python_step(io_fixtures SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/make_io_fixtures.py
  ARGS ${REMAPDP_TEST_DATA}/io FIXTURE io_fixtures)

remapdp_add_test(io_weights SOURCES test_weights.cpp)
remapdp_add_test(io_npy SOURCES test_npy.cpp FIXTURES io_fixtures)
remapdp_add_test(io_model_spec SOURCES test_model_spec.cpp FIXTURES io_fixtures)
remapdp_add_test(io_convert_roundtrip SOURCES test_convert_roundtrip.cpp FIXTURES io_fixtures)
remapdp_add_test(io_inspect SOURCES test_inspect.cpp FIXTURES io_fixtures)
add_dependencies(io_inspect remapdp_cli)

remapdp_add_python_step(io_converter_refusals SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_convert.py
  ARGS ${REMAPDP_TEST_DATA}/io FIXTURES io_fixtures)
