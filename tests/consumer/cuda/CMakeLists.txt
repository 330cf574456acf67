# A minimal downstream CUDA project: one .cu file that links localsigma::localsigma and nothing
# else of its own (no -std, no --expt-relaxed-constexpr, no warning suppression): the dialect and
# the nvcc flags must all come from the target (CMakeLists.txt, docs/conventions.md §8).
#
#   add_subdirectory mode:  -DLOCALSIGMA_SOURCE_DIR=/path/to/localsigma
#   find_package mode:      -DCMAKE_PREFIX_PATH=/path/to/install/prefix
#
# Driven by tests/consumer/run_consumer.cmake (CTest tests consumer_cuda_*).
cmake_minimum_required(VERSION 3.25)
project(localsigma_cuda_consumer LANGUAGES CXX CUDA)

set(LOCALSIGMA_SOURCE_DIR "" CACHE PATH "localsigma source tree (add_subdirectory mode)")
set(EXPECTED_VERSION "" CACHE STRING "Version localsigma must report")
set(EXPECTED_PREFIX "" CACHE PATH "Prefix localsigma's package config must come from (find_package mode)")

if(LOCALSIGMA_SOURCE_DIR)
  add_subdirectory(${LOCALSIGMA_SOURCE_DIR} localsigma)
else()
  include(${CMAKE_CURRENT_LIST_DIR}/../find_installed.cmake)
endif()

add_executable(consumer main.cu)
target_link_libraries(consumer PRIVATE localsigma::localsigma)
# The consumer's own choice, not the library's: any nvcc warning from localsigma's headers on
# this kernel fails the build.
target_compile_options(consumer PRIVATE $<$<COMPILE_LANG_AND_ID:CUDA,NVIDIA>:--Werror=all-warnings>)
