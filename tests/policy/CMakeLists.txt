# The whole policy: reference goldens at a small and at the published size, the Policy API, the CLI.
foreach(size small published)
  remapdp_add_python_step(policy_goldens_${size} SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/make_policy_goldens.py
    ARGS ${REMAPDP_TEST_DATA}/policy ${PROJECT_SOURCE_DIR} ${size} FIXTURE policy_goldens_${size})
endforeach()
set_tests_properties(policy_goldens_published PROPERTIES TIMEOUT 1200)
remapdp_add_python_step(policy_replay_dataset SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/make_replay_dataset.py
  ARGS ${REMAPDP_TEST_DATA}/policy/replay ${REMAPDP_TEST_DATA}/policy/small FIXTURE policy_replay_dataset
  FIXTURES policy_goldens_small)

# The area's tests build as one program (see remapdp_add_test_program); tests/reliability's join it.
remapdp_add_test_program(policy_tests)
remapdp_add_test(policy_parity SOURCES test_policy.cpp PROGRAM policy_tests GTEST_FILTER PolicyParity.*
                 FIXTURES policy_goldens_small)
remapdp_add_test(policy_memory SOURCES test_policy_memory.cpp PROGRAM policy_tests GTEST_FILTER PolicyMemory.*
                 FIXTURES policy_goldens_small)
remapdp_add_test(policy_cli SOURCES test_cli_predict.cpp PROGRAM policy_tests GTEST_FILTER PredictCli.*
                 DEPENDS remapdp_cli FIXTURES policy_goldens_small policy_goldens_published)
remapdp_add_test(policy_replay_cli SOURCES test_cli_replay.cpp PROGRAM policy_tests GTEST_FILTER ReplayCli.*
                 DEPENDS remapdp_cli FIXTURES policy_goldens_small policy_replay_dataset)
remapdp_add_test(policy_cli_vocabulary SOURCES test_cli_vocabulary.cpp PROGRAM policy_tests
                 GTEST_FILTER CliVocabulary.* DEPENDS remapdp_cli)
remapdp_add_test(policy_cli_pictures SOURCES test_cli_pictures.cpp PROGRAM policy_tests GTEST_FILTER CliPictures.*)

# The whole policy against the published code's own outputs (tests/data/published, written by
# tools/published/make_published_goldens.py): the seeded weights those runs used, regenerated here.
# The parity tests are not sanitised: PolicyParity and the replay tests run the same code paths
# under the sanitisers. The demo's test is.
foreach(size small published)
  file(MAKE_DIRECTORY ${REMAPDP_TEST_DATA}/published/${size})
  add_test(NAME published_model_${size}
           COMMAND remapdp_cli init-model --config ${PROJECT_SOURCE_DIR}/tests/data/published/${size}/model_config.json
                   --seed 7 --out ${REMAPDP_TEST_DATA}/published/${size}/model.rmap)
  set_tests_properties(published_model_${size} PROPERTIES FIXTURES_SETUP published_model_${size})
endforeach()
set_tests_properties(published_model_published PROPERTIES LABELS published_size)
remapdp_add_test(policy_published SOURCES test_published_parity.cpp PROGRAM policy_tests
                 GTEST_FILTER Sizes/PublishedParity.*/small PublishedReplay.* DEPENDS remapdp_cli
                 FIXTURES published_model_small NOT_SANITIZED)
remapdp_add_test(policy_demo_cli SOURCES test_cli_demo.cpp PROGRAM policy_tests GTEST_FILTER DemoCli.*
                 DEPENDS remapdp_cli FIXTURES published_model_small)
remapdp_add_test(policy_published_size SOURCES test_published_parity.cpp PROGRAM policy_tests
                 GTEST_FILTER Sizes/PublishedParity.*/published DEPENDS remapdp_cli
                 FIXTURES published_model_published LABELS published_size)
