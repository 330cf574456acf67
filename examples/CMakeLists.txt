# localsigma examples. Included from the top-level CMakeLists.txt when
# LOCALSIGMA_BUILD_EXAMPLES is ON.
#
# localsigma-probe needs nlohmann/json (Debian: nlohmann-json3-dev) for
# include/localsigma/io/material_json.hpp; the core library does not.

find_package(nlohmann_json 3 REQUIRED)

# ---------------------------------------------------------------------------
# localsigma-probe: local sigma of a JSON material at given configurations
# (docs/probe.md).
# ---------------------------------------------------------------------------
add_executable(localsigma-probe probe/localsigma_probe.cpp)
target_link_libraries(localsigma-probe PRIVATE
  localsigma::localsigma
  nlohmann_json::nlohmann_json
  localsigma_project_warnings)
install(TARGETS localsigma-probe RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# ---------------------------------------------------------------------------
# Command-line tests of the probe (examples/probe/probe_cli_test.sh, plain
# bash + awk). Registered when the tests are built: the top-level
# CMakeLists.txt calls enable_testing() exactly then (it does not
# include(CTest), so BUILD_TESTING is not set).
# ---------------------------------------------------------------------------
if(LOCALSIGMA_BUILD_TESTS)
  find_program(LOCALSIGMA_BASH bash)
  if(LOCALSIGMA_BASH)
    set(_probe_cases
      help
      ndf_sigma_equals_alpha
      query_formats_agree
      bad_json
      unknown_model
      bad_flag
      stdin_bad_line
      hostile_input
      ctd
      layered_internal_reflections)
    foreach(case IN LISTS _probe_cases)
      add_test(NAME probe_cli_${case}
        COMMAND ${LOCALSIGMA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/probe/probe_cli_test.sh
                $<TARGET_FILE:localsigma-probe> ${case})
      set_tests_properties(probe_cli_${case} PROPERTIES
        LABELS "examples"
        TIMEOUT 60)
    endforeach()
    unset(_probe_cases)
  else()
    message(WARNING "bash not found: the localsigma-probe command-line tests are not registered")
  endif()
endif()

# ===========================================================================
# MERL measured materials (docs/merl.md).
#   localsigma-merl-bake      bake a JSON material into a MERL file / --info a file
#   localsigma-merl-nickel    data of docs/merl_nickel.png (gnuplot: docs/merl_nickel.gp)
#   localsigma-merl-accuracy  the sigma accuracy tables of docs/merl.md
# ===========================================================================
add_executable(localsigma-merl-bake merl/merl_bake.cpp)
target_link_libraries(localsigma-merl-bake PRIVATE
  localsigma::localsigma nlohmann_json::nlohmann_json localsigma_project_warnings)
add_executable(localsigma-merl-nickel merl/merl_nickel_plot.cpp)
target_link_libraries(localsigma-merl-nickel PRIVATE localsigma::localsigma localsigma_project_warnings)

if(LOCALSIGMA_BUILD_TESTS)
  find_program(LOCALSIGMA_MERL_BASH bash)
  if(LOCALSIGMA_MERL_BASH)
    foreach(case IN ITEMS bake_info bad_material bad_file nickel_data)
      add_test(NAME merl_cli_${case}
        COMMAND ${LOCALSIGMA_MERL_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/merl/merl_cli_test.sh
                $<TARGET_FILE:localsigma-merl-bake> $<TARGET_FILE:localsigma-merl-nickel> ${case})
      set_tests_properties(merl_cli_${case} PROPERTIES LABELS "examples;merl" TIMEOUT 120)
    endforeach()
  endif()
endif()

# ---------------------------------------------------------------------------
# Documentation tools: they produce the tables and figures in docs/ and have no
# tests of their own, so the sanitizer build of scripts/test.sh skips them.
#   localsigma-lobe-plot       data for the lobe figures (docs/lobe_plot.gp)
#   localsigma-layered-oracle  the tables of docs/layered.md
#   localsigma-merl-accuracy   the sigma accuracy tables of docs/merl.md
# ---------------------------------------------------------------------------
option(LOCALSIGMA_BUILD_DOC_TOOLS "Build the tools that regenerate the docs' tables and figures" ON)
if(LOCALSIGMA_BUILD_DOC_TOOLS)
  add_executable(localsigma-lobe-plot plots/lobe_plot.cpp)
  target_link_libraries(localsigma-lobe-plot PRIVATE
    localsigma::localsigma nlohmann_json::nlohmann_json localsigma_project_warnings)
  add_executable(localsigma-layered-oracle plots/layered_oracle.cpp)
  target_link_libraries(localsigma-layered-oracle PRIVATE localsigma::localsigma localsigma_project_warnings)
  add_executable(localsigma-merl-accuracy merl/merl_accuracy.cpp)
  target_link_libraries(localsigma-merl-accuracy PRIVATE localsigma::localsigma localsigma_project_warnings)
endif()
add_subdirectory(renderer)
