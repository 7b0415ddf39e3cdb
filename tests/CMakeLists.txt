include(GoogleTest)

# Tests find their data through these paths, never through the working directory.
set(UPM_TEST_DEFINES
  UPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  UPM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs"
  UPM_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/../shared/reference"
  UPM_ENGINE_EXE="$<TARGET_FILE:upm-engine>")

function(upm_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE upm_modules upm_engine GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE ${UPM_TEST_DEFINES})
  gtest_discover_tests(${name} PROPERTIES LABELS "unit" DISCOVERY_TIMEOUT 60)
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

# Validation at the shipped resolutions: `ctest --test-dir build -L validation`.
add_executable(test_sph_validation test_sph_validation.cpp)
target_link_libraries(test_sph_validation PRIVATE upm_modules upm_engine GTest::gtest
                                                  GTest::gtest_main)
target_compile_definitions(test_sph_validation PRIVATE ${UPM_TEST_DEFINES})
gtest_discover_tests(test_sph_validation PROPERTIES LABELS "validation" TIMEOUT 1800
                     DISCOVERY_TIMEOUT 60)

upm_test(test_checkpoint test_checkpoint.cpp)
add_dependencies(test_checkpoint upm-engine)

# DEM: each case its own ctest test, label `dem` (in the default suite).
add_executable(test_dem test_dem.cpp)
target_link_libraries(test_dem PRIVATE upm_modules upm_engine GTest::gtest GTest::gtest_main)
target_compile_definitions(test_dem PRIVATE ${UPM_TEST_DEFINES})
gtest_discover_tests(test_dem PROPERTIES LABELS "dem" DISCOVERY_TIMEOUT 60)

# The Darcy coupling: label `coupling` (in the default suite).
add_executable(test_darcy test_darcy.cpp)
target_link_libraries(test_darcy PRIVATE upm_modules upm_engine GTest::gtest GTest::gtest_main)
target_compile_definitions(test_darcy PRIVATE ${UPM_TEST_DEFINES})
gtest_discover_tests(test_darcy PROPERTIES LABELS "coupling" DISCOVERY_TIMEOUT 60)

# Scott Russell's wave generator: a reduced-resolution case in the default suite (`coupling`), the
# paper's spacing and the resolution study under `validation`.
add_executable(test_scott_russell test_scott_russell.cpp)
target_link_libraries(test_scott_russell PRIVATE upm_modules upm_engine GTest::gtest
                                                 GTest::gtest_main)
target_compile_definitions(test_scott_russell PRIVATE ${UPM_TEST_DEFINES})
gtest_discover_tests(test_scott_russell PROPERTIES LABELS "coupling" DISCOVERY_TIMEOUT 60)
add_executable(test_scott_russell_validation test_scott_russell_validation.cpp)
target_link_libraries(test_scott_russell_validation PRIVATE upm_modules upm_engine GTest::gtest
                                                            GTest::gtest_main)
target_compile_definitions(test_scott_russell_validation PRIVATE ${UPM_TEST_DEFINES})
gtest_discover_tests(test_scott_russell_validation PROPERTIES LABELS "validation" TIMEOUT 3600
                     DISCOVERY_TIMEOUT 60)
