# Debian's libopenmm-dev ships neither a CMake config nor a pkg-config file: find it by hand.
find_path(OPENMM_INCLUDE_DIR OpenMM.h PATHS /usr/include /usr/local/openmm/include REQUIRED)
find_library(OPENMM_LIBRARY OpenMM REQUIRED)
find_path(OPENMM_PLUGINS_DIR libOpenMMCPU.so
  PATHS /usr/lib/x86_64-linux-gnu/openmm/plugins /usr/lib/openmm/plugins /usr/local/openmm/lib/plugins
  REQUIRED)
find_library(OPENMM_CPU_LIBRARY OpenMMCPU PATHS ${OPENMM_PLUGINS_DIR} NO_DEFAULT_PATH REQUIRED)
message(STATUS "OpenMM: ${OPENMM_LIBRARY}, headers ${OPENMM_INCLUDE_DIR}, CPU plugin ${OPENMM_CPU_LIBRARY}")
