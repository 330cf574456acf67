cmake_minimum_required(VERSION 3.25)

project(localsigma
  VERSION 0.1.0
  DESCRIPTION "Local Beckmann roughness of a BSDF at a configuration (i, o)"
  LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# ---------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------
option(LOCALSIGMA_BUILD_TESTS      "Build the localsigma tests"      ${PROJECT_IS_TOP_LEVEL})
option(LOCALSIGMA_BUILD_EXAMPLES   "Build the localsigma examples"   ${PROJECT_IS_TOP_LEVEL})
option(LOCALSIGMA_BUILD_BENCHMARKS "Build the localsigma benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(LOCALSIGMA_BUILD_PROBE      "Build localsigma-probe (needs nlohmann/json only, not the other examples' dependencies)"
  ${PROJECT_IS_TOP_LEVEL})
option(LOCALSIGMA_BUILD_PYTHON     "Build the Python module localsigma (pybind11, NumPy; docs/python.md)" OFF)
option(LOCALSIGMA_WARNINGS_AS_ERRORS "Treat warnings as errors in localsigma's own targets" OFF)
option(LOCALSIGMA_SANITIZE "Build localsigma's own targets with ASan + UBSan" OFF)

# ---------------------------------------------------------------------------
# Dependencies
# ---------------------------------------------------------------------------
find_package(glm REQUIRED)

# ---------------------------------------------------------------------------
# The library (header-only)
# ---------------------------------------------------------------------------
add_library(localsigma INTERFACE)
add_library(localsigma::localsigma ALIAS localsigma)

target_compile_features(localsigma INTERFACE cxx_std_20)
target_include_directories(localsigma INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(localsigma INTERFACE glm::glm)
# CUDA sources compiled by nvcc (docs/conventions.md §8). cxx_std_20 reaches C++ sources only,
# and CMake 3.25 has no C++20 flag for nvcc (cuda_std_20 and CUDA_STANDARD 20 add nothing), so the
# dialect is passed here: -std=c++20 unless the consuming target asks for a newer CUDA_STANDARD
# (a second, equal -std is accepted by nvcc). --expt-relaxed-constexpr: the device path calls
# constexpr host functions of the standard library (std::numeric_limits, std::max, std::clamp,
# std::array, std::span, std::get_if). No warning suppression is needed: the library's headers
# compile without nvcc warnings (GLM's #20012 is suppressed around its #include, core/config.hpp).
set(_localsigma_nvcc "$<COMPILE_LANG_AND_ID:CUDA,NVIDIA>")
set(_localsigma_cuda_std "$<TARGET_PROPERTY:CUDA_STANDARD>")
target_compile_options(localsigma INTERFACE
  "$<$<AND:${_localsigma_nvcc},$<NOT:$<OR:$<STREQUAL:${_localsigma_cuda_std},23>,$<STREQUAL:${_localsigma_cuda_std},26>>>>:-std=c++20>"
  "$<${_localsigma_nvcc}:--expt-relaxed-constexpr>")
unset(_localsigma_nvcc)
unset(_localsigma_cuda_std)

# ---------------------------------------------------------------------------
# Options for localsigma's *own* targets (tests, examples, benchmarks).
# Not installed, not exported, never seen by consumers of localsigma.
# Link it: target_link_libraries(<tgt> PRIVATE localsigma_project_warnings)
# It carries the warning flags, -Werror (LOCALSIGMA_WARNINGS_AS_ERRORS) and
# the sanitizer compile+link flags (LOCALSIGMA_SANITIZE).
# ---------------------------------------------------------------------------
add_library(localsigma_project_warnings INTERFACE)

if(MSVC)
  target_compile_options(localsigma_project_warnings INTERFACE
    /W4 /permissive-
    $<$<BOOL:${LOCALSIGMA_WARNINGS_AS_ERRORS}>:/WX>)
else()
  target_compile_options(localsigma_project_warnings INTERFACE
    -Wall -Wextra -Wpedantic -Wshadow
    $<$<BOOL:${LOCALSIGMA_WARNINGS_AS_ERRORS}>:-Werror>)
endif()

if(LOCALSIGMA_SANITIZE)
  if(MSVC)
    message(FATAL_ERROR "LOCALSIGMA_SANITIZE is only supported with GCC or Clang")
  endif()
  set(_localsigma_sanitize_flags
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_compile_options(localsigma_project_warnings INTERFACE ${_localsigma_sanitize_flags})
  target_link_options(localsigma_project_warnings INTERFACE ${_localsigma_sanitize_flags})
  # GCC's sanitizer instrumentation produces false-positive
  # -Wmaybe-uninitialized warnings (e.g. inside libstdc++'s <regex>).
  target_compile_options(localsigma_project_warnings INTERFACE
    $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  unset(_localsigma_sanitize_flags)
endif()

# ---------------------------------------------------------------------------
# Install + package config
# ---------------------------------------------------------------------------
set(LOCALSIGMA_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/localsigma"
  CACHE STRING "Install directory for localsigma's CMake package files")
mark_as_advanced(LOCALSIGMA_INSTALL_CMAKEDIR)

install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS localsigma EXPORT localsigmaTargets)
install(EXPORT localsigmaTargets
  NAMESPACE localsigma::
  DESTINATION ${LOCALSIGMA_INSTALL_CMAKEDIR})

configure_package_config_file(
  ${CMAKE_CURRENT_SOURCE_DIR}/cmake/localsigmaConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/localsigmaConfig.cmake
  INSTALL_DESTINATION ${LOCALSIGMA_INSTALL_CMAKEDIR})
write_basic_package_version_file(
  ${CMAKE_CURRENT_BINARY_DIR}/localsigmaConfigVersion.cmake
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMajorVersion
  ARCH_INDEPENDENT)
install(FILES
  ${CMAKE_CURRENT_BINARY_DIR}/localsigmaConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/localsigmaConfigVersion.cmake
  DESTINATION ${LOCALSIGMA_INSTALL_CMAKEDIR})
install(FILES LICENSE README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)

# ---------------------------------------------------------------------------
# Tests, examples, benchmarks (only when their CMakeLists.txt exist)
# ---------------------------------------------------------------------------
if(LOCALSIGMA_BUILD_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
  enable_testing()
  add_subdirectory(tests)
endif()

if(LOCALSIGMA_BUILD_PROBE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/examples/probe/CMakeLists.txt)
  add_subdirectory(examples/probe)
endif()

if(LOCALSIGMA_BUILD_EXAMPLES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/examples/CMakeLists.txt)
  add_subdirectory(examples)
endif()

if(LOCALSIGMA_BUILD_PYTHON AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python)
endif()

if(LOCALSIGMA_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt)
  add_subdirectory(benchmarks)
endif()
