# SPDX-License-Identifier: Apache-2.0
# specden: removes the colour noise of spectral Monte Carlo renders.
cmake_minimum_required(VERSION 3.25)
project(specden VERSION 0.1.0 LANGUAGES CXX)

option(SPECDEN_BUILD_TESTS "Build the doctest suite" ON)
option(SPECDEN_BUILD_BENCH "Build the benchmarks in bench/" ON)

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
find_package(OpenMP REQUIRED COMPONENTS CXX)
if(SPECDEN_BUILD_TESTS)
  specden_require(doctest doctest-dev)
endif()

# Debian 12's exported targets list include directories that break the build:
# OCIO's config sits in /usr/share/cmake, so its prefix resolves to "/" ("/include"),
# OIIO names /usr/include/opencv4 (absent without OpenCV) and /usr/include, which as
# -isystem defeats libstdc++'s #include_next. Keep only real, non-default directories.
function(specden_sanitise_includes target)
  if(NOT TARGET ${target})
    return()
  endif()
  get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT dirs)
    return()
  endif()
  set(kept "")
  foreach(d IN LISTS dirs)
    if(EXISTS "${d}" AND NOT d STREQUAL "/usr/include" AND NOT d STREQUAL "/include")
      list(APPEND kept "${d}")
    endif()
  endforeach()
  set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${kept}")
endfunction()
foreach(t OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util OpenColorIO::OpenColorIO)
  specden_sanitise_includes(${t})
endforeach()

include(GNUInstallDirs)
set(SPECDEN_MODELS_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/specden/models)
set(SPECDEN_SOURCE_MODELS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/models)

add_subdirectory(core)
add_subdirectory(ocio)
add_subdirectory(plugin)

if(SPECDEN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPECDEN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
