#!/usr/bin/env bash
# Sanitizer runs: AddressSanitizer + UndefinedBehaviorSanitizer on the unit tests, and
# ThreadSanitizer on the step-graph and pipeline tests. Each in its own build folder; any report
# fails the run (halt_on_error). Usage: tools/sanitize.sh [asan|tsan|all]   (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-all}"
jobs="${JOBS:-2}"
if [[ "$what" == asan || "$what" == all ]]; then
  cmake -S . -B build-asan -DUPM_SANITIZE=address,undefined -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS="-O1 -fno-sanitize-recover=undefined"
  cmake --build build-asan -j"$jobs" --target upm-engine upm-bench test_neighbours test_config test_graph \
    test_pipeline test_cli test_output test_sph test_checkpoint test_darcy
  # UBSan's vptr check is off (CMakeLists.txt): oneTBB's flow graph downcasts a task pointer in
  # its own header (_flow_graph_impl.h:368, apply_body_task_bypass) in every graph. Every other
  # UBSan check is on and fatal.
  # LeakSanitizer needs ptrace; UPM_LSAN=0 turns it off where that is denied (.ci/run does).
  ASAN_OPTIONS=detect_leaks=${UPM_LSAN:-1}:halt_on_error=1 LSAN_OPTIONS=suppressions=$PWD/tools/lsan.supp \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build-asan -L "unit|coupling" --output-on-failure -j"$jobs" \
    -E "ThreadCount|EveryShippedScene|DamBreak|ScottRussell|GranularSlide|DarcyFloating|CoupledScene"
fi
if [[ "$what" == tsan || "$what" == all ]]; then
  # oneTBB itself instrumented (Debian's is not): built once from Debian's source package.
  bash tools/build_tsan_tbb.sh
  cmake -S . -B build-tsan -DUPM_SANITIZE=thread -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DTBB_DIR="$PWD/build-tsan-tbb/install/lib/cmake/TBB"
  cmake --build build-tsan -j"$jobs" --target test_graph test_pipeline
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
    ctest --test-dir build-tsan -R "^(StepGraph|Determinism|Ballistic)\." --output-on-failure -j1
fi
