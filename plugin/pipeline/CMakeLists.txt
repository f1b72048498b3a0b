# SPDX-License-Identifier: Apache-2.0
# specden_pipeline: the orchestration of networks. Each mode is a recipe over network
# roles; it runs the core engine's models and merges their outputs with ocio/.
add_library(specden_pipeline STATIC pipeline.cpp roles.cpp)
target_compile_features(specden_pipeline PUBLIC cxx_std_17)
target_include_directories(specden_pipeline PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(specden_pipeline PUBLIC specden_ocio specden_core)
set_target_properties(specden_pipeline PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(specden_pipeline PRIVATE -Wall -Wextra)
