# io: .npy files, the .rmap weights format and its model check, remapdp-convert, remapdp inspect.
remapdp_add_python_step(io_fixtures SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/make_io_fixtures.py
  ARGS ${REMAPDP_TEST_DATA}/io FIXTURE io_fixtures)

# The area's tests build as one program: see remapdp_add_test_program.
remapdp_add_test_program(io_tests)
remapdp_add_test(io_weights SOURCES test_weights.cpp PROGRAM io_tests
                 GTEST_FILTER Crc32.* Weights.* WeightsOpen.* WeightsVerify.* WeightsWriter.*)
remapdp_add_test(io_npy SOURCES test_npy.cpp PROGRAM io_tests GTEST_FILTER Npy.* FIXTURES io_fixtures)
remapdp_add_test(io_model_spec SOURCES test_model_spec.cpp PROGRAM io_tests GTEST_FILTER ModelSpec.*
                 FIXTURES io_fixtures)
remapdp_add_test(io_convert_roundtrip SOURCES test_convert_roundtrip.cpp PROGRAM io_tests
                 GTEST_FILTER ConvertRoundTrip.* FIXTURES io_fixtures)
remapdp_add_test(io_rig_episode_json SOURCES test_rig_episode_json.cpp PROGRAM io_tests
                 GTEST_FILTER RigJson.* EpisodeFiles.*)
remapdp_add_test(io_camera_info SOURCES test_camera_info.cpp PROGRAM io_tests GTEST_FILTER CameraInfoJson.*)
remapdp_add_test(io_inspect SOURCES test_inspect.cpp PROGRAM io_tests GTEST_FILTER Inspect.* DEPENDS remapdp_cli
                 FIXTURES io_fixtures)

remapdp_add_python_step(io_converter_refusals SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_convert.py
  ARGS ${REMAPDP_TEST_DATA}/io FIXTURES io_fixtures)

# io/zarr.hpp links libblosc (remapdp::zarr), so its test is a program of its own.
remapdp_add_python_step(io_zarr_fixtures SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/make_zarr_fixtures.py
  ARGS ${REMAPDP_TEST_DATA}/io/zarr FIXTURE io_zarr_fixtures)
remapdp_add_test(io_zarr SOURCES test_zarr.cpp FIXTURES io_zarr_fixtures)
target_link_libraries(io_zarr PRIVATE remapdp::zarr)

# io/zarr_writer.hpp, read back through io/zarr.hpp and by zarr-python.
remapdp_add_test(io_zarr_writer SOURCES test_zarr_writer.cpp)
target_link_libraries(io_zarr_writer PRIVATE remapdp::zarr)
set_tests_properties(io_zarr_writer PROPERTIES FIXTURES_SETUP io_zarr_written)
remapdp_add_python_step(io_zarr_writer_python SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/check_zarr_writer.py
  ARGS ${REMAPDP_TEST_DATA}/io/zarr_writer/written.zarr FIXTURES io_zarr_written)
