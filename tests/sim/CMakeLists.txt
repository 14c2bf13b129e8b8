# sim: the tabletop task (rules, kinematics, determinism), its cameras and the scripted expert.
remapdp_add_test_program(sim_tests)
remapdp_add_test(sim_task SOURCES test_tabletop_task.cpp PROGRAM sim_tests GTEST_FILTER TabletopTask.* SeededRandom.*)
remapdp_add_test(sim_expert SOURCES test_scripted_expert.cpp PROGRAM sim_tests GTEST_FILTER ScriptedExpert.*)
remapdp_add_test(sim_env SOURCES test_tabletop_env.cpp PROGRAM sim_tests GTEST_FILTER TabletopEnv.* TabletopRig.*)
