# SPDX-License-Identifier: Apache-2.0
# specden_core: the oneDNN engine. Sees neither OIIO nor OCIO.
add_library(specden_core STATIC
  arena_planner.cpp
  atomic_file.cpp
  colour_anchor.cpp
  conv.cpp
  demodulation.cpp
  engine.cpp
  features.cpp
  filter_set.cpp
  grey_gate.cpp
  image_stats.cpp
  input_process.cpp
  json_fields.cpp
  kernel_filter.cpp
  kernel_reconstruction.cpp
  kernel_reconstruction_op.cpp
  metrics.cpp
  model.cpp
  network.cpp
  op.cpp
  output_process.cpp
  planar.cpp
  pool.cpp
  tiling.cpp
  transfer.cpp
  unet.cpp
  unet_filter.cpp
  upsample.cpp
  weights.cpp
  train/adam.cpp
  train/backward.cpp
  train/loss.cpp
  train/train_network.cpp
  train/trainer.cpp)
target_compile_features(specden_core PUBLIC cxx_std_17)
target_include_directories(specden_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
# Core headers name oneDNN types (tensors, ops); only plugin/include is public API.
target_link_libraries(specden_core PUBLIC DNNL::dnnl OpenMP::OpenMP_CXX)
# Header-only, and only inside the core: downstream projects do not need it.
target_link_libraries(specden_core PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
set_target_properties(specden_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(specden_core PRIVATE -Wall -Wextra)
# Lets GCC call glibc's vector expf/logf/powf (libmvec) in the transfer loops. The
# file sees only finite values: NaN and Inf are replaced before it. GCC only: clang
# 14 has no libmvec calls to gain, and with -ffast-math it folds the inverse to 0.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(transfer.cpp PROPERTIES COMPILE_OPTIONS "-ffast-math")
endif()
# The colour anchor's loops run in AVX-512 / AVX2 clones (vector_clones.h). No fused
# multiply-adds there, so every clone rounds as the baseline build does: the same bits
# whatever the CPU.
set_source_files_properties(colour_anchor.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

add_executable(specden-init-model init_model_main.cpp)
target_link_libraries(specden-init-model PRIVATE specden_core)
