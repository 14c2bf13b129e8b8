# sim: the tabletop task (rules, kinematics, determinism), its cameras, the scripted expert, and
# the training set `remapdp record-dataset` writes.
remapdp_add_test_program(sim_tests)
remapdp_add_test(sim_task SOURCES test_tabletop_task.cpp PROGRAM sim_tests GTEST_FILTER TabletopTask.* SeededRandom.*)
remapdp_add_test(sim_expert SOURCES test_scripted_expert.cpp PROGRAM sim_tests GTEST_FILTER ScriptedExpert.*)
remapdp_add_test(sim_env SOURCES test_tabletop_env.cpp PROGRAM sim_tests GTEST_FILTER TabletopEnv.* TabletopRig.*)

# The dataset is read back with io/zarr.hpp (libblosc), so its test is a program of its own.
remapdp_add_test(sim_record_dataset SOURCES test_record_dataset.cpp DEPENDS remapdp_cli)
target_link_libraries(sim_record_dataset PRIVATE remapdp::zarr)

# zarr-python and, given REMAPDP_PUBLISHED, the published ReplayBuffer open a recorded dataset.
remapdp_add_python_step(sim_dataset_python SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/check_dataset.py
  ARGS ${REMAPDP_TEST_DATA}/sim)

# `remapdp eval` in closed loop: the expert, an untrained policy (filmed), the controller, refusals.
remapdp_add_test(sim_eval_cli SOURCES test_eval_cli.cpp DEPENDS remapdp_cli)
target_link_libraries(sim_eval_cli PRIVATE opencv_videoio)

# The bundled trained policy: the published code's actions on an unseen episode
# (tests/data/published/tabletop), and `remapdp demo`'s closed loop in the fast mode. Not
# sanitised: sim_eval_cli runs the same code paths under the sanitisers.
remapdp_add_test(sim_trained_policy SOURCES test_trained_policy.cpp DEPENDS remapdp_cli NOT_SANITIZED)
if(TARGET sim_trained_policy)  # a sanitised build leaves it out
  target_link_libraries(sim_trained_policy PRIVATE opencv_videoio)
endif()
