# Driver for the consumer CTest tests. Run with `cmake -D... -P`.
#
#   MODE=install           cmake --install LOCALSIGMA_BINARY_DIR --prefix PREFIX (fresh)
#   MODE=find_package      configure/build/run tests/consumer against PREFIX
#   MODE=add_subdirectory  configure/build/run tests/consumer with add_subdirectory(LOCALSIGMA_SOURCE_DIR)
#
# Common: CONSUMER_SOURCE_DIR, WORK_DIR, GENERATOR, CXX_COMPILER, EXPECTED_VERSION; for the CUDA
# consumer (tests/consumer/cuda) also CUDA_COMPILER and CUDA_ARCHITECTURES.
cmake_minimum_required(VERSION 3.25)

function(run_step what)
  execute_process(COMMAND ${ARGN}
    RESULT_VARIABLE rc
    OUTPUT_VARIABLE out
    ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer (${MODE}): ${what} failed (${rc}):\n${out}")
  endif()
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

if(MODE STREQUAL "install")
  file(REMOVE_RECURSE "${PREFIX}")
  run_step("cmake --install" ${CMAKE_COMMAND} --install "${LOCALSIGMA_BINARY_DIR}" --prefix "${PREFIX}")
  file(GLOB_RECURSE _cfg "${PREFIX}/*/localsigmaConfig.cmake")
  file(GLOB_RECURSE _ver "${PREFIX}/*/localsigmaConfigVersion.cmake")
  file(GLOB_RECURSE _tgt "${PREFIX}/*/localsigmaTargets.cmake")
  if(NOT _cfg OR NOT _ver OR NOT _tgt)
    message(FATAL_ERROR "install into ${PREFIX} lacks localsigmaConfig/ConfigVersion/Targets.cmake")
  endif()
  if(NOT EXISTS "${PREFIX}/include/localsigma/localsigma.hpp")
    message(FATAL_ERROR "install into ${PREFIX} lacks include/localsigma/localsigma.hpp")
  endif()
  message(STATUS "installed localsigma into ${PREFIX}")
  return()
endif()

set(_args -S "${CONSUMER_SOURCE_DIR}" -B "${WORK_DIR}" -G "${GENERATOR}"
  -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
  -DCMAKE_BUILD_TYPE=Release
  -DEXPECTED_VERSION=${EXPECTED_VERSION})
if(CUDA_COMPILER)
  list(APPEND _args -DCMAKE_CUDA_COMPILER=${CUDA_COMPILER})
endif()
if(CUDA_ARCHITECTURES)
  list(APPEND _args -DCMAKE_CUDA_ARCHITECTURES=${CUDA_ARCHITECTURES})
endif()
if(MODE STREQUAL "find_package")
  list(APPEND _args
    -DCMAKE_PREFIX_PATH=${PREFIX}
    -DEXPECTED_PREFIX=${PREFIX}
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
elseif(MODE STREQUAL "add_subdirectory")
  list(APPEND _args -DLOCALSIGMA_SOURCE_DIR=${LOCALSIGMA_SOURCE_DIR})
else()
  message(FATAL_ERROR "unknown MODE '${MODE}'")
endif()

file(REMOVE_RECURSE "${WORK_DIR}")
run_step("configure" ${CMAKE_COMMAND} ${_args})
run_step("build" ${CMAKE_COMMAND} --build "${WORK_DIR}")
if(EXISTS "${WORK_DIR}/consumer")
  set(_exe "${WORK_DIR}/consumer")
elseif(EXISTS "${WORK_DIR}/consumer.exe")
  set(_exe "${WORK_DIR}/consumer.exe")
else()
  file(GLOB_RECURSE _exe "${WORK_DIR}/consumer" "${WORK_DIR}/consumer.exe")
endif()
if(NOT _exe)
  message(FATAL_ERROR "consumer (${MODE}): built executable not found under ${WORK_DIR}")
endif()
run_step("run" ${_exe})
if(NOT step_output MATCHES "localsigma consumer OK")
  message(FATAL_ERROR "consumer (${MODE}): unexpected output:\n${step_output}")
endif()
message(STATUS "consumer (${MODE}): ${step_output}")
