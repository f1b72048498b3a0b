# SPDX-License-Identifier: Apache-2.0
# specden: removes the colour noise of spectral Monte Carlo renders.
cmake_minimum_required(VERSION 3.25)
project(specden VERSION 0.1.0 LANGUAGES CXX)

option(SPECDEN_BUILD_TESTS "Build the doctest suite" ON)
option(SPECDEN_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(SPECDEN_BUILD_PYTHON "Build the Python module (pybind11, numpy)" ON)
option(SPECDEN_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SPECDEN_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; implies the sanitizers)" OFF)

# Sanitizers apply to every target of the build (libraries, tests, tools), so the
# whole suite runs instrumented; CI does this in a second build folder.
if(SPECDEN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "specden: SPECDEN_FUZZ needs clang (libFuzzer), e.g. -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  set(SPECDEN_SANITIZE ON)
  # Coverage for the fuzzers in every library; the fuzz targets link libFuzzer itself.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(SPECDEN_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Each dependency comes from a Debian 12 package through its own CMake config;
# a missing one is named together with the package that provides it.
function(specden_require pkg debian_pkg)
  find_package(${pkg} CONFIG QUIET ${ARGN})
  if(NOT ${pkg}_FOUND)
    message(FATAL_ERROR "specden: ${pkg} not found. Install the Debian package "
                        "'${debian_pkg}' (scripts/install-deps.sh does this).")
  endif()
  message(STATUS "specden: found ${pkg} ${${pkg}_VERSION}")
endfunction()

specden_require(dnnl libdnnl-dev)
specden_require(OpenImageIO libopenimageio-dev)
# Debian 12 puts OCIO's config straight in /usr/share/cmake, outside the search pattern.
specden_require(OpenColorIO libopencolorio-dev PATHS /usr/share/cmake)
specden_require(OpenEXR libopenexr-dev)
specden_require(nlohmann_json nlohmann-json3-dev)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# Open MPI (libopenmpi-dev) for data-parallel training; on when found.
find_package(MPI QUIET COMPONENTS CXX)
option(SPECDEN_WITH_MPI "Data-parallel specden-train over MPI" ${MPI_CXX_FOUND})
if(SPECDEN_WITH_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "specden: SPECDEN_WITH_MPI needs MPI. Install the Debian packages "
                      "'libopenmpi-dev' and 'openmpi-bin' (scripts/install-deps.sh does this).")
endif()
message(STATUS "specden: data-parallel training over MPI: ${SPECDEN_WITH_MPI}")
if(SPECDEN_BUILD_TESTS)
  specden_require(doctest doctest-dev)
endif()
if(SPECDEN_BUILD_PYTHON)
  # Debian's python3 (the one Blender runs and python3-numpy serves), not another one first in PATH.
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  specden_require(pybind11 pybind11-dev)
endif()

include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/specdenDebianFixes.cmake)
specden_sanitise_dependency_includes()

include(GNUInstallDirs)
set(SPECDEN_MODELS_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/specden/models)
set(SPECDEN_SOURCE_MODELS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/models)

add_subdirectory(core)
add_subdirectory(ocio)
add_subdirectory(plugin/pipeline)
add_subdirectory(plugin)
if(SPECDEN_BUILD_PYTHON)
  add_subdirectory(plugin/python)
endif()

# find_package(specden) for downstream projects: the three static libraries (the
# public one needs the other two at link time), the public header and the config.
include(CMakePackageConfigHelpers)
install(TARGETS specden specden_pipeline specden_core specden_ocio EXPORT specdenTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY plugin/include/specden DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(SPECDEN_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/specden)
install(EXPORT specdenTargets NAMESPACE specden:: DESTINATION ${SPECDEN_CMAKE_DIR})
configure_package_config_file(cmake/specdenConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/specdenConfig.cmake INSTALL_DESTINATION ${SPECDEN_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/specdenConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/specdenConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/specdenConfigVersion.cmake
              cmake/specdenDebianFixes.cmake
        DESTINATION ${SPECDEN_CMAKE_DIR})

if(SPECDEN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPECDEN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
