# CPU kernels: the Reference physics, multithreaded with the CPU platform's ThreadPool.
file(GLOB SOURCES src/*.cpp)
add_library(VesiclePluginCPU SHARED ${SOURCES})
target_include_directories(VesiclePluginCPU PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/platforms/reference/include)
target_include_directories(VesiclePluginCPU SYSTEM PUBLIC
  ${OPENMM_INCLUDE_DIR}/openmm/reference ${OPENMM_INCLUDE_DIR}/openmm/cpu)
target_link_libraries(VesiclePluginCPU PRIVATE VesiclePlugin ${OPENMM_CPU_LIBRARY})
target_link_options(VesiclePluginCPU PRIVATE "LINKER:--no-as-needed")
target_compile_options(VesiclePluginCPU PRIVATE ${VESICLE_WARNINGS})
set_target_properties(VesiclePluginCPU PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${VESICLE_PLUGIN_DIR})
vesicle_install_rpath(VesiclePluginCPU "$ORIGIN/.." ${OPENMM_PLUGINS_DIR})
install(TARGETS VesiclePluginCPU LIBRARY DESTINATION ${VESICLE_PLUGIN_DIR})

if(VESICLE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
