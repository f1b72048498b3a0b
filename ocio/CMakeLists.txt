# SPDX-License-Identifier: Apache-2.0
# specden_ocio: colour alone: transforms through OpenColorIO, the YUV transform and
# the YUV merge. The networks are run by plugin/pipeline.
add_library(specden_ocio STATIC color_config.cpp merge.cpp spectral_observer.cpp yuv.cpp)
target_compile_features(specden_ocio PUBLIC cxx_std_17)
target_include_directories(specden_ocio PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(specden_ocio PUBLIC specden_core PRIVATE OpenColorIO::OpenColorIO)
target_compile_definitions(specden_ocio PRIVATE
  SPECDEN_INSTALL_OCIO_CONFIG="${CMAKE_INSTALL_FULL_DATADIR}/specden/ocio/specden.ocio"
  SPECDEN_SOURCE_OCIO_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/config/specden.ocio")
install(FILES config/specden.ocio DESTINATION ${CMAKE_INSTALL_DATADIR}/specden/ocio)
set_target_properties(specden_ocio PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(specden_ocio PRIVATE -Wall -Wextra)
