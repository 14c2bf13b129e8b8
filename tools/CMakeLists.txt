find_package(CLI11 REQUIRED)
# eval films episodes with OpenCV's video writer; only the tool links it.
find_package(OpenCV REQUIRED COMPONENTS videoio)

# The `remapdp` command-line tool: one file per subcommand under cli/.
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(remapdp_cli ${cli_sources})
set_target_properties(remapdp_cli PROPERTIES OUTPUT_NAME remapdp)
target_link_libraries(remapdp_cli PRIVATE remapdp::sim remapdp::zarr remapdp_policy_implementation remapdp_seeded_model
                      remapdp_build_flags CLI11::CLI11 opencv_videoio)
# The installed data is found from the tool's own directory, so a package unpacked anywhere works.
file(RELATIVE_PATH data_from_bindir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/remapdp)
target_compile_definitions(remapdp_cli PRIVATE
  REMAPDP_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/examples/data"
  REMAPDP_INSTALLED_DATA_FROM_BINDIR="${data_from_bindir}")
install(TARGETS remapdp_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The checkpoint converter and the PyTorch reference it imports, installed beside the tool.
install(PROGRAMS convert_checkpoint.py DESTINATION ${CMAKE_INSTALL_BINDIR} RENAME remapdp-convert OPTIONAL)
install(DIRECTORY reference/remapdp_reference DESTINATION ${CMAKE_INSTALL_DATADIR}/remapdp/python
        PATTERN __pycache__ EXCLUDE)
