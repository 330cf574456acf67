# localsigma tests. Included from the top-level CMakeLists.txt when
# LOCALSIGMA_BUILD_TESTS is ON (enable_testing() is called there).

find_package(Catch2 REQUIRED)
find_package(nlohmann_json 3 QUIET)
include(Catch)

# ---------------------------------------------------------------------------
# Catch2 main, compiled once.
# ---------------------------------------------------------------------------
# Catch2's own implementation is not under test: it is compiled without optimisation, without the
# project's warning flags and without the sanitizers' instrumentation (it still links into the
# sanitized test executables). With GCC 12 that is 19 s instead of 32 s (-O2) or 86 s (ASan +
# UBSan at -O1) on one core.
add_library(localsigma_catch_main STATIC catch_main.cpp)
target_link_libraries(localsigma_catch_main PUBLIC Catch2::Catch2)
target_compile_features(localsigma_catch_main PUBLIC cxx_std_20)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(localsigma_catch_main PRIVATE -O0)
endif()

# ---------------------------------------------------------------------------
# Catch2's header, precompiled once per build and reused by every test target compiled with the
# same flags (CMake's REUSE_FROM). Parsing catch.hpp takes about 1.4 s of each test's compile with
# GCC 12; reading the precompiled header takes a tenth of that. A test target whose flags differ
# (the sanitizer build's -O1 tests below) parses the header itself. -Winvalid-pch reports a
# precompiled header that GCC refuses to use, without failing the build: the tests' verdicts do
# not depend on it, only their compile time.
# ---------------------------------------------------------------------------
option(LOCALSIGMA_TEST_PCH "Precompile Catch2's header for the test executables" ON)
if(LOCALSIGMA_TEST_PCH)
  add_library(localsigma_catch_pch OBJECT catch_pch.cpp)
endif()

# The unit tests at -O1 (the ci preset): GCC 12 compiles them in about 30 % less time than at -O2
# (sigma/float_test.cpp: 22.5 s against 31.7 s on one core) and they run for about a minute in all
# either way; -O1 keeps the flow analysis that -Wmaybe-uninitialized needs. The renderer's tests
# (examples/renderer) keep the build's flags: their statistical runs are the CI's longest.
option(LOCALSIGMA_UNIT_TESTS_O1 "Compile the unit tests (tests/) at -O1 (not with LOCALSIGMA_SANITIZE)" OFF)

# localsigma_test_setup(<target>): what every unit test target links and its compile definitions;
# the precompiled header target is set up the same way, so that its header is valid for them.
function(localsigma_test_setup tgt)
  if(LOCALSIGMA_UNIT_TESTS_O1 AND NOT LOCALSIGMA_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${tgt} PRIVATE -O1)
  endif()
  target_link_libraries(${tgt} PRIVATE
    localsigma::localsigma
    localsigma_project_warnings
    Catch2::Catch2)
  if(TARGET nlohmann_json::nlohmann_json)
    target_link_libraries(${tgt} PRIVATE nlohmann_json::nlohmann_json)
  endif()
  target_compile_definitions(${tgt} PRIVATE
    LOCALSIGMA_CMAKE_VERSION="${PROJECT_VERSION}"
    LOCALSIGMA_PROJECT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    LOCALSIGMA_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}/tests")
endfunction()

if(LOCALSIGMA_TEST_PCH)
  localsigma_test_setup(localsigma_catch_pch)
  target_precompile_headers(localsigma_catch_pch PRIVATE <catch2/catch.hpp>)
endif()

# localsigma_test_use_pch(<target> <pch target>): reuse a precompiled Catch2 header (no-op
# without LOCALSIGMA_TEST_PCH). examples/renderer owns a second one for its tests' flags.
function(localsigma_test_use_pch tgt pch)
  if(LOCALSIGMA_TEST_PCH)
    target_precompile_headers(${tgt} REUSE_FROM ${pch})
    if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
      target_compile_options(${tgt} PRIVATE -Winvalid-pch -Wno-error=invalid-pch)
    endif()
  endif()
endfunction()

