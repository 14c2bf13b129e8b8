# nn: GEMM kernels, layers, the three transformers and the observation encoder.
set(nn_scripts ${CMAKE_CURRENT_SOURCE_DIR})

remapdp_add_test(nn_tensor SOURCES test_tensor.cpp)
remapdp_add_test(nn_gemm SOURCES test_gemm.cpp)

remapdp_add_python_step(nn_layer_goldens SCRIPT ${nn_scripts}/make_layer_goldens.py
  ARGS ${REMAPDP_TEST_DATA}/nn_layers FIXTURE nn_layer_goldens)
remapdp_add_test(nn_layers SOURCES test_layers.cpp FIXTURES nn_layer_goldens)

remapdp_add_python_step(nn_encoder_goldens SCRIPT ${nn_scripts}/make_encoder_goldens.py
  ARGS ${REMAPDP_TEST_DATA}/nn_encoder FIXTURE nn_encoder_goldens)
remapdp_add_test(nn_encoder SOURCES test_encoder.cpp FIXTURES nn_encoder_goldens)
