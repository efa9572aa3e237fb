# Reference kernels: the readable truth.
file(GLOB SOURCES src/*.cpp)
add_library(VesiclePluginReference SHARED ${SOURCES})
target_include_directories(VesiclePluginReference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(VesiclePluginReference SYSTEM PUBLIC ${OPENMM_INCLUDE_DIR}/openmm/reference)
target_link_libraries(VesiclePluginReference PRIVATE VesiclePlugin)
# Keep libVesiclePlugin as a dependency even though only inline code is used: it holds the serialization proxies.
target_link_options(VesiclePluginReference PRIVATE "LINKER:--no-as-needed")
target_compile_options(VesiclePluginReference PRIVATE ${VESICLE_WARNINGS})
set_target_properties(VesiclePluginReference PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${VESICLE_PLUGIN_DIR})
vesicle_install_rpath(VesiclePluginReference "$ORIGIN/..")
install(TARGETS VesiclePluginReference LIBRARY DESTINATION ${VESICLE_PLUGIN_DIR})

if(VESICLE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
