# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets, each run by ctest under ASan and UBSan for a bounded number of
# inputs from its seed corpus in corpus/<name> (new inputs go to a scratch folder).
set(SPECDEN_FUZZ_RUNS 100000 CACHE STRING "Inputs each fuzz target runs under ctest")
set(SPECDEN_FUZZ_SECONDS 30 CACHE STRING "Time limit of each fuzz target under ctest")

function(specden_fuzz_target name)
  add_executable(fuzz_${name} fuzz_${name}.cpp ${ARGN})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_${name} PRIVATE specden specden_pipeline specden_ocio specden_core OpenImageIO::OpenImageIO)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${name} PRIVATE
    SPECDEN_SHIPPED_OCIO="${PROJECT_SOURCE_DIR}/ocio/config/specden.ocio")
  add_test(NAME "fuzz: ${name} (${SPECDEN_FUZZ_RUNS} inputs or ${SPECDEN_FUZZ_SECONDS} s under ASan)"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh $<TARGET_FILE:fuzz_${name}>
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${SPECDEN_FUZZ_RUNS} ${SPECDEN_FUZZ_SECONDS})
endfunction()

specden_fuzz_target(weights)
specden_fuzz_target(aov)
specden_fuzz_target(chain)
target_link_libraries(fuzz_chain PRIVATE specden_command)
specden_fuzz_target(color_options)
