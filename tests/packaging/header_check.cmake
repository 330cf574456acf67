# Compile checks of the public headers as a consumer sees them. Run with `cmake -D... -P`.
#
#   MODE=cxx17     compile SOURCE with -std=c++17: must fail with exactly one error line, the
#                  library's "#error localsigma requires C++20" (no follow-up errors).
#   MODE=warnings  compile SOURCE (every public header, templates instantiated) with -std=c++20
#                  -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Werror, the
#                  library's include directory as a normal (non-system) -I, its dependencies'
#                  include directories as -isystem (as CMake passes imported targets).
#
#   MODE=expect_error  compile SOURCE with -std=c++20 -DLOCALSIGMA_CASE=${CASE}: CASE 0 must compile,
#                  other cases must fail with exactly one error line matching EXPECT.
#
# Common: COMPILER, SOURCE, INCLUDE_DIR, SYSTEM_INCLUDES (;-list, may be empty).
cmake_minimum_required(VERSION 3.25)

set(_sys "")
foreach(d IN LISTS SYSTEM_INCLUDES)
  list(APPEND _sys -isystem "${d}")
endforeach()

if(MODE STREQUAL "cxx17")
  execute_process(
    COMMAND "${COMPILER}" -std=c++17 -fsyntax-only -I "${INCLUDE_DIR}" ${_sys} "${SOURCE}"
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(rc EQUAL 0)
    message(FATAL_ERROR "${COMPILER} -std=c++17 accepted the headers; expected the C++20 #error")
  endif()
  string(REGEX MATCHALL "[^\n]*error:[^\n]*" _errors "${out}")
  list(LENGTH _errors _n)
  if(NOT _n EQUAL 1)
    message(FATAL_ERROR "${COMPILER} -std=c++17: expected exactly one error, got ${_n}:\n${out}")
  endif()
  if(NOT _errors MATCHES "localsigma requires C\\+\\+20")
    message(FATAL_ERROR "${COMPILER} -std=c++17: the one error is not the library's C++20 message:\n${out}")
  endif()
  message(STATUS "${COMPILER} -std=c++17: ${_errors}")
elseif(MODE STREQUAL "warnings")
  execute_process(
    COMMAND "${COMPILER}" -std=c++20 -fsyntax-only
      -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Werror
      -I "${INCLUDE_DIR}" ${_sys} "${SOURCE}"
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${COMPILER}: the public headers are not warning-free as a consumer compiles them:\n${out}")
  endif()
  message(STATUS "${COMPILER}: no warnings")
elseif(MODE STREQUAL "expect_error")
  execute_process(
    COMMAND "${COMPILER}" -std=c++20 -fsyntax-only -DLOCALSIGMA_CASE=${CASE} -I "${INCLUDE_DIR}" ${_sys} "${SOURCE}"
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(CASE EQUAL 0)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "${COMPILER}: the control case does not compile:\n${out}")
    endif()
    return()
  endif()
  if(rc EQUAL 0)
    message(FATAL_ERROR "${COMPILER}: case ${CASE} compiled; expected the error '${EXPECT}'")
  endif()
  string(REGEX MATCHALL "[^\n]*error:[^\n]*" _errors "${out}")
  list(LENGTH _errors _n)
  if(NOT _n EQUAL 1 OR NOT _errors MATCHES "${EXPECT}")
    message(FATAL_ERROR "${COMPILER}: case ${CASE}: expected exactly one error matching '${EXPECT}', got ${_n}:\n${out}")
  endif()
  message(STATUS "${COMPILER}: ${_errors}")
else()
  message(FATAL_ERROR "unknown MODE '${MODE}'")
endif()
