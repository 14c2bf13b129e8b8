# Installs the package into a scratch prefix, then builds a tiny host project and the examples
# against it with find_package(remapdp CONFIG REQUIRED), as a user's robot stack would.
set(prefix ${CMAKE_BINARY_DIR}/install-test/prefix)
set(work ${CMAKE_BINARY_DIR}/install-test)
add_test(NAME install_then_build_consumer_and_examples
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${CMAKE_BINARY_DIR} -DPREFIX=${prefix} -DWORK=${work}
    -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DMODEL_CONFIG=${PROJECT_SOURCE_DIR}/tests/data/published/small/model_config.json
    -DEXAMPLES_SOURCE=${PROJECT_SOURCE_DIR}/examples
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_and_build.cmake)
set_tests_properties(install_then_build_consumer_and_examples PROPERTIES LABELS install)
