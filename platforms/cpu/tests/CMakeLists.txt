add_executable(TestCpuMembraneForce TestCpuMembraneForce.cpp)
target_include_directories(TestCpuMembraneForce PRIVATE ${CMAKE_SOURCE_DIR}/tests/cpp ${CMAKE_SOURCE_DIR}/platforms/cpu/include)
target_compile_definitions(TestCpuMembraneForce PRIVATE VESICLE_PLUGIN_DIR="${CMAKE_BINARY_DIR}/${VESICLE_PLUGIN_DIR}"
  VESICLE_OPENMM_PLUGINS_DIR="${OPENMM_PLUGINS_DIR}")
target_link_libraries(TestCpuMembraneForce PRIVATE VesiclePlugin GTest::gtest_main)
vesicle_install_rpath(TestCpuMembraneForce "$ORIGIN/../lib")
gtest_discover_tests(TestCpuMembraneForce TEST_PREFIX "CPU." DISCOVERY_TIMEOUT 60)
