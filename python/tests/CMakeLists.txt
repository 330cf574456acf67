# The Python module's tests (pytest, Debian python3-pytest), run by CTest. Each test file is one
# CTest test so that they run in parallel. PYTHONPATH points at the build tree's package.
execute_process(
  COMMAND ${Python_EXECUTABLE} -c "import pytest"
  RESULT_VARIABLE _localsigma_pytest_rc OUTPUT_QUIET ERROR_QUIET)
if(NOT _localsigma_pytest_rc EQUAL 0)
  message(FATAL_ERROR "LOCALSIGMA_BUILD_PYTHON with tests: ${Python_EXECUTABLE} cannot import pytest "
                      "(Debian: python3-pytest)")
endif()

set(_env
  "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
  "LOCALSIGMA_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "PYTHONDONTWRITEBYTECODE=1"
  "MPLBACKEND=Agg")
if(TARGET localsigma-probe)
  list(APPEND _env "LOCALSIGMA_PROBE=$<TARGET_FILE:localsigma-probe>")
endif()

foreach(_file api hslt errors probe docs example)
  add_test(NAME python_${_file}
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
            ${CMAKE_CURRENT_SOURCE_DIR}/test_${_file}.py)
  set_tests_properties(python_${_file} PROPERTIES
    ENVIRONMENT "${_env}" LABELS python TIMEOUT 300)
endforeach()

# cmake --install of the component "python" into a scratch prefix, then an import from there only.
add_test(NAME python_install
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/install_check
    -DSITE=${LOCALSIGMA_PYTHON_INSTALL_DIR}
    -DPYTHON=${Python_EXECUTABLE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_check.cmake)
set_tests_properties(python_install PROPERTIES LABELS "python;packaging" TIMEOUT 120)
