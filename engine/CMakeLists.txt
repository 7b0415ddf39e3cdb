configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/engine/version.hpp @ONLY)

add_library(upm_engine STATIC
  checkpoint.cpp
  cli.cpp
  config.cpp
  output.cpp
  scene.cpp
  schema.cpp
  simulation.cpp
  step_graph.cpp
)
target_include_directories(upm_engine PUBLIC ${PROJECT_SOURCE_DIR}
                                              ${CMAKE_CURRENT_BINARY_DIR}/generated)
# JSON_DIAGNOSTICS: nlohmann-json's own errors carry the JSON pointer of the value.
target_compile_definitions(upm_engine PUBLIC JSON_DIAGNOSTICS=1)
target_link_libraries(upm_engine
  PUBLIC TBB::tbb Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::CommonMisc VTK::IOXML CLI11::CLI11 valijson)
# GCC 12 at -O3 reports -Wrestrict/-Warray-bounds false positives inside std::string code that
# valijson's headers inline into schema.cpp (GCC bug 105329); silenced for that file only.
set_source_files_properties(schema.cpp PROPERTIES COMPILE_OPTIONS
  "-Wno-restrict;-Wno-array-bounds;-Wno-stringop-overflow")
