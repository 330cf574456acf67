# Example renderer (docs/renderer.md), included from examples/CMakeLists.txt.
#
# Image layer (docs/renderer_images.md); needs OpenEXR 3 (Debian: libopenexr-dev) and libpng
# (libpng-dev):
#   lsr_image              static library: Image, EXR/PNG I/O, tone map, CIELAB ΔE / RMSE /
#                          relMSE comparison, Progress
#   localsigma-imgcompare  compare two EXRs; convert EXR -> PNG
#   test_renderer_image    Catch2 unit tests (LOCALSIGMA_BUILD_TESTS)
#   imgcompare_cli_*       command-line tests (imgcompare_cli_test.sh)
find_package(OpenEXR 3 CONFIG REQUIRED)
find_package(PNG REQUIRED)

add_library(lsr_image STATIC image.cpp)
target_include_directories(lsr_image PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(lsr_image PUBLIC cxx_std_20)
target_link_libraries(lsr_image
  PRIVATE OpenEXR::OpenEXR PNG::PNG localsigma_project_warnings)

add_executable(localsigma-imgcompare imgcompare_main.cpp)
target_link_libraries(localsigma-imgcompare PRIVATE lsr_image localsigma_project_warnings)

if(LOCALSIGMA_BUILD_TESTS AND TARGET localsigma_catch_main)
  find_package(Catch2 REQUIRED)
  include(Catch)
  add_executable(test_renderer_image tests/image_test.cpp)
  # The test writes EXRs without R/G/B and reads PNGs back itself.
  target_link_libraries(test_renderer_image PRIVATE
    lsr_image OpenEXR::OpenEXR PNG::PNG localsigma_project_warnings localsigma_catch_main)
  target_compile_definitions(test_renderer_image PRIVATE
    LSR_TEST_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}")
  catch_discover_tests(test_renderer_image
    TEST_PREFIX "test_renderer_image:"
    PROPERTIES LABELS "renderer")

  find_program(LOCALSIGMA_IMGCOMPARE_BASH bash)
  if(LOCALSIGMA_IMGCOMPARE_BASH)
    foreach(case IN ITEMS help identical_zero known_values json_keys bad_file bad_args size_mismatch to_png delta_e_png)
      add_test(NAME imgcompare_cli_${case}
        COMMAND ${LOCALSIGMA_IMGCOMPARE_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/imgcompare_cli_test.sh
                $<TARGET_FILE:localsigma-imgcompare> ${case})
      set_tests_properties(imgcompare_cli_${case} PROPERTIES LABELS "renderer;examples" TIMEOUT 60)
    endforeach()
  else()
    message(WARNING "bash not found: the localsigma-imgcompare command-line tests are not registered")
  endif()
endif()

# Renderer: lsr_render (scene, camera, sampler, path, film, pt, mlt and its moves; the file map
# is in docs/renderer.md §10) and localsigma-render, its command line (CLI11, Debian
# libcli11-dev):
#   test_renderer_scene, _unbiased, _sigma_modes, _surface_param, _hslt_move, _mesh, _scene_xml,
#   _refraction                                    Catch2 tests (LOCALSIGMA_BUILD_TESTS)
#   render_cli_*                                   command-line tests (render_cli_test.sh)
find_package(Threads REQUIRED)
# Triangle meshes (docs/renderer.md §2): OBJ files through tinyobjloader (Debian
# libtinyobjloader-dev; its double-precision library), intersected through Embree 3 (Debian
# libembree-dev). Both are required for the renderer; scripts/install_deps.sh installs them.
find_package(embree 3 CONFIG QUIET)
if(NOT embree_FOUND)
  message(FATAL_ERROR "localsigma-render needs Embree 3 for triangle meshes and it was not found "
    "(Debian: apt-get install libembree-dev, or bash scripts/install_deps.sh; another install: "
    "-Dembree_DIR=<dir of embree-config.cmake>). Without the examples: -DLOCALSIGMA_BUILD_EXAMPLES=OFF.")
endif()
find_package(tinyobjloader CONFIG QUIET)
if(NOT tinyobjloader_FOUND OR NOT TARGET tinyobjloader::tinyobjloader_double)
  message(FATAL_ERROR "localsigma-render needs tinyobjloader (with its double-precision library "
    "tinyobjloader_double) to read OBJ meshes and it was not found (Debian: apt-get install "
    "libtinyobjloader-dev, or bash scripts/install_deps.sh). Without the examples: -DLOCALSIGMA_BUILD_EXAMPLES=OFF.")
endif()
# Mitsuba 0.6 XML scenes (docs/renderer.md §2.1) are read with pugixml (Debian libpugixml-dev).
find_package(pugixml CONFIG QUIET)
if(NOT pugixml_FOUND)
  message(FATAL_ERROR "localsigma-render needs pugixml to read Mitsuba XML scenes and it was not found "
    "(Debian: apt-get install libpugixml-dev, or bash scripts/install_deps.sh). Without the examples: -DLOCALSIGMA_BUILD_EXAMPLES=OFF.")
endif()
message(STATUS "localsigma-render: Embree ${embree_VERSION}, tinyobjloader ${tinyobjloader_VERSION}, pugixml ${pugixml_VERSION}")
# The built-in scenes are the files examples/scenes/<name>.json, compiled in by embed_scenes.cmake.
set(LSR_BUILTIN_SCENES ring coated ctd null ring_mesh coated_mesh car car_paint)
set(_scene_files "")
foreach(_n IN LISTS LSR_BUILTIN_SCENES)
  list(APPEND _scene_files ${PROJECT_SOURCE_DIR}/examples/scenes/${_n}.json)
endforeach()
list(JOIN LSR_BUILTIN_SCENES "," _scene_names)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/builtin_scenes.cpp
  COMMAND ${CMAKE_COMMAND} -DSCENES_DIR=${PROJECT_SOURCE_DIR}/examples/scenes -DNAMES=${_scene_names}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/builtin_scenes.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenes.cmake
  DEPENDS ${_scene_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenes.cmake
  COMMENT "Embedding the built-in scenes (examples/scenes/*.json)"
  VERBATIM)
add_library(lsr_render STATIC
  camera.cpp scene.cpp sampler.cpp path.cpp film.cpp render_options.cpp
  pt.cpp mlt_state.cpp retrace_move.cpp hslt_move.cpp hslt_breakup.cpp mlt.cpp mixing.cpp sigma_modes.cpp mesh.cpp mesh_accel.cpp
  scene_xml.cpp mesh_gen.cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_scenes.cpp)
target_include_directories(lsr_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lsr_render
  PUBLIC localsigma::localsigma nlohmann_json::nlohmann_json lsr_image Threads::Threads
  PRIVATE embree tinyobjloader::tinyobjloader_double pugixml::pugixml localsigma_project_warnings)

# The command line is parsed by CLI11 (Debian: libcli11-dev, header-only).
find_package(CLI11 CONFIG REQUIRED)
add_executable(localsigma-render render_main.cpp)
target_link_libraries(localsigma-render PRIVATE lsr_render CLI11::CLI11 localsigma_project_warnings)

if(LOCALSIGMA_BUILD_TESTS AND TARGET localsigma_catch_main)
  # What every renderer test target links and its definitions; with LOCALSIGMA_TEST_PCH a
  # precompiled Catch2 header is built once with the same set-up and reused (tests/CMakeLists.txt).
  function(lsr_test_setup tgt)
    target_link_libraries(${tgt} PRIVATE lsr_render localsigma_project_warnings Catch2::Catch2)
    target_compile_definitions(${tgt} PRIVATE LOCALSIGMA_PROJECT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_include_directories(${tgt} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  endfunction()
  if(LOCALSIGMA_TEST_PCH)
    add_library(lsr_catch_pch OBJECT ${PROJECT_SOURCE_DIR}/tests/catch_pch.cpp)
    lsr_test_setup(lsr_catch_pch)
    target_precompile_headers(lsr_catch_pch PRIVATE <catch2/catch.hpp>)
  endif()
  foreach(_t IN ITEMS unbiased scene sigma_modes surface_param hslt_move mesh scene_xml refraction)
    if(_t STREQUAL "unbiased" AND LOCALSIGMA_SANITIZE)
      continue()  # every case is "statistical", which the sanitizer build does not run (below)
    endif()
    add_executable(test_renderer_${_t} tests/${_t}_test.cpp)
    lsr_test_setup(test_renderer_${_t})
    target_link_libraries(test_renderer_${_t} PRIVATE localsigma_catch_main)
    localsigma_test_use_pch(test_renderer_${_t} lsr_catch_pch)
  endforeach()
  catch_discover_tests(test_renderer_scene TEST_PREFIX "test_renderer_scene:" PROPERTIES LABELS "renderer")
  catch_discover_tests(test_renderer_sigma_modes TEST_PREFIX "test_renderer_sigma_modes:" PROPERTIES LABELS "renderer")
  catch_discover_tests(test_renderer_surface_param TEST_PREFIX "test_renderer_surface_param:" PROPERTIES LABELS "renderer")
  catch_discover_tests(test_renderer_hslt_move TEST_PREFIX "test_renderer_hslt_move:" PROPERTIES LABELS "renderer")
  catch_discover_tests(test_renderer_mesh TEST_PREFIX "test_renderer_mesh:" PROPERTIES LABELS "renderer")
  catch_discover_tests(test_renderer_scene_xml TEST_PREFIX "test_renderer_scene_xml:" PROPERTIES LABELS "renderer")
  # Refraction (docs/renderer.md §6): closed forms (label renderer) and the statistical glass test,
  # registered apart so that it carries the label "statistical" (optimised build only).
  catch_discover_tests(test_renderer_refraction TEST_SPEC "~[statistical]" TEST_PREFIX "test_renderer_refraction:"
    PROPERTIES LABELS "renderer")
  catch_discover_tests(test_renderer_refraction TEST_SPEC "[statistical]" TEST_PREFIX "test_renderer_refraction:"
    PROPERTIES LABELS statistical TIMEOUT 600 COST 1000)
  # Statistical convergence tests (~2.5 min of one core at -O2, half of it the HSLT move):
  # labelled "statistical"; scripts/test.sh runs them in the optimised build only
  # (-LE statistical in the sanitizer build, which therefore does not build them). COST: CTest
  # starts them first, so that the short tests fill the other core instead of waiting at the end.
  # (One label only: a ";" list inside PROPERTIES would be split by catch_discover_tests.)
  if(NOT LOCALSIGMA_SANITIZE)
    catch_discover_tests(test_renderer_unbiased TEST_PREFIX "test_renderer_unbiased:"
      PROPERTIES LABELS statistical TIMEOUT 900 COST 1000)
  endif()

  find_program(LOCALSIGMA_RENDER_BASH bash)
  if(LOCALSIGMA_RENDER_BASH)
    foreach(case IN ITEMS help bad_args bad_scene outputs_and_determinism interrupt write_scene merl_scene sigma_modes
                      mesh_scene xml_scene export_xml)
      add_test(NAME render_cli_${case}
        COMMAND ${LOCALSIGMA_RENDER_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/render_cli_test.sh
                $<TARGET_FILE:localsigma-render> $<TARGET_FILE:localsigma-imgcompare> ${case}
                $<TARGET_FILE:localsigma-merl-bake>)
      set_tests_properties(render_cli_${case} PROPERTIES LABELS "renderer;examples" TIMEOUT 120)
    endforeach()
  endif()
endif()
