# The real-time controller: the action schedule alone, then the controller over the small policy in
# simulated time (exact schedules) and on real threads (no allocation, no waiting, a stress run).
remapdp_add_test_program(control_tests)
remapdp_add_test(control_action_schedule SOURCES test_action_schedule.cpp PROGRAM control_tests
                 GTEST_FILTER ActionSchedule.*)
remapdp_add_test(control_controller SOURCES test_controller.cpp PROGRAM control_tests
                 GTEST_FILTER ControllerSchedule.* FIXTURES policy_goldens_small)
remapdp_add_test(control_real_time SOURCES test_controller_realtime.cpp PROGRAM control_tests
                 GTEST_FILTER ControllerRealTime.* FIXTURES policy_goldens_small REPLACES_OPERATOR_NEW)
# Closed-loop episodes of the tabletop task. Not sanitised: sim_eval_cli runs the same code in the
# sanitised CLI.
remapdp_add_test(control_closed_loop SOURCES test_closed_loop.cpp PROGRAM control_tests
                 GTEST_FILTER ClosedLoop.* SuccessRate.* NOT_SANITIZED)
target_link_libraries(control_tests PRIVATE remapdp_seeded_model)
