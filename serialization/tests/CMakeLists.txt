add_executable(TestSerializeMembraneForce TestSerializeMembraneForce.cpp)
target_link_libraries(TestSerializeMembraneForce PRIVATE VesiclePlugin GTest::gtest_main)
set_target_properties(TestSerializeMembraneForce PROPERTIES INSTALL_RPATH "$ORIGIN/../lib")
gtest_discover_tests(TestSerializeMembraneForce TEST_PREFIX "Serialization." DISCOVERY_TIMEOUT 60)
