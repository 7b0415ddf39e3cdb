add_executable(upm-bench bench.cpp)
target_link_libraries(upm-bench PRIVATE upm_modules upm_engine CLI11::CLI11)
