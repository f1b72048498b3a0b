# SPDX-License-Identifier: Apache-2.0
# Debian 12's exported targets list include directories that break a build:
# OCIO's config sits in /usr/share/cmake, so its prefix resolves to "/" ("/include"),
# OIIO names /usr/include/opencv4 (absent without OpenCV) and /usr/include, which as
# -isystem defeats libstdc++'s #include_next. Keep only real, non-default directories.
# Included by specden's own build and by its installed package config.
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

macro(specden_sanitise_dependency_includes)
  foreach(t OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util OpenColorIO::OpenColorIO)
    specden_sanitise_includes(${t})
  endforeach()
endmacro()
