# SPDX-License-Identifier: Apache-2.0
# specden_ocio: colour transforms through OpenColorIO.
add_library(specden_ocio STATIC color_config.cpp)
target_compile_features(specden_ocio PUBLIC cxx_std_17)
target_include_directories(specden_ocio PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(specden_ocio PUBLIC specden_core PRIVATE OpenColorIO::OpenColorIO)
target_compile_definitions(specden_ocio PUBLIC
  SPECDEN_DEFAULT_OCIO_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/config/specden.ocio")
set_target_properties(specden_ocio PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(specden_ocio PRIVATE -Wall -Wextra)
