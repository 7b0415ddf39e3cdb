cmake_minimum_required(VERSION 3.25)
project(upm VERSION 0.1.0 LANGUAGES CXX)

# Release by default: users run long simulations; a Debug build must be asked for.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# IEEE semantics are kept on purpose (the run-time guards test for NaN/Inf): never -ffast-math.
add_compile_options(-Wall -Wextra -fno-math-errno)

# -DUPM_NATIVE=ON builds for this machine's instruction set (-march=native: AVX2 / AVX-512 where the
# CPU has them); the binary then runs only on CPUs with the same extensions. Off by default, so a
# build runs on any x86-64. Results differ from the default build in round-off (fused multiply-adds).
option(UPM_NATIVE "Build for this machine's instruction set (-march=native)" OFF)
if(UPM_NATIVE)
  # GCC 12 reports -Wmaybe-uninitialized inside its own avx512fintrin.h through Eigen's packet
  # code (a false positive in a system header); the default build has no such warning.
  add_compile_options(-march=native -Wno-maybe-uninitialized)
endif()

# Sanitizer builds: -DUPM_SANITIZE=address,undefined or -DUPM_SANITIZE=thread (see README).
set(UPM_SANITIZE "" CACHE STRING "Sanitizers to build with (address,undefined | thread)")
if(UPM_SANITIZE)
  add_compile_options(-fsanitize=${UPM_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${UPM_SANITIZE})
  if(UPM_SANITIZE MATCHES "undefined")
    # Not UBSan's vptr check: oneTBB's flow graph downcasts a task pointer in its own header
    # (_flow_graph_impl.h, apply_body_task_bypass), which it reports in every graph.
    add_compile_options(-fno-sanitize=vptr)
    add_link_options(-fno-sanitize=vptr)
  endif()
endif()

find_package(TBB REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel CommonMisc IOXML IOXMLParser)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(valijson REQUIRED)
find_package(GTest REQUIRED)
find_package(hwy REQUIRED)

enable_testing()

option(UPM_FUZZ "Build only the libFuzzer target (needs clang++)" OFF)
if(UPM_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(engine)
add_subdirectory(modules)
add_subdirectory(apps)
add_subdirectory(tools)
add_subdirectory(tests)