# ---------------------------------------------------------------------------
# Unit tests: every tests/<area>/<stem>_test.cpp -> executable test_<area>_<stem>
# Each Catch TEST_CASE becomes one CTest test named "test_<area>_<stem>:<case>",
# labelled <area> (so `ctest -L core` runs one area).
# ---------------------------------------------------------------------------
file(GLOB_RECURSE LOCALSIGMA_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(SORT LOCALSIGMA_TEST_SOURCES)

# The sanitizer build compiles at -O0 (preset asan): GCC 12 instruments at -O1 for more than twice
# as long. These tests run long enough that -O1 costs less in total (compile + run, measured in
# the CI configuration: test_bsdf_layered 68 s at -O1 against 139 s at -O0, test_bsdf_ctd 67 s
# against 81 s, test_bsdf_furnace 25 s against 40 s; at -O0 test_bsdf_sampling compiles in 11 s
# and runs 53 s, test_bsdf_microfacet 6 s and 16 s, and -O1 about doubles the one and divides
# the other by three).
set(LOCALSIGMA_SANITIZE_O1_TESTS test_bsdf_layered test_bsdf_ctd test_bsdf_furnace test_bsdf_sampling
  test_bsdf_microfacet)

# Tests whose verdicts are identities between two numerical routes through the same code — float
# against double for every model and method (sigma/float_test.cpp), σ alone against the full
# estimator bit for bit (sigma/sigma_only_test.cpp) — are built and run in the optimised build
# only: they are the two longest compiles of the sanitizer build (48 s and 42 s on one core), and
# the estimator and model code they call runs under the sanitizers in the other tests.
set(LOCALSIGMA_SANITIZE_SKIPPED_TESTS test_sigma_float test_sigma_sigma_only)

set(LOCALSIGMA_TEST_TARGETS "")
foreach(src IN LISTS LOCALSIGMA_TEST_SOURCES)
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${src})
  get_filename_component(area ${rel} DIRECTORY)
  get_filename_component(name ${rel} NAME)
  string(REGEX REPLACE "_test\\.cpp$" "" stem "${name}")
  if(area STREQUAL "")
    set(exe "test_${stem}")
    set(label "misc")
  else()
    string(REPLACE "/" "_" area_id "${area}")
    set(exe "test_${area_id}_${stem}")
    string(REGEX REPLACE "/.*$" "" label "${area}")
  endif()
  string(MAKE_C_IDENTIFIER "${exe}" exe)
  if(TARGET ${exe})
    message(FATAL_ERROR "Two test sources map to the same target name '${exe}' (${rel})")
  endif()

  if(LOCALSIGMA_SANITIZE AND exe IN_LIST LOCALSIGMA_SANITIZE_SKIPPED_TESTS)
    continue()
  endif()
  add_executable(${exe} ${src})
  localsigma_test_setup(${exe})
  target_link_libraries(${exe} PRIVATE localsigma_catch_main)
  if(LOCALSIGMA_SANITIZE AND exe IN_LIST LOCALSIGMA_SANITIZE_O1_TESTS)
    target_compile_options(${exe} PRIVATE -O1)
  else()
    localsigma_test_use_pch(${exe} localsigma_catch_pch)
  endif()
  # Catch2 2.13's catch_discover_tests has no DISCOVERY_TIMEOUT option;
  # discovery runs the executable with --list-test-names-only at build time.
  catch_discover_tests(${exe}
    TEST_PREFIX "${exe}:"
    PROPERTIES LABELS "${label}")
  list(APPEND LOCALSIGMA_TEST_TARGETS ${exe})
endforeach()

# Convenience target: build every unit test executable.
add_custom_target(localsigma_tests)
if(LOCALSIGMA_TEST_TARGETS)
  add_dependencies(localsigma_tests ${LOCALSIGMA_TEST_TARGETS})
endif()

# ---------------------------------------------------------------------------
# Documentation examples (README.md, docs/hslt.md): extracted, built and run.
# ---------------------------------------------------------------------------
include(${PROJECT_SOURCE_DIR}/cmake/DocExample.cmake)
localsigma_doc_example(readme_example "${PROJECT_SOURCE_DIR}/README.md" readme-example)
localsigma_doc_example(hslt_doc_example "${PROJECT_SOURCE_DIR}/docs/hslt.md" hslt-example)
localsigma_doc_example(custom_bsdf_doc_example "${PROJECT_SOURCE_DIR}/docs/custom_bsdf.md" custom-bsdf-example)

