# The Python module `localsigma` (docs/python.md): a package directory with the pure-Python API
# (localsigma/__init__.py) and the compiled core (_core, pybind11). Built when
# LOCALSIGMA_BUILD_PYTHON is ON (top-level CMakeLists.txt; OFF by default, ON in scripts/test.sh).
# Needs Debian's pybind11-dev, python3-dev and python3-numpy; the tests python3-pytest, the
# example python3-matplotlib. The header-only library itself does not depend on Python.
#
# The build tree holds an importable package: PYTHONPATH=<build>/python python3 -c "import localsigma".
# `cmake --install` puts it into <prefix>/${LOCALSIGMA_PYTHON_INSTALL_DIR} (a site-packages layout).

set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.8 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

execute_process(
  COMMAND ${Python_EXECUTABLE} -c "import numpy"
  RESULT_VARIABLE _localsigma_numpy_rc OUTPUT_QUIET ERROR_QUIET)
if(NOT _localsigma_numpy_rc EQUAL 0)
  message(FATAL_ERROR "LOCALSIGMA_BUILD_PYTHON: ${Python_EXECUTABLE} cannot import numpy "
                      "(Debian: python3-numpy; or pass -DPython_EXECUTABLE=<an interpreter that has it>)")
endif()

# the interpreter, for the other directories' tests (benchmarks/CMakeLists.txt)
set(LOCALSIGMA_PYTHON_EXECUTABLE "${Python_EXECUTABLE}" CACHE INTERNAL "the Python the module is built for")

# <prefix>-relative site-packages directory of this interpreter's posix_prefix scheme, e.g.
# lib/python3.11/site-packages.
if(NOT DEFINED LOCALSIGMA_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python_EXECUTABLE} -c
      "import sysconfig; print(sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '.', 'base': '.'})[2:])"
    OUTPUT_VARIABLE _localsigma_site OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(LOCALSIGMA_PYTHON_INSTALL_DIR "${_localsigma_site}" CACHE STRING
    "Install directory of the Python package localsigma, relative to the prefix")
endif()

set(_localsigma_pkg ${PROJECT_BINARY_DIR}/python/localsigma)
pybind11_add_module(localsigma_python_core MODULE localsigma_module.cpp)
target_link_libraries(localsigma_python_core PRIVATE
  localsigma::localsigma nlohmann_json::nlohmann_json localsigma_project_warnings)
target_compile_features(localsigma_python_core PRIVATE cxx_std_20)
set_target_properties(localsigma_python_core PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${_localsigma_pkg})
# the pure-Python half, copied next to the compiled core on every build
add_custom_command(TARGET localsigma_python_core POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/localsigma/__init__.py
          ${_localsigma_pkg}/__init__.py
  VERBATIM)

install(TARGETS localsigma_python_core LIBRARY DESTINATION ${LOCALSIGMA_PYTHON_INSTALL_DIR}/localsigma
  COMPONENT python)
install(FILES localsigma/__init__.py DESTINATION ${LOCALSIGMA_PYTHON_INSTALL_DIR}/localsigma COMPONENT python)

if(LOCALSIGMA_BUILD_TESTS)
  add_subdirectory(tests)
endif()
