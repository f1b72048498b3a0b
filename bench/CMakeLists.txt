# SPDX-License-Identifier: Apache-2.0
# Benchmarks: built with the project (and in CI), run by hand, never timed in tests.
add_executable(bench_inference bench_inference.cpp)
target_include_directories(bench_inference PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(bench_inference PRIVATE specden_core)

add_executable(bench_training bench_training.cpp)
target_include_directories(bench_training PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(bench_training PRIVATE specden_core)

add_executable(bench_frame bench_frame.cpp)
target_link_libraries(bench_frame PRIVATE specden)

add_executable(bench_spectral bench_spectral.cpp)
target_link_libraries(bench_spectral PRIVATE specden)
