# SPDX-License-Identifier: Apache-2.0
# specden_tests: doctest cases, each registered with ctest.
include(${doctest_DIR}/doctest.cmake)

add_executable(specden_tests
  main.cpp
  reference/naive.cpp
  arena_planner_test.cpp
  colour_anchor_test.cpp
  dataset_test.cpp
  variance_test.cpp
  feature_sets_test.cpp
  demodulation_test.cpp
  grey_test.cpp
  grey_gate_test.cpp
  gamut_compression_test.cpp
  kernel_filter_test.cpp
  kernel_network_test.cpp
  layers_test.cpp
  sequence_test.cpp
  symmetry_test.cpp
  denoise_test.cpp
  metrics_test.cpp
  model_regression_test.cpp
  network_test.cpp
  ocio_test.cpp
  threads_test.cpp
  tiling_test.cpp
  reprojection_test.cpp
  temporal_test.cpp
  temporal_network_test.cpp
  history_blend_test.cpp
  band_filter_test.cpp
  build_info_test.cpp
  spectral_denoise_test.cpp
  spectral_layout_test.cpp
  train_test.cpp
  ops_test.cpp
  sha256_test.cpp
  transfer_test.cpp
  weights_test.cpp)
target_include_directories(specden_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(specden_tests PRIVATE specden_command specden specden_pipeline specden_core specden_ocio doctest::doctest)
target_compile_definitions(specden_tests PRIVATE
  SPECDEN_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  SPECDEN_TEST_MODEL="${SPECDEN_SOURCE_MODELS_DIR}/srd.safetensors"
  SPECDEN_TEST_VERSION="${PROJECT_VERSION}"
  # What the shipped models must at least achieve on the fixture: about half of
  # what they measured when first shipped (+8.9 dB merged PSNR, 5.8x lower SRd chroma
  # MSE; srd stage 7 and mc stage 6: +9.75 dB, 7.2x).
  SPECDEN_MIN_PSNR_GAIN_DB=8.5
  SPECDEN_MIN_CHROMA_FACTOR=5.5
  # The default network on the grid fixture (texture64_*), measured: stage 8 of the
  # all-in-one +6.04 dB, detail energy 0.31, correlation 0.91 (stage 7 before it +5.67,
  # 0.26, 0.89; the mix-trained one +5.8, 0.30, 0.89; an L2 stage trained without our
  # image-textured scenes +5.3, 0.23);
  # MC, colour only, erased the grid (0.08, 0.51) until its stage 6 trained on the
  # image-textured new scenes: now 31.40 dB, 0.89, 0.835, still 3.1 dB and 0.094 of
  # correlation behind the default.
  # The default (stage 10, trained with 12 new scenes, 5 of them image-textured like 5001):
  # +8.60 dB, detail energy 0.94, correlation 0.93 (stage 9 +8.53, 0.84); stage 8 (+6.35,
  # 0.33) fails both default bounds. Its models for fewer AOVs, trained from it: with albedo
  # +8.61 / +8.64 dB, 0.92 / 0.89, both 0.93 (from stage 8 they had +6.4, 0.35).
  SPECDEN_MIN_DEFAULT_TEXTURE_PSNR_GAIN_DB=7.5
  SPECDEN_MIN_DEFAULT_TEXTURE_DETAIL_ENERGY=0.7
  SPECDEN_MIN_TEXTURE_PSNR_GAIN_DB=5.0
  SPECDEN_MIN_TEXTURE_DETAIL_CORR=0.8
  SPECDEN_MIN_TEXTURE_DETAIL_ENERGY=0.2
  # The colour-only model on the grid (fp32): +6.03 dB, detail energy 0.52, correlation
  # 0.79 (from stage 8: +3.6 dB, 0.09, 0.64); colour + albedo is 2.6 dB better and keeps
  # 1.7x its detail energy. What seeing the albedo must at least be worth, there and
  # against MC: half of those margins.
  SPECDEN_MIN_COLOUR_ONLY_TEXTURE_GAIN_DB=4.5
  SPECDEN_MIN_ALBEDO_TEXTURE_ADVANTAGE_DB=1.3
  SPECDEN_MIN_ALBEDO_TEXTURE_ENERGY_FACTOR=1.3
  SPECDEN_MIN_ALBEDO_TEXTURE_CORR_ADVANTAGE=0.05
  # The default against the truth in the glass crop (glass64_ref_b.exr): measured 366
  # and 0.642x (stage 10; stage 9 360 and 0.638x, stage 8 358 and 0.634x) with the colour
  # anchor's luminance gain; 440 and 0.656x with colour gains alone, which the MSE bound
  # fails; without the anchor 436 and 0.930x (stage 8), which the shift bound fails; the
  # mix-trained default 495, 1.13x.
  SPECDEN_MAX_GLASS_TRUTH_MSE=400
  SPECDEN_MAX_GLASS_SHIFT_RATIO=0.8
  # The fast preview (stage 3, fp32, with its anchor), grid / glass crop: +6.29 / +7.32 dB,
  # chroma MSE 0.26x / 0.19x the input's, colour shift 0.28x / 1.97x the input's. Without
  # the anchor (as it shipped before) +4.44 / +7.08 dB, 0.41x / 0.19x, 1.69x / 2.68x,
  # which the grid gain, the chroma factor and both shift bounds fail; stage 2 had
  # +1.40 / +6.82 dB, 0.69x / 0.21x, 3.85x / 3.67x.
  SPECDEN_MIN_FAST_TEXTURE_PSNR_GAIN_DB=5.5
  SPECDEN_MIN_FAST_GLASS_PSNR_GAIN_DB=6.0
  SPECDEN_MIN_FAST_CHROMA_FACTOR=3.0
  SPECDEN_MAX_FAST_TEXTURE_SHIFT_RATIO=0.6
  SPECDEN_MAX_FAST_GLASS_SHIFT_RATIO=2.3)
doctest_discover_tests(specden_tests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME "weights: shipped models read by the safetensors rules (python)"
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/read_safetensors.py
                   ${SPECDEN_SOURCE_MODELS_DIR}/srd.safetensors ${SPECDEN_SOURCE_MODELS_DIR}/mc.safetensors
                   ${SPECDEN_SOURCE_MODELS_DIR}/fast.safetensors ${SPECDEN_SOURCE_MODELS_DIR}/aio.safetensors)
  add_test(NAME "scenes: the textured scene generator is deterministic, writes its textures, refuses reserved seeds"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scene_generator_test.sh ${PROJECT_SOURCE_DIR} ${Python3_EXECUTABLE})
  add_test(NAME "scenes: render_missing.sh renders what the manifest lists and the cache lacks, resumes after a kill, reports a corrupted file"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/render_missing_test.sh ${PROJECT_SOURCE_DIR} ${Python3_EXECUTABLE})
endif()
add_test(NAME "scenes: render_realisations.sh names its files, passes spp and seed, resumes, and refuses the seeds of inputs, references and the reserved range"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/render_realisations_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME "layout: no include in plugin/ runs back up a floor; core/ sees neither OIIO nor OCIO"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layout_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME "ocio: shipped config passes ociocheck"
         COMMAND ociocheck --iconfig ${PROJECT_SOURCE_DIR}/ocio/config/specden.ocio)
set_tests_properties("ocio: shipped config passes ociocheck" PROPERTIES
  PASS_REGULAR_EXPRESSION "Validation[^\n]*\n[ ]*passed" FAIL_REGULAR_EXPRESSION "ERROR")
add_test(NAME "install: a downstream project builds with find_package(specden) and denoises"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CXX_COMPILER} "$<$<BOOL:${SPECDEN_SANITIZE}>:-fsanitize=address,undefined>")
add_test(NAME "command: specden --version and specden-train --version print the version, the build and each shipped model's checksum and recipe stage"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/version_test.sh $<TARGET_FILE:specden_cli> $<TARGET_FILE:specden-train>
                 ${PROJECT_VERSION} ${PROJECT_SOURCE_DIR} ${Python3_EXECUTABLE})
