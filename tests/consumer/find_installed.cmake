# Included by the consumer projects (tests/consumer/CMakeLists.txt, tests/consumer/cuda/): the
# find_package mode. Finds localsigma EXPECTED_VERSION as a CONFIG package and, if
# EXPECTED_PREFIX is set, fails unless its package config came from under that prefix (not a copy
# elsewhere on CMAKE_PREFIX_PATH).
find_package(localsigma ${EXPECTED_VERSION} REQUIRED CONFIG)
if(EXPECTED_PREFIX)
  file(REAL_PATH "${localsigma_DIR}" _dir)
  file(REAL_PATH "${EXPECTED_PREFIX}" _prefix)
  string(FIND "${_dir}" "${_prefix}/" _pos)
  if(NOT _pos EQUAL 0)
    message(FATAL_ERROR "localsigma was found in ${localsigma_DIR}, expected under ${EXPECTED_PREFIX}")
  endif()
endif()
