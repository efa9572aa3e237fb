add_executable(TestSerializeMembraneForce TestSerializeMembraneForce.cpp)
target_link_libraries(TestSerializeMembraneForce PRIVATE VesiclePlugin GTest::gtest_main)
vesicle_install_rpath(TestSerializeMembraneForce "$ORIGIN/../lib")
gtest_discover_tests(TestSerializeMembraneForce TEST_PREFIX "Serialization." DISCOVERY_TIMEOUT 60)
