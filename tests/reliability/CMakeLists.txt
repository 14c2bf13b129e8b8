# Reliability: bad input (library and CLI), determinism, no heap use in the control loop.
# All run on the small policy goldens; the `reliability` label picks them.

# These drive the whole Policy, as tests/policy's do, so they build into its program (see
# remapdp_add_test_program): the Policy is compiled once for both areas. test_no_allocation.cpp's
# counting operator new serves the whole program.
remapdp_add_test(reliability_bad_inputs SOURCES test_bad_inputs.cpp test_bad_inputs_cli.cpp PROGRAM policy_tests
                 GTEST_FILTER BadModelFile.* BadFrames.* BadEpisode.* BadNoise.* BadVirtualCamera.* BadRig.*
                              BadCliInput.*
                 DEPENDS remapdp_cli FIXTURES policy_goldens_small LABELS reliability)
remapdp_add_test(reliability_determinism SOURCES test_determinism.cpp PROGRAM policy_tests
                 GTEST_FILTER Determinism.* DeterminismCli.* DEPENDS remapdp_cli FIXTURES policy_goldens_small
                 LABELS reliability)
remapdp_add_test(reliability_no_allocation SOURCES test_no_allocation.cpp PROGRAM policy_tests
                 GTEST_FILTER Threads/NoAllocation.* AllocationCounter.* FIXTURES policy_goldens_small
                 LABELS reliability REPLACES_OPERATOR_NEW)