# ---------------------------------------------------------------------------
# Consumer tests: a tiny external project (tests/consumer) using
# localsigma::localsigma (a) via add_subdirectory and (b) via find_package
# after `cmake --install` into ${PROJECT_BINARY_DIR}/consumer-prefix.
# ---------------------------------------------------------------------------
set(LOCALSIGMA_CONSUMER_PREFIX "${PROJECT_BINARY_DIR}/consumer-prefix")
set(_consumer_common
  -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
  -DGENERATOR=${CMAKE_GENERATOR}
  -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DEXPECTED_VERSION=${PROJECT_VERSION})

add_test(NAME consumer_install
  COMMAND ${CMAKE_COMMAND}
    -DMODE=install
    -DLOCALSIGMA_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DPREFIX=${LOCALSIGMA_CONSUMER_PREFIX}
    ${_consumer_common}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(consumer_install PROPERTIES
  FIXTURES_SETUP localsigma_installed
  LABELS "consumer")

add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND}
    -DMODE=find_package
    -DPREFIX=${LOCALSIGMA_CONSUMER_PREFIX}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-find_package
    ${_consumer_common}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(consumer_find_package PROPERTIES
  FIXTURES_REQUIRED localsigma_installed
  LABELS "consumer"
  TIMEOUT 600)

