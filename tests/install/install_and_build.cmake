# cmake -P script: packages the build with `cpack -G DEB`, unpacks the package into a scratch
# prefix with `dpkg -x` (as a fresh machine would get it, without root), then builds a host project
# and the examples against it with find_package(remapdp CONFIG REQUIRED), a host file with
# pkg-config, and runs the packaged tools. Prints how long the consumer's file that includes
# policy.hpp (with REMAPDP_SEPARATE_IMPLEMENTATION) takes to build once the policy's own file is built.
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "failed (${status}): ${ARGN}\n${out}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK})
run(cpack --config ${BUILD_DIR}/CPackConfig.cmake -G DEB -B ${WORK}/package)
file(GLOB package ${WORK}/package/remapdp_*.deb)
if(NOT package)
  message(FATAL_ERROR "cpack -G DEB wrote no remapdp_*.deb in ${WORK}/package")
endif()
run(dpkg-deb --field ${package} Depends)
message(STATUS "${package}: Depends: ${run_output}")
run(dpkg -x ${package} ${WORK}/root)
set(prefix ${WORK}/root/usr)
foreach(file bin/remapdp bin/remapdp-convert include/remapdp/version.hpp lib/cmake/remapdp/remapdpConfig.cmake
             lib/cmake/remapdp/remapdpSimTargets.cmake include/remapdp/sim/tabletop_env.hpp
             lib/pkgconfig/remapdp.pc lib/pkgconfig/remapdp-sim.pc share/remapdp/published_model_config.json
             share/remapdp/sim/tabletop_rig.json
             share/remapdp/sim/tabletop_policy.rmap)
  if(NOT EXISTS ${prefix}/${file})
    message(FATAL_ERROR "the package has no /usr/${file}")
  endif()
endforeach()
foreach(tool remapdp remapdp-convert)
  run(${prefix}/bin/${tool} --version)
  message(STATUS "${run_output}")
endforeach()

foreach(project consumer examples)
  if(project STREQUAL consumer)
    set(source ${CONSUMER_SOURCE})
  else()
    set(source ${EXAMPLES_SOURCE})
  endif()
  run(${CMAKE_COMMAND} -S ${source} -B ${WORK}/${project} -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release)
endforeach()
run(${CMAKE_COMMAND} --build ${WORK}/consumer --target consumer_policy)
string(TIMESTAMP start "%s")
run(${CMAKE_COMMAND} --build ${WORK}/consumer --target consumer)
string(TIMESTAMP end "%s")
math(EXPR seconds "${end} - ${start}")
message(STATUS "consumer: main.cpp (includes remapdp/policy.hpp) compiled and linked in ${seconds} s at -O3")
run(${CMAKE_COMMAND} --build ${WORK}/examples -j2)
run(${prefix}/bin/remapdp init-model --config ${MODEL_CONFIG} --seed 7 --out ${WORK}/consumer/model.rmap)
run(${WORK}/consumer/consumer ${WORK}/consumer/model.rmap ${WORK}/consumer/roundtrip.npy)

set(ENV{PKG_CONFIG_PATH} ${prefix}/lib/pkgconfig)
run(pkg-config --cflags --libs remapdp)
string(STRIP "${run_output}" flags)
separate_arguments(flags UNIX_COMMAND "${flags}")
run(c++ -O1 ${CONSUMER_SOURCE}/pkg_config_consumer.cpp ${flags} -o ${WORK}/pkg_config_consumer)
run(${WORK}/pkg_config_consumer)
message(STATUS "${run_output}")
message(STATUS "consumer and examples built against the package unpacked in ${prefix}")
