include(GoogleTest)

# Tests find their data through these paths, never through the working directory.
set(UPM_TEST_DEFINES
  UPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  UPM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs"
  UPM_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/tests/reference"
  UPM_ENGINE_EXE="$<TARGET_FILE:upm-engine>")

# One gtest executable whose tests get a ctest label and a per-test timeout [s].
function(upm_labelled_test name label timeout)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE upm_modules upm_engine GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE ${UPM_TEST_DEFINES})
  gtest_discover_tests(${name} PROPERTIES LABELS "${label}" TIMEOUT ${timeout}
                       DISCOVERY_TIMEOUT 60)
endfunction()
function(upm_test name)
  upm_labelled_test(${name} unit 1500 ${ARGN})
endfunction()

upm_test(test_neighbours test_neighbours.cpp)
upm_test(test_config test_config.cpp)
upm_test(test_graph test_graph.cpp)
upm_test(test_pipeline test_pipeline.cpp)
upm_test(test_cli test_cli.cpp)
add_dependencies(test_cli upm-engine)
add_dependencies(test_config upm-engine)

upm_test(test_output test_output.cpp)
target_link_libraries(test_output PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::IOXML
                                          VTK::IOXMLParser)

upm_test(test_sph test_sph.cpp)
upm_test(test_solid_walls test_solid_walls.cpp)

# Validation at the shipped resolutions: `ctest --test-dir build -L validation`.
upm_labelled_test(test_sph_validation validation 1800 test_sph_validation.cpp)

upm_test(test_checkpoint test_checkpoint.cpp)
add_dependencies(test_checkpoint upm-engine)

# DEM: each case its own ctest test, label `dem` (in the default suite).
upm_labelled_test(test_dem dem 1500 test_dem.cpp)

# The Darcy coupling: label `coupling` (in the default suite).
upm_labelled_test(test_darcy coupling 1500 test_darcy.cpp)

# Scott Russell's wave generator: a reduced-resolution case in the default suite (`coupling`), the
# paper's spacing and the resolution study under `validation`.
upm_labelled_test(test_scott_russell coupling 1500 test_scott_russell.cpp)
upm_labelled_test(test_scott_russell_validation validation 3600 test_scott_russell_validation.cpp)

# The Huangping scene's pieces and the shipped scene at 4 m spacing (label `huangping`).
upm_labelled_test(test_huangping huangping 1500 test_huangping.cpp)
add_dependencies(test_huangping upm-engine)

# tools/heller_hager.py against the VAW-211 worked example (Debian's python3).
add_test(NAME HellerHager.Estimates
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_heller_hager.py -v)
set_tests_properties(HellerHager.Estimates PROPERTIES LABELS unit TIMEOUT 120)

# tools/huangping.py's gauge-window maxima on a hand-made gauge file (Debian's python3).
add_test(NAME HuangpingTool.WindowMaxima
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_huangping_window.py -v)
set_tests_properties(HuangpingTool.WindowMaxima PROPERTIES LABELS unit TIMEOUT 60)

# tools/repose_angle.py: a heap's flank angle, the collapse scene, and a small collapse end to end.
add_test(NAME ReposeAngle.Tool
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_repose_angle.py -v)
set_tests_properties(ReposeAngle.Tool PROPERTIES LABELS unit TIMEOUT 300
                     ENVIRONMENT "UPM_ENGINE_EXE=$<TARGET_FILE:upm-engine>")

# The sweep tools' measures and the thread-scaling tool on a tiny scene (Debian's python3).
add_test(NAME SweepTools.Measures
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep_tools.py -v)
set_tests_properties(SweepTools.Measures PROPERTIES LABELS unit TIMEOUT 300
                     ENVIRONMENT "UPM_BENCH_EXE=$<TARGET_FILE:upm-bench>;UPM_ENGINE_EXE=$<TARGET_FILE:upm-engine>")

# tools/render.sh's default framing on the quick-start scene's first frame (Debian's python3;
# skipped, exit 77, where ParaView is not installed).
add_test(NAME Render.DefaultExtent
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_render.py -v)
set_tests_properties(Render.DefaultExtent PROPERTIES LABELS unit TIMEOUT 300 SKIP_RETURN_CODE 77
                     ENVIRONMENT "UPM_ENGINE_EXE=$<TARGET_FILE:upm-engine>")

# NTHMP benchmark 5 (configs/nthmp_bp5_d10mm.json) at the four gauges, measured with
# tools/granular_slide.py (Debian's python3). At the shipped 2.5 mm with the bands of the
# benchmark's comparison (crest 15 %, arrival 0.05 s, trough 25 %; label validation, 8.5-10
# minutes on 2 cores). At 10 mm in the default suite (about 15 s) with the bands that spacing
# meets, with a margin of about three times the single-run scatter (three runs, cfl 0.19 / 0.20 /
# 0.21, spread the crests by 2-6 points and the troughs by up to 7; another machine's SIMD width
# changes the round-off as a cfl change does; docs/granular_slides.md): crest 50 % (measured
# +17 to +37 %), arrival 0.1 s (up to -0.050 s), trough 45 % (up to -28 %). Discs that roll
# freely (crests +66 to +79 % at 10 mm), a slide that stays put or a broken gauge fails it; the
# drag law does not (a linear drag reads +0 to +20 % at 10 mm: with the water displaced the drag
# sets the wave far less).
add_test(NAME GranularSlide.ReducedResolution
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_granular_slide.py
                 --spacing 0.01 --crest 0.50 --arrival 0.10 --trough 0.45)
set_tests_properties(GranularSlide.ReducedResolution PROPERTIES LABELS coupling TIMEOUT 900
                     ENVIRONMENT "UPM_ENGINE_EXE=$<TARGET_FILE:upm-engine>")
add_test(NAME GranularSlide.AgainstViroulet2014
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_granular_slide.py
                 --spacing 0.0025 --crest 0.15 --arrival 0.05 --trough 0.25)
set_tests_properties(GranularSlide.AgainstViroulet2014 PROPERTIES LABELS validation TIMEOUT 3600
                     ENVIRONMENT "UPM_ENGINE_EXE=$<TARGET_FILE:upm-engine>")
