add_executable(upm-engine upm_engine.cpp)
target_link_libraries(upm-engine PRIVATE upm_modules upm_engine)
