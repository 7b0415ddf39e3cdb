# The config fuzzer (libFuzzer, clang only): -DUPM_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++.
set(FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g -O1)
add_executable(fuzz_config
  fuzz_config.cpp
  ${PROJECT_SOURCE_DIR}/engine/config.cpp
  ${PROJECT_SOURCE_DIR}/engine/schema.cpp
  ${PROJECT_SOURCE_DIR}/engine/scene.cpp
  ${PROJECT_SOURCE_DIR}/modules/registry.cpp
  ${PROJECT_SOURCE_DIR}/modules/sph/wcsph.cpp
  ${PROJECT_SOURCE_DIR}/modules/sph/pair_rows.cpp
  ${PROJECT_SOURCE_DIR}/modules/dem/hertz_mindlin.cpp
  ${PROJECT_SOURCE_DIR}/modules/coupling/darcy.cpp
  ${PROJECT_SOURCE_DIR}/modules/probes/wave_gauges.cpp)
target_include_directories(fuzz_config PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(fuzz_config PRIVATE JSON_DIAGNOSTICS=1)
target_compile_options(fuzz_config PRIVATE ${FUZZ_FLAGS})
target_link_options(fuzz_config PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_config PRIVATE TBB::tbb Eigen3::Eigen nlohmann_json::nlohmann_json valijson hwy::hwy)
