add_library(upm_modules STATIC registry.cpp)
target_link_libraries(upm_modules PUBLIC upm_engine)
