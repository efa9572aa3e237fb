# openmm-vesicle: Noguchi–Gompper vesicles and red blood cells in MPCD flow, as an OpenMM plugin.
cmake_minimum_required(VERSION 3.18)
project(openmm-vesicle VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(VESICLE_BUILD_TESTS "Build the C++ and Python tests" ON)
option(VESICLE_BUILD_PYTHON "Build the Python wrapper" ON)
option(VESICLE_BUILD_BENCHMARKS "Build the benchmarks" ON)
# Off by default: libraries built for this processor (AVX2, FMA, ...) stop with an illegal instruction on a
# processor without them (another node of a cluster, an older machine).
option(VESICLE_NATIVE "Compile for this machine's processor (-march=native): faster, runs only on processors like it" OFF)
if(VESICLE_NATIVE)
  add_compile_options(-march=native)
endif()

include(cmake/FindOpenMM.cmake)
# Debian's interpreter, which sees python3-simtk and numpy (not a pyenv python3 first on PATH).
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()

# Build tree = install tree: lib/, lib/plugins/, lib/python3/dist-packages/openmmvesicle/.
set(VESICLE_LIB_DIR lib)
set(VESICLE_PLUGIN_DIR lib/plugins)
set(VESICLE_PYTHON_DIR lib/python3/dist-packages)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${VESICLE_LIB_DIR})
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# Every binary finds its libraries relative to itself, in the build tree and after install alike.
set(CMAKE_BUILD_WITH_INSTALL_RPATH ON)

set(VESICLE_WARNINGS -Wall -Wextra -Wno-unused-parameter)

# ---- main library: public API, ForceImpls, shared physics, serialization proxies ----
file(GLOB VESICLE_API_SOURCES openmmapi/src/*.cpp openmmapi/src/membrane/*.cpp openmmapi/src/mpcd/*.cpp serialization/src/*.cpp)
add_library(VesiclePlugin SHARED ${VESICLE_API_SOURCES})
target_include_directories(VesiclePlugin PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/openmmapi/include>
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/serialization/include>)
# OpenMM's headers as system ones, here and in every target that links this one: their own warnings are not ours.
target_include_directories(VesiclePlugin SYSTEM PUBLIC ${OPENMM_INCLUDE_DIR})
target_link_libraries(VesiclePlugin PUBLIC ${OPENMM_LIBRARY})
target_compile_options(VesiclePlugin PRIVATE ${VESICLE_WARNINGS})
vesicle_install_rpath(VesiclePlugin "$ORIGIN")

if(VESICLE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(platforms/reference)
add_subdirectory(platforms/cpu)

install(TARGETS VesiclePlugin LIBRARY DESTINATION ${VESICLE_LIB_DIR})
install(DIRECTORY openmmapi/include/ serialization/include/ DESTINATION include/openmmvesicle)

if(VESICLE_BUILD_TESTS)
  add_subdirectory(serialization/tests)
endif()
if(VESICLE_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(VESICLE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

if(VESICLE_BUILD_TESTS AND VESICLE_BUILD_PYTHON)
  # Install into a fresh prefix and use it from a clean environment.
  add_test(NAME install.check
    COMMAND bash ${CMAKE_SOURCE_DIR}/tests/install/check_install.sh ${CMAKE_BINARY_DIR} "${OPENMM_PYTHONPATH}")
  # The relaxation example (the force under OpenMM's Langevin integrator), on a tiny run.
  add_test(NAME example.vesicle_relaxation
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/examples/vesicle_relaxation.py --steps 200 --subdivisions 2)
  set_tests_properties(example.vesicle_relaxation PROPERTIES
    ENVIRONMENT "PYTHONPATH=${VESICLE_TEST_PYTHONPATH}")
endif()

if(VESICLE_BUILD_TESTS)
  # The MPCD pieces on their own (cell lists, collisions), without a Context.
  add_executable(TestMPCDPieces tests/cpp/TestMPCDPieces.cpp)
  target_link_libraries(TestMPCDPieces PRIVATE VesiclePlugin GTest::gtest_main)
  target_compile_options(TestMPCDPieces PRIVATE ${VESICLE_WARNINGS})
  vesicle_install_rpath(TestMPCDPieces "$ORIGIN/../lib")
  gtest_discover_tests(TestMPCDPieces DISCOVERY_TIMEOUT 60)
endif()
