# Finds the OpenMM to build against: Debian's libopenmm-dev by default, or one installed in any prefix, given as
# -DOPENMM_DIR=PREFIX (only that prefix is searched) or through CMAKE_PREFIX_PATH (searched before the system).
# Neither Debian's package nor an OpenMM built from source ships a CMake config or a pkg-config file: find it by hand.
#
# Sets OPENMM_INCLUDE_DIR, OPENMM_LIBRARY, OPENMM_PLUGINS_DIR (OpenMM's own plugins: CPU platform, ...),
# OPENMM_CPU_LIBRARY, and OPENMM_LIBRARY_RPATH: OpenMM's library folder when the loader does not search it by
# itself, else empty. vesicle_install_rpath() gives a target its run path.
set(OPENMM_DIR "" CACHE PATH "Prefix of the OpenMM to build against (empty: Debian's, or one in CMAKE_PREFIX_PATH)")
# Another prefix on a reconfigure must not keep the paths found in the previous one.
set(openmm_search "${OPENMM_DIR}|${CMAKE_PREFIX_PATH}")
if(NOT openmm_search STREQUAL "${VESICLE_OPENMM_SEARCH}")
  unset(OPENMM_INCLUDE_DIR CACHE)
  unset(OPENMM_LIBRARY CACHE)
  unset(OPENMM_PLUGINS_DIR CACHE)
  unset(OPENMM_CPU_LIBRARY CACHE)
  unset(OPENMM_PYTHON_DIR CACHE)
endif()
set(VESICLE_OPENMM_SEARCH "${openmm_search}" CACHE INTERNAL "OPENMM_DIR and CMAKE_PREFIX_PATH of the cached OpenMM paths")

if(OPENMM_DIR)
  # Nothing from Debian's OpenMM may slip in when a prefix is given: headers of one version with the library of
  # another compile and then fail at load time.
  find_path(OPENMM_INCLUDE_DIR OpenMM.h PATHS ${OPENMM_DIR}/include NO_DEFAULT_PATH REQUIRED)
  find_library(OPENMM_LIBRARY OpenMM PATHS ${OPENMM_DIR}/lib ${OPENMM_DIR}/lib64 NO_DEFAULT_PATH REQUIRED)
else()
  find_path(OPENMM_INCLUDE_DIR OpenMM.h PATHS /usr/include /usr/local/openmm/include REQUIRED)
  find_library(OPENMM_LIBRARY OpenMM PATHS /usr/local/openmm/lib REQUIRED)
endif()
get_filename_component(OPENMM_LIBRARY_DIR ${OPENMM_LIBRARY} DIRECTORY)
# Beside the library that was found: lib/plugins in an OpenMM built from source, openmm/plugins in Debian's.
find_path(OPENMM_PLUGINS_DIR libOpenMMCPU.so
  PATHS ${OPENMM_LIBRARY_DIR}/plugins ${OPENMM_LIBRARY_DIR}/openmm/plugins
  NO_DEFAULT_PATH REQUIRED)
find_library(OPENMM_CPU_LIBRARY OpenMMCPU PATHS ${OPENMM_PLUGINS_DIR} NO_DEFAULT_PATH REQUIRED)
message(STATUS "OpenMM: ${OPENMM_LIBRARY}, headers ${OPENMM_INCLUDE_DIR}, CPU plugin ${OPENMM_CPU_LIBRARY}")

# Binaries carry only run paths relative to themselves; an OpenMM outside the loader's folders must be added, or
# the loader takes whichever libOpenMM.so it finds there (Debian's), already when the tests are listed at build time.
set(OPENMM_LIBRARY_RPATH)
if(NOT OPENMM_LIBRARY_DIR IN_LIST CMAKE_CXX_IMPLICIT_LINK_DIRECTORIES
   AND NOT OPENMM_LIBRARY_DIR IN_LIST CMAKE_PLATFORM_IMPLICIT_LINK_DIRECTORIES)
  set(OPENMM_LIBRARY_RPATH ${OPENMM_LIBRARY_DIR})
endif()

# INSTALL_RPATH of a target: the given folders (relative to it), then OpenMM's library folder where needed.
function(vesicle_install_rpath target)
  set(rpath ${ARGN} ${OPENMM_LIBRARY_RPATH})
  set_target_properties(${target} PROPERTIES INSTALL_RPATH "${rpath}")
endfunction()
