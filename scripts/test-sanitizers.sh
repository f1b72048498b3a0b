#!/usr/bin/env bash
# Builds specden a second time with clang under AddressSanitizer and
# UndefinedBehaviorSanitizer (build-asan/), runs the whole test suite there, and
# runs each libFuzzer target for a bounded number of inputs. CI runs this after
# scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh clang-14 libclang-rt-14-dev libomp-14-dev
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
      -DSPECDEN_FUZZ=ON -DSPECDEN_BUILD_TESTS=ON -DSPECDEN_BUILD_BENCH=OFF
cmake --build build-asan -j"$(nproc)"
# Leaks fail the run too; the suppressions name only third-party libraries' own
# process-lifetime allocations (tests/sanitizer/lsan.supp says which and why).
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1:strict_string_checks=1"
export LSAN_OPTIONS="suppressions=$(pwd)/tests/sanitizer/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export SPECDEN_UNDER_SANITIZER=1
ctest --test-dir build-asan --output-on-failure --no-tests=error -j"$(nproc)" --output-junit ctest-results.xml
