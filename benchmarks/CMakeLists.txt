find_package(benchmark REQUIRED)
add_executable(MembraneForceBenchmark MembraneForceBenchmark.cpp)
target_include_directories(MembraneForceBenchmark PRIVATE ${CMAKE_SOURCE_DIR}/tests/cpp
  ${CMAKE_SOURCE_DIR}/platforms/cpu/include ${CMAKE_SOURCE_DIR}/platforms/reference/include)
target_include_directories(MembraneForceBenchmark SYSTEM PRIVATE
  ${OPENMM_INCLUDE_DIR}/openmm/reference ${OPENMM_INCLUDE_DIR}/openmm/cpu)
target_compile_definitions(MembraneForceBenchmark PRIVATE VESICLE_PLUGIN_DIR="${CMAKE_BINARY_DIR}/${VESICLE_PLUGIN_DIR}"
  VESICLE_OPENMM_PLUGINS_DIR="${OPENMM_PLUGINS_DIR}")
target_link_libraries(MembraneForceBenchmark PRIVATE VesiclePlugin benchmark::benchmark ${OPENMM_CPU_LIBRARY})
vesicle_install_rpath(MembraneForceBenchmark "$ORIGIN/../lib" ${OPENMM_PLUGINS_DIR})

add_executable(MPCDBenchmark MPCDBenchmark.cpp)
target_include_directories(MPCDBenchmark PRIVATE ${CMAKE_SOURCE_DIR}/tests/cpp)
target_compile_definitions(MPCDBenchmark PRIVATE VESICLE_PLUGIN_DIR="${CMAKE_BINARY_DIR}/${VESICLE_PLUGIN_DIR}"
  VESICLE_OPENMM_PLUGINS_DIR="${OPENMM_PLUGINS_DIR}")
target_link_libraries(MPCDBenchmark PRIVATE VesiclePlugin benchmark::benchmark)
vesicle_install_rpath(MPCDBenchmark "$ORIGIN/../lib")
