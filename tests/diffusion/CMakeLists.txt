# Action head: the ConditionalUnet1D, the DDPM/DDIM schedulers and the sampler.
set(here ${CMAKE_CURRENT_SOURCE_DIR})

# The area's tests build as one program: see remapdp_add_test_program. test_unet1d.cpp's counting
# operator new serves the whole program.
remapdp_add_test_program(diffusion_tests)

remapdp_add_python_step(diffusion_scheduler_goldens SCRIPT ${here}/make_scheduler_goldens.py ARGS scheduler
                        FIXTURE scheduler_goldens)
remapdp_add_test(test_scheduler SOURCES test_scheduler.cpp PROGRAM diffusion_tests
                 GTEST_FILTER GaussianNoise.* NoiseSchedule.* RecordedNoise.* Scheduler.* SchedulerConfig.*
                 FIXTURES scheduler_goldens)
remapdp_add_test(test_sampler SOURCES test_sampler.cpp PROGRAM diffusion_tests GTEST_FILTER Sampler.*)

foreach(model small small_k3_bias small_groups4 small_identity)
  remapdp_add_python_step(diffusion_unet_goldens_${model} SCRIPT ${here}/make_unet_goldens.py ARGS ${model} ${model}
                          FIXTURE unet_goldens_${model})
endforeach()
remapdp_add_test(test_unet1d SOURCES test_unet1d.cpp PROGRAM diffusion_tests GTEST_FILTER ConditionalUnet1D.*
                 FIXTURES unet_goldens_small unet_goldens_small_k3_bias unet_goldens_small_groups4
                          unet_goldens_small_identity REPLACES_OPERATOR_NEW)

# Published size: writes a 1.17 GB .rmap of seeded random weights into the test data directory.
remapdp_add_python_step(diffusion_unet_goldens_published SCRIPT ${here}/make_unet_goldens.py ARGS published published
                        FIXTURE unet_goldens_published LABELS published_size)
remapdp_add_test(test_unet1d_published SOURCES test_unet1d_published.cpp PROGRAM diffusion_tests
                 GTEST_FILTER ConditionalUnet1DPublishedSize.* FIXTURES unet_goldens_published LABELS published_size)