add_test(NAME "train: specden-train exports, fine-tunes with --init and records the budget"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/train_cli_test.sh $<TARGET_FILE:specden-train> ${CMAKE_CURRENT_SOURCE_DIR}/data)
add_test(NAME "train: a recipe stopped half way and resumed ends with the weights of an uninterrupted run; shipped models agree with their recipes"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/recipe_test.sh $<TARGET_FILE:specden-train> ${CMAKE_CURRENT_SOURCE_DIR}/data
                 ${PROJECT_SOURCE_DIR} ${Python3_EXECUTABLE})
add_test(NAME "figures: the README's crops are what the shipped models make"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/figures_test.sh $<TARGET_FILE:specden_cli> ${PROJECT_SOURCE_DIR})
add_test(NAME "command: unreadable inputs and unwritable folders fail clearly, as an unprivileged user"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/permissions_test.sh $<TARGET_FILE:specden_cli> ${PROJECT_SOURCE_DIR})

if(SPECDEN_FUZZ)
  add_subdirectory(fuzz)
endif()
if(SPECDEN_WITH_MPI)
  add_test(NAME "train: mpirun -np 2 gives the weights of one process, resumes across counts, fails when a process dies"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi_train_test.sh $<TARGET_FILE:specden-train>
                   ${CMAKE_CURRENT_SOURCE_DIR}/data ${PROJECT_SOURCE_DIR})
endif()
if(SPECDEN_BUILD_PYTHON)
  add_test(NAME "python: the specden module (pytest)"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set(SPECDEN_PYTEST_ENV
    "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${PROJECT_BINARY_DIR}/python;SPECDEN_VERSION=${PROJECT_VERSION};SPECDEN_TEST_DATA=${CMAKE_CURRENT_SOURCE_DIR}/data;SPECDEN_CLI=$<TARGET_FILE:specden_cli>")
  if(SPECDEN_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    # The interpreter is not instrumented: preload the sanitizer runtime the module
    # links against; CPython's own allocations that live until exit are not leaks of ours.
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libclang_rt.asan-x86_64.so
                    OUTPUT_VARIABLE SPECDEN_ASAN_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND SPECDEN_PYTEST_ENV "LD_PRELOAD=${SPECDEN_ASAN_RUNTIME}"
         "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endif()
  set_tests_properties("python: the specden module (pytest)" PROPERTIES ENVIRONMENT "${SPECDEN_PYTEST_ENV}"
    FAIL_REGULAR_EXPRESSION "no tests ran|[0-9]+ skipped")
endif()
find_program(SPECDEN_CHROMIUM chromium)
if(SPECDEN_CHROMIUM AND Python3_EXECUTABLE)
  add_test(NAME "eval: the report renders in headless Chromium with every picture and the table"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_test.sh $<TARGET_FILE:specden_cli> ${SPECDEN_CHROMIUM}
                   ${PROJECT_SOURCE_DIR} ${Python3_EXECUTABLE})
endif()
find_program(SPECDEN_BLENDER blender)
if(SPECDEN_BUILD_PYTHON AND SPECDEN_BLENDER AND NOT SPECDEN_SANITIZE)
  # Blender loads the module into its own (uninstrumented) Python, so not in the sanitizer build.
  add_test(NAME "blender: the add-on denoises a Cycles render, after render too, and unregisters cleanly (headless)"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/blender/addon_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/python)
endif()
