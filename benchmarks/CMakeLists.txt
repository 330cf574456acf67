# localsigma benchmarks. Included from the top-level CMakeLists.txt when
# LOCALSIGMA_BUILD_BENCHMARKS is ON.
#
# Measure in a Release build (CMake's Release flags for GCC/Clang: -O3 -DNDEBUG),
# without -march=native so that figures are reproducible on the CI machine:
#   cmake -S . -B build/bench -G Ninja -DCMAKE_BUILD_TYPE=Release \
#     -DLOCALSIGMA_BUILD_TESTS=OFF -DLOCALSIGMA_BUILD_EXAMPLES=OFF -DLOCALSIGMA_BUILD_BENCHMARKS=ON
#   cmake --build build/bench --target localsigma-bench-sigma -j2
#   taskset -c 1 build/bench/benchmarks/localsigma-bench-sigma \
#     --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
# docs/performance.md has the measured table and its analysis.

find_package(benchmark REQUIRED)

add_executable(localsigma-bench-sigma sigma_cost.cpp)
target_link_libraries(localsigma-bench-sigma PRIVATE
  localsigma::localsigma
  localsigma_project_warnings
  benchmark::benchmark)
target_compile_features(localsigma-bench-sigma PRIVATE cxx_std_20)

if(CMAKE_BUILD_TYPE AND NOT CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo)$")
  message(STATUS "localsigma-bench-sigma: CMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}; "
                 "its timings are only meaningful in a Release build")
endif()

# Smoke test (when the tests are built): the binary runs every benchmark once, very briefly,
# and prints its summary. It checks that the benchmark works, not the timings (never fails on
# a MISS).
if(LOCALSIGMA_BUILD_TESTS)
  add_test(NAME bench_sigma_smoke
    COMMAND localsigma-bench-sigma --benchmark_min_time=0.001)
  set_tests_properties(bench_sigma_smoke PROPERTIES
    LABELS benchmarks
    TIMEOUT 120
    PASS_REGULAR_EXPRESSION "agreement of the methods")
endif()

# MERL lookups and sigma (docs/merl.md).
add_executable(localsigma-bench-merl merl_cost.cpp)
target_link_libraries(localsigma-bench-merl PRIVATE
  localsigma::localsigma localsigma_project_warnings benchmark::benchmark)
target_compile_features(localsigma-bench-merl PRIVATE cxx_std_20)

# Construction of the models that fit tables at construction, against one eval (docs/performance.md).
add_executable(localsigma-bench-construct construction_cost.cpp)
target_link_libraries(localsigma-bench-construct PRIVATE
  localsigma::localsigma localsigma_project_warnings benchmark::benchmark)
target_compile_features(localsigma-bench-construct PRIVATE cxx_std_20)
if(LOCALSIGMA_BUILD_TESTS)
  add_test(NAME bench_construct_smoke COMMAND localsigma-bench-construct --benchmark_min_time=0.001)
  set_tests_properties(bench_construct_smoke PROPERTIES LABELS benchmarks TIMEOUT 120
    PASS_REGULAR_EXPRESSION "construction against one eval")
endif()

# Example renderer throughput (docs/renderer.md §8): pt paths/s and mlt mutations/s per
# core per scene, local vs global sigma side by side. Needs the renderer (LOCALSIGMA_BUILD_EXAMPLES).
if(TARGET lsr_render)
  add_executable(localsigma-bench-renderer renderer_throughput.cpp)
  target_link_libraries(localsigma-bench-renderer PRIVATE lsr_render localsigma_project_warnings benchmark::benchmark)
  if(LOCALSIGMA_BUILD_TESTS)
    add_test(NAME bench_renderer_smoke COMMAND localsigma-bench-renderer --benchmark_min_time=0.001)
    set_tests_properties(bench_renderer_smoke PROPERTIES LABELS benchmarks TIMEOUT 300
      PASS_REGULAR_EXPRESSION "local/global cost per mutation")
  endif()
endif()

# The C++ side of the Python module's speed check (benchmarks/python_sigma.py, docs/python.md):
# the module's local_sigma loop without Python. Needs nlohmann/json (material text).
find_package(nlohmann_json 3 QUIET)
if(nlohmann_json_FOUND)
  add_executable(localsigma-bench-python-baseline python_baseline.cpp)
  target_link_libraries(localsigma-bench-python-baseline PRIVATE
    localsigma::localsigma nlohmann_json::nlohmann_json localsigma_project_warnings benchmark::benchmark)
  target_compile_features(localsigma-bench-python-baseline PRIVATE cxx_std_20)
  if(LOCALSIGMA_BUILD_TESTS AND TARGET localsigma_python_core)
    add_test(NAME bench_python_smoke
      COMMAND ${LOCALSIGMA_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python_sigma.py --rows 2000 --repeats 1
              --baseline $<TARGET_FILE:localsigma-bench-python-baseline>)
    set_tests_properties(bench_python_smoke PROPERTIES LABELS "benchmarks;python" TIMEOUT 120
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python" PASS_REGULAR_EXPRESSION "python/c\\+\\+")
  endif()
endif()
