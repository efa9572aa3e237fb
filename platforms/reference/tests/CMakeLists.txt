add_executable(TestReferenceMembraneForce TestReferenceMembraneForce.cpp)
target_include_directories(TestReferenceMembraneForce PRIVATE ${CMAKE_SOURCE_DIR}/tests/cpp)
target_compile_definitions(TestReferenceMembraneForce PRIVATE VESICLE_PLUGIN_DIR="${CMAKE_BINARY_DIR}/${VESICLE_PLUGIN_DIR}"
  VESICLE_OPENMM_PLUGINS_DIR="${OPENMM_PLUGINS_DIR}")
target_link_libraries(TestReferenceMembraneForce PRIVATE VesiclePlugin GTest::gtest_main)
vesicle_install_rpath(TestReferenceMembraneForce "$ORIGIN/../lib")
gtest_discover_tests(TestReferenceMembraneForce TEST_PREFIX "Reference." DISCOVERY_TIMEOUT 60)
