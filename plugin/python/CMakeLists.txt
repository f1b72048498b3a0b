# SPDX-License-Identifier: Apache-2.0
# The Python module `specden` (pybind11 and numpy from Debian), built into
# <build>/python so that PYTHONPATH=build/python finds it, and installed where
# Debian's python3 looks (dist-packages; Blender 3.4 on Debian runs the same Python).
add_library(specden_python MODULE module.cpp)
target_link_libraries(specden_python PRIVATE pybind11::module specden OpenImageIO::OpenImageIO)
target_compile_options(specden_python PRIVATE -Wall -Wextra)
set_target_properties(specden_python PROPERTIES
  OUTPUT_NAME specden PREFIX "" SUFFIX "${PYTHON_MODULE_EXTENSION}"
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python
  CXX_VISIBILITY_PRESET hidden)
if(SPECDEN_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # Python itself is not instrumented: the module takes the sanitizer runtime as a
  # shared library, which the test preloads (tests/CMakeLists.txt).
  target_link_options(specden_python PRIVATE -shared-libasan)
endif()
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(SPECDEN_PYTHON_INSTALL_DIR lib/python3/dist-packages)
else()
  set(SPECDEN_PYTHON_INSTALL_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
endif()
set(SPECDEN_PYTHON_INSTALL_DIR ${SPECDEN_PYTHON_INSTALL_DIR} PARENT_SCOPE)
install(TARGETS specden_python LIBRARY DESTINATION ${SPECDEN_PYTHON_INSTALL_DIR})
# The Blender add-on, which imports the module above (README: "Blender").
install(DIRECTORY ${PROJECT_SOURCE_DIR}/plugin/blender/specden_blender
        DESTINATION ${CMAKE_INSTALL_DATADIR}/specden/blender PATTERN "__pycache__" EXCLUDE)
