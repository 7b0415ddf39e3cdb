add_library(upm_modules STATIC registry.cpp sph/wcsph.cpp sph/pair_rows.cpp dem/hertz_mindlin.cpp
                        coupling/darcy.cpp probes/wave_gauges.cpp)
target_link_libraries(upm_modules PUBLIC upm_engine hwy::hwy)
# The vector pair loop (sph/pair_rows.hpp), built by Highway for each instruction set: without
# fused multiply-adds, so each target rounds every operation alike.
set_source_files_properties(sph/pair_rows.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
