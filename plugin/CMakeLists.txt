# SPDX-License-Identifier: Apache-2.0
# specden: the public library (ImageBufAlgo-style calls) and the specden command.
add_library(specden STATIC build_info.cpp denoise.cpp
  eval/eval.cpp eval/eval_report.cpp eval/spectral_eval.cpp
  steps/aov.cpp steps/prepare.cpp steps/shipped_models.cpp steps/spectral_denoise.cpp steps/spectral_layout.cpp steps/temporal.cpp
  train/dataset.cpp
  train/sequence_dataset.cpp)
add_library(specden::specden ALIAS specden)
target_compile_features(specden PUBLIC cxx_std_17)
target_include_directories(specden
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(specden PUBLIC OpenImageIO::OpenImageIO PRIVATE specden_pipeline specden_core specden_ocio)
# Header-only: the band scores' JSON (specden eval --bands --format json).
target_link_libraries(specden PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
set_target_properties(specden PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME specden)
target_compile_definitions(specden PRIVATE
  SPECDEN_INSTALL_MODELS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/specden/models"
  SPECDEN_SOURCE_MODELS_DIR="${SPECDEN_SOURCE_MODELS_DIR}")
target_compile_options(specden PRIVATE -Wall -Wextra)
# build_info(): the version and compiler from here; the commit from a header written at
# every build (a commit made since configuring counts), which changes only with the commit.
target_compile_definitions(specden PRIVATE
  SPECDEN_VERSION="${PROJECT_VERSION}"
  SPECDEN_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}"
  SPECDEN_BUILD_TYPE="$<IF:$<BOOL:$<CONFIG>>,$<CONFIG>,none>")
set(SPECDEN_COMMIT_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/specden_commit.h)
add_custom_target(specden_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${SPECDEN_COMMIT_HEADER}
          -P ${PROJECT_SOURCE_DIR}/cmake/specdenCommit.cmake
  BYPRODUCTS ${SPECDEN_COMMIT_HEADER} VERBATIM)
add_dependencies(specden specden_commit)
target_include_directories(specden PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

# The command's parts (parsing, the image stack and sequence loop, the commands, eval), which
# the tests and the fuzz targets link too; main.cpp alone is the program.
add_library(specden_command STATIC cli/chain.cpp cli/commands.cpp cli/eval_command.cpp cli/frames.cpp cli/parse.cpp)
target_include_directories(specden_command PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(specden_command PUBLIC specden specden_pipeline specden_ocio specden_core OpenImageIO::OpenImageIO)
target_compile_options(specden_command PRIVATE -Wall -Wextra)

add_executable(specden_cli cli/main.cpp)
set_target_properties(specden_cli PROPERTIES OUTPUT_NAME specden)
target_link_libraries(specden_cli PRIVATE specden_command)
target_compile_options(specden_cli PRIVATE -Wall -Wextra)

add_executable(specden-train cli/train_main.cpp)
target_include_directories(specden-train PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(specden-train PRIVATE specden specden_pipeline specden_ocio specden_core OpenImageIO::OpenImageIO)
target_compile_options(specden-train PRIVATE -Wall -Wextra)
if(SPECDEN_WITH_MPI)
  # Data-parallel training: mpirun -np N specden-train ... (only the trainer uses MPI).
  target_sources(specden-train PRIVATE train/mpi_collective.cpp)
  target_link_libraries(specden-train PRIVATE MPI::MPI_CXX)
  target_compile_definitions(specden-train PRIVATE SPECDEN_WITH_MPI=1)
endif()

install(TARGETS specden_cli specden-train RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The models with their recipes (recipes/*.json), which name the stage --version prints.
install(DIRECTORY ${SPECDEN_SOURCE_MODELS_DIR}/ DESTINATION ${SPECDEN_MODELS_INSTALL_DIR}
        FILES_MATCHING PATTERN "*.safetensors" PATTERN "*.json")
