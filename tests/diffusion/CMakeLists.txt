# Action head: conv1d kernels, the ConditionalUnet1D, the DDPM/DDIM schedulers and the sampler.
set(here ${CMAKE_CURRENT_SOURCE_DIR})

remapdp_add_python_step(diffusion_conv1d_goldens SCRIPT ${here}/make_conv1d_goldens.py ARGS conv1d
                        FIXTURE conv1d_goldens)
remapdp_add_test(test_conv1d SOURCES test_conv1d.cpp FIXTURES conv1d_goldens)

remapdp_add_python_step(diffusion_scheduler_goldens SCRIPT ${here}/make_scheduler_goldens.py ARGS scheduler
                        FIXTURE scheduler_goldens)
remapdp_add_test(test_scheduler SOURCES test_scheduler.cpp FIXTURES scheduler_goldens)
