# A minimal downstream project that uses localsigma::localsigma.
#
#   add_subdirectory mode:  -DLOCALSIGMA_SOURCE_DIR=/path/to/localsigma
#   find_package mode:      -DCMAKE_PREFIX_PATH=/path/to/install/prefix
#
# Driven by tests/consumer/run_consumer.cmake (CTest tests consumer_*).
cmake_minimum_required(VERSION 3.25)
project(localsigma_consumer LANGUAGES CXX)

set(LOCALSIGMA_SOURCE_DIR "" CACHE PATH "localsigma source tree (add_subdirectory mode)")
set(EXPECTED_VERSION "" CACHE STRING "Version localsigma must report")
set(EXPECTED_PREFIX "" CACHE PATH "Prefix localsigma's package config must come from (find_package mode)")

if(LOCALSIGMA_SOURCE_DIR)
  add_subdirectory(${LOCALSIGMA_SOURCE_DIR} localsigma)

  # Not top level there: tests, examples and benchmarks must stay out.
  foreach(opt LOCALSIGMA_BUILD_TESTS LOCALSIGMA_BUILD_EXAMPLES LOCALSIGMA_BUILD_BENCHMARKS)
    if(${opt})
      message(FATAL_ERROR "${opt} is ON although localsigma is not the top-level project")
    endif()
  endforeach()
  get_property(_subdirs DIRECTORY ${LOCALSIGMA_SOURCE_DIR} PROPERTY SUBDIRECTORIES)
  foreach(d tests examples benchmarks)
    if("${LOCALSIGMA_SOURCE_DIR}/${d}" IN_LIST _subdirs)
      message(FATAL_ERROR "localsigma added its ${d}/ subdirectory although it is not the top-level project")
    endif()
  endforeach()
  if(TARGET localsigma_catch_main OR TARGET readme_example)
    message(FATAL_ERROR "localsigma test targets exist although it is not the top-level project")
  endif()
  get_property(_tests DIRECTORY ${LOCALSIGMA_SOURCE_DIR} PROPERTY TESTS)
  if(_tests)
    message(FATAL_ERROR "localsigma registered tests although it is not the top-level project: ${_tests}")
  endif()
  get_directory_property(_found_version DIRECTORY ${LOCALSIGMA_SOURCE_DIR} DEFINITION PROJECT_VERSION)
else()
  include(${CMAKE_CURRENT_LIST_DIR}/find_installed.cmake)
  if(TARGET localsigma::localsigma_project_warnings OR TARGET localsigma_project_warnings)
    message(FATAL_ERROR "localsigma_project_warnings must not be exported")
  endif()
  set(_found_version "${localsigma_VERSION}")
endif()

if(NOT TARGET localsigma::localsigma)
  message(FATAL_ERROR "localsigma::localsigma target not available")
endif()
if(EXPECTED_VERSION AND NOT _found_version VERSION_EQUAL EXPECTED_VERSION)
  message(FATAL_ERROR "localsigma reports version '${_found_version}', expected '${EXPECTED_VERSION}'")
endif()

add_executable(consumer main.cpp)
# Deliberately no include directories / compile features of our own: they
# must all come from localsigma::localsigma.
target_link_libraries(consumer PRIVATE localsigma::localsigma)
