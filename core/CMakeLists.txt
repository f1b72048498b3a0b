# SPDX-License-Identifier: Apache-2.0
# specden_core: the oneDNN engine (engine/), the networks and their weights
# (networks/), image operations (image/), training (train/) and small utilities
# (util/). Sees neither OIIO nor OCIO.
add_library(specden_core STATIC
  engine/arena_planner.cpp
  engine/conv.cpp
  engine/engine.cpp
  engine/history_blend_op.cpp
  engine/kernel_reconstruction_op.cpp
  engine/network.cpp
  engine/op.cpp
  engine/planar.cpp
  engine/pool.cpp
  engine/transfer.cpp
  engine/upsample.cpp
  networks/features.cpp
  networks/filter_set.cpp
  networks/history_blend.cpp
  networks/kernel_filter.cpp
  networks/kernel_reconstruction.cpp
  networks/model.cpp
  networks/unet.cpp
  networks/unet_filter.cpp
  networks/weights.cpp
  image/band_filter.cpp
  image/band_integration.cpp
  image/band_metrics.cpp
  image/colour_anchor.cpp
  image/demodulation.cpp
  image/emitter_passthrough.cpp
  image/gamut_compression.cpp
  image/grey_gate.cpp
  image/image_stats.cpp
  image/input_process.cpp
  image/metrics.cpp
  image/output_process.cpp
  image/reprojection.cpp
  image/temporal_accumulation.cpp
  image/tiling.cpp
  util/atomic_file.cpp
  util/json_fields.cpp
  util/sha256.cpp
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
  set_source_files_properties(engine/transfer.cpp PROPERTIES COMPILE_OPTIONS "-ffast-math")
endif()
# The colour anchor's loops run in AVX-512 / AVX2 clones (vector_clones.h). No fused
# multiply-adds there, so every clone rounds as the baseline build does: the same bits
# whatever the CPU.
set_source_files_properties(image/colour_anchor.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

add_executable(specden-init-model networks/init_model_main.cpp)
target_link_libraries(specden-init-model PRIVATE specden_core)
