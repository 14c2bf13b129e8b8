# Reliability: bad input (library and CLI), determinism, no heap use in the control loop.
# All run on the small policy goldens; the `reliability` label picks them.
remapdp_add_test(reliability_bad_inputs SOURCES test_bad_inputs.cpp test_bad_inputs_cli.cpp
                 FIXTURES policy_goldens_small LABELS reliability)
remapdp_add_test(reliability_determinism SOURCES test_determinism.cpp FIXTURES policy_goldens_small LABELS reliability)
remapdp_add_test(reliability_no_allocation SOURCES test_no_allocation.cpp FIXTURES policy_goldens_small
                 LABELS reliability)
add_dependencies(reliability_bad_inputs remapdp_cli)
add_dependencies(reliability_determinism remapdp_cli)