add_test(NAME consumer_add_subdirectory
  COMMAND ${CMAKE_COMMAND}
    -DMODE=add_subdirectory
    -DLOCALSIGMA_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-add_subdirectory
    ${_consumer_common}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(consumer_add_subdirectory PROPERTIES
  LABELS "consumer"
  TIMEOUT 600)

# The CUDA consumer (tests/consumer/cuda): a .cu project that links localsigma::localsigma and
# adds no flag of its own, against the installed package and with add_subdirectory. Registered
# only when CMake finds a CUDA compiler; without one the C++ consumers above are the whole check.
option(LOCALSIGMA_CUDA_TESTS "Build the CUDA tests when a CUDA compiler is found" ON)
include(CheckLanguage)
if(LOCALSIGMA_CUDA_TESTS)
  check_language(CUDA)
endif()
if(LOCALSIGMA_CUDA_TESTS AND CMAKE_CUDA_COMPILER)
  if(DEFINED CMAKE_CUDA_ARCHITECTURES)
    set(_consumer_cuda_arch "${CMAKE_CUDA_ARCHITECTURES}")
  else()
    set(_consumer_cuda_arch 75-virtual)  # PTX only, as the CUDA tests below
  endif()
  set(_consumer_cuda_common
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer/cuda
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DCUDA_COMPILER=${CMAKE_CUDA_COMPILER}
    "-DCUDA_ARCHITECTURES=${_consumer_cuda_arch}"
    -DEXPECTED_VERSION=${PROJECT_VERSION})
  add_test(NAME consumer_cuda_find_package
    COMMAND ${CMAKE_COMMAND}
      -DMODE=find_package
      -DPREFIX=${LOCALSIGMA_CONSUMER_PREFIX}
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-cuda-find_package
      ${_consumer_cuda_common}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
  set_tests_properties(consumer_cuda_find_package PROPERTIES
    FIXTURES_REQUIRED localsigma_installed
    LABELS "consumer;cuda"
    TIMEOUT 600)
  add_test(NAME consumer_cuda_add_subdirectory
    COMMAND ${CMAKE_COMMAND}
      -DMODE=add_subdirectory
      -DLOCALSIGMA_SOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-cuda-add_subdirectory
      ${_consumer_cuda_common}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
  set_tests_properties(consumer_cuda_add_subdirectory PROPERTIES
    LABELS "consumer;cuda"
    TIMEOUT 600)
else()
  message(STATUS "localsigma: no CUDA compiler found; the CUDA consumer tests are not registered")
endif()

# ---------------------------------------------------------------------------
# Layering (tests/packaging/layering_check.cmake): every #include of a public header points
# core -> bsdf -> sigma -> hslt -> io (docs/architecture.md); the self-test shows the check
# reports wrong-way includes. Both read files only (milliseconds).
# ---------------------------------------------------------------------------
add_test(NAME header_layering
  COMMAND ${CMAKE_COMMAND} -DMODE=check -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
    -P ${CMAKE_CURRENT_SOURCE_DIR}/packaging/layering_check.cmake)
add_test(NAME header_layering_selftest
  COMMAND ${CMAKE_COMMAND} -DMODE=selftest -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/packaging/layering_check.cmake)
set_tests_properties(header_layering header_layering_selftest PROPERTIES LABELS "packaging")

# ---------------------------------------------------------------------------
# The speed-up estimator of benchmarks/convergence.py on synthetic error curves
# (benchmarks/test_convergence.py; python3's standard library only, well under a second).
# ---------------------------------------------------------------------------
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  add_test(NAME convergence_estimator_selftest
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/benchmarks/test_convergence.py)
  set_tests_properties(convergence_estimator_selftest PROPERTIES LABELS "python" TIMEOUT 60)
else()
  message(STATUS "python3 not found: convergence_estimator_selftest not registered")
endif()

# ---------------------------------------------------------------------------
# Header checks as a consumer compiles them (tests/packaging/header_check.cmake), with the
# project's compiler and, when installed, the other of g++/clang++:
#  - header_cxx17_<compiler>: below C++20 the only diagnostic is the library's one-line #error;
#  - header_warnings_<compiler>: every public header, its templates instantiated for every
#    model in float and double, is clean under -Wall -Wextra -Wpedantic -Wconversion
#    -Wsign-conversion -Wshadow -Werror (non-system include of the library).
# The list of headers is globbed at configure time, so a new header is checked automatically.
# ---------------------------------------------------------------------------
file(GLOB_RECURSE _public_headers CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/include
  ${PROJECT_SOURCE_DIR}/include/localsigma/*.hpp)
list(SORT _public_headers)
set(_includes "")
foreach(h IN LISTS _public_headers)
  if(h STREQUAL "localsigma/io/material_json.hpp" AND NOT TARGET nlohmann_json::nlohmann_json)
    continue()  # needs nlohmann/json
  endif()
  string(APPEND _includes "#include <${h}>\n")
endforeach()
set(_cxx17_src "${CMAKE_CURRENT_BINARY_DIR}/header_check_cxx17.cpp")
set(_warn_src "${CMAKE_CURRENT_BINARY_DIR}/header_check_warnings.cpp")
file(CONFIGURE OUTPUT ${_cxx17_src} CONTENT
  "// Generated by tests/CMakeLists.txt: every public header, compiled as C++17.\n${_includes}int main() { return 0; }\n")
file(CONFIGURE OUTPUT ${_warn_src} CONTENT
  "// Generated by tests/CMakeLists.txt: every public header, templates instantiated.\n${_includes}#include \"${CMAKE_CURRENT_SOURCE_DIR}/packaging/instantiate_all.hpp\"\nint main() { return localsigma_header_check::instantiate_all() > 0 ? 0 : 1; }\n")

get_target_property(_glm_includes glm::glm INTERFACE_INCLUDE_DIRECTORIES)
set(_system_includes "")
if(_glm_includes)
  list(APPEND _system_includes ${_glm_includes})
endif()
if(TARGET nlohmann_json::nlohmann_json)
  get_target_property(_json_includes nlohmann_json::nlohmann_json INTERFACE_INCLUDE_DIRECTORIES)
  if(_json_includes)
    list(APPEND _system_includes ${_json_includes})
  endif()
endif()
if(_system_includes)
  list(REMOVE_ITEM _system_includes ${CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES})  # (-isystem /usr/include breaks libstdc++)
  list(REMOVE_DUPLICATES _system_includes)
endif()
string(REPLACE ";" "\\;" _system_includes_arg "${_system_includes}")

set(_check_compilers "${CMAKE_CXX_COMPILER}")
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  find_program(LOCALSIGMA_CLANGXX NAMES clang++ clang++-14 clang++-15 clang++-16)
  if(LOCALSIGMA_CLANGXX)
    list(APPEND _check_compilers "${LOCALSIGMA_CLANGXX}")
  endif()
elseif(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  find_program(LOCALSIGMA_GXX NAMES g++ g++-12)
  if(LOCALSIGMA_GXX)
    list(APPEND _check_compilers "${LOCALSIGMA_GXX}")
  endif()
endif()
if(NOT MSVC)
  foreach(cc IN LISTS _check_compilers)
    get_filename_component(_cc_name "${cc}" NAME)
    string(REPLACE "+" "x" _cc_id "${_cc_name}")
    string(MAKE_C_IDENTIFIER "${_cc_id}" _cc_id)
    foreach(mode cxx17 warnings)
      if(mode STREQUAL "cxx17")
        set(_src ${_cxx17_src})
      else()
        set(_src ${_warn_src})
      endif()
      add_test(NAME header_${mode}_${_cc_id}
        COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DCOMPILER=${cc} -DSOURCE=${_src}
          -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include "-DSYSTEM_INCLUDES=${_system_includes_arg}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/packaging/header_check.cmake)
      set_tests_properties(header_${mode}_${_cc_id} PROPERTIES LABELS "packaging" TIMEOUT 600)
    endforeach()
    # compile-time method selection: an unsupported method is one readable static_assert
    # (standard C++: checked with the project's compiler only, to keep the CI cost small)
    if(NOT cc STREQUAL CMAKE_CXX_COMPILER)
      continue()
    endif()
    foreach(case 0 1 2)
      if(case EQUAL 1)
        set(_expect "Method::analytic needs the model's eval_jet")
      elseif(case EQUAL 2)
        set(_expect "Method::dual needs eval templated on the scalar")
      else()
        set(_expect "")
      endif()
      add_test(NAME unsupported_method_${case}_${_cc_id}
        COMMAND ${CMAKE_COMMAND} -DMODE=expect_error -DCOMPILER=${cc} -DCASE=${case} "-DEXPECT=${_expect}"
          -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/packaging/unsupported_method.cpp
          -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include "-DSYSTEM_INCLUDES=${_system_includes_arg}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/packaging/header_check.cmake)
      set_tests_properties(unsupported_method_${case}_${_cc_id} PROPERTIES LABELS "packaging" TIMEOUT 600)
    endforeach()
  endforeach()
endif()

# ---------------------------------------------------------------------------
# CUDA: tests/cuda/analytic_kernel.cu evaluates f and σ of the device-capable analytic models
# in a kernel (docs/conventions.md §8). Built only when CMake finds a CUDA compiler; the
# CPU-only build never needs one.
#  - cuda_host_body: the kernel's body run on the host against the library on the host;
#  - cuda_kernel (label gpu): the kernel on the GPU against the host run; skipped (exit code 77)
#    without a CUDA device;
#  - cuda_host_call_ok, cuda_host_call_break: the flags catch a host-only call on the device path;
#  - cuda_host_only_model_*: a model without device code reached from a kernel does not compile
#    (tests/cuda/host_only_model.cu), and its annotated twin gives the host's σ on a GPU.
# ---------------------------------------------------------------------------
if(LOCALSIGMA_CUDA_TESTS AND NOT LOCALSIGMA_SANITIZE)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      # PTX only (no ptxas at build time: the test kernel is large, and CI has no GPU); the driver
      # JIT-compiles it for the GPU it finds. 75: the oldest architecture CUDA 13 still targets.
      set(CMAKE_CUDA_ARCHITECTURES 75-virtual)
    endif()
    enable_language(CUDA)
    # The CUDA targets get -std=c++20 and --expt-relaxed-constexpr from localsigma::localsigma
    # (CMakeLists.txt), as a consumer's do; no warning is suppressed. --Werror=all-warnings: any
    # nvcc warning from the library's headers on these kernels fails the build.
    set(_cuda_target_flags --Werror=all-warnings)
    # The nvcc command lines below compile without CMake's target: the documented flags
    # (docs/conventions.md §8), and for cuda_host_call_* also the warnings as errors.
    set(_cuda_nvcc_flags -std=c++20 --expt-relaxed-constexpr)
    set(_cuda_test_flags ${_cuda_nvcc_flags} ${_cuda_target_flags})
    add_executable(test_cuda_analytic cuda/analytic_kernel.cu)
    target_compile_options(test_cuda_analytic PRIVATE ${_cuda_target_flags})
    target_link_libraries(test_cuda_analytic PRIVATE localsigma::localsigma)
    add_test(NAME cuda_host_body COMMAND test_cuda_analytic --host)
    set_tests_properties(cuda_host_body PROPERTIES LABELS "cuda")
    add_test(NAME cuda_kernel COMMAND test_cuda_analytic --device)
    set_tests_properties(cuda_kernel PROPERTIES LABELS "cuda;gpu" SKIP_RETURN_CODE 77)
    # The device-path check can fail (tests/cuda/host_call_break.cu, PTX of a tiny file, ~1 s):
    # with the flags above, a host-only call from a LOCALSIGMA_HOST_DEVICE template instantiated
    # in a kernel is a compile error; without the call the file compiles.
    foreach(case ok break)
      if(case STREQUAL "break")
        set(_break 1)
      else()
        set(_break 0)
      endif()
      add_test(NAME cuda_host_call_${case}
        COMMAND ${CMAKE_CUDA_COMPILER} ${_cuda_test_flags} -arch=compute_75 -ptx -DLOCALSIGMA_BREAK=${_break}
          -I ${PROJECT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/cuda/host_call_break.cu -o ${CMAKE_CURRENT_BINARY_DIR}/host_call_${case}.ptx)
      set_tests_properties(cuda_host_call_${case} PROPERTIES LABELS "cuda")
    endforeach()
    set_tests_properties(cuda_host_call_break PROPERTIES
      PASS_REGULAR_EXPRESSION "calling a __host__ function[^\n]*on_device_path")

    # A user model reached from a kernel (tests/cuda/host_only_model.cu). Case 0, the annotated
    # twin, is built and run (label gpu: skipped without a device); cases 1-6 leave eval or
    # eval_jet unmarked and must stop nvcc with its error naming the model and
    # model_call_needs_LOCALSIGMA_HOST_DEVICE (bsdf/concepts.hpp), with the documented flags
    # alone (no --Werror: the error must not depend on the user's warning settings); cases 7-9
    # put the library's host-only models in a kernel and must stop ptxas (-cubin for sm_75: that
    # check is where device code is linked).
    add_executable(test_cuda_host_only_model cuda/host_only_model.cu)
    target_compile_options(test_cuda_host_only_model PRIVATE ${_cuda_target_flags})
    target_link_libraries(test_cuda_host_only_model PRIVATE localsigma::localsigma)
    add_test(NAME cuda_host_only_model_twin COMMAND test_cuda_host_only_model)
    set_tests_properties(cuda_host_only_model_twin PROPERTIES LABELS "cuda;gpu" SKIP_RETURN_CODE 77)
    set(_host_only_cases 1:dual:eval 2:finite_difference:eval 3:analytic:eval_jet 4:eval_with_sigma:eval
      5:mixture_view:eval_jet 6:layered_value:eval_jet 7:library_mixture 8:library_any 9:library_layered)
    foreach(entry IN LISTS _host_only_cases)
      string(REPLACE ":" ";" entry "${entry}")
      list(GET entry 0 _case)
      list(GET entry 1 _name)
      if(_case LESS 7)
        list(GET entry 2 _member)
        set(_out -arch=compute_75 -ptx -o ${CMAKE_CURRENT_BINARY_DIR}/host_only_model_${_case}.ptx)
        # #20011 names the model's function and the library's caller on one line; #20014 gives
        # the instantiation chain, whose first entry names both.
        set(_expect "error: calling a __host__ function.*model_call_needs_LOCALSIGMA_HOST_DEVICE::${_member}[^_a-z][^\n]*UserGgx")
      else()
        set(_out -arch=sm_75 -cubin -o ${CMAKE_CURRENT_BINARY_DIR}/host_only_model_${_case}.cubin)
        set(_expect "Unresolved extern function 'localsigma_host_only_model_in_device_code'")
      endif()
      add_test(NAME cuda_host_only_model_${_name}
        COMMAND ${CMAKE_CUDA_COMPILER} ${_cuda_nvcc_flags} -DLOCALSIGMA_CASE=${_case} ${_out}
          -I ${PROJECT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/cuda/host_only_model.cu)
      set_tests_properties(cuda_host_only_model_${_name} PROPERTIES LABELS "cuda" PASS_REGULAR_EXPRESSION "${_expect}")
    endforeach()
  else()
    message(STATUS "localsigma: no CUDA compiler found; the CUDA test is not built")
  endif()
endif()
