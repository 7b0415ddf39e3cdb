add_library(upm_modules STATIC registry.cpp sph/wcsph.cpp dem/hertz_mindlin.cpp
                        coupling/darcy.cpp probes/wave_gauges.cpp)
target_link_libraries(upm_modules PUBLIC upm_engine)
