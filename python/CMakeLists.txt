# The Python package openmmvesicle: a SWIG module beside pure-Python modules, laid out in the build tree
# exactly as in the install tree (lib/python3/dist-packages/openmmvesicle).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
find_package(SWIG 4.0 REQUIRED)
include(UseSWIG)

set(PACKAGE_DIR ${CMAKE_BINARY_DIR}/${VESICLE_PYTHON_DIR}/openmmvesicle)
set_property(SOURCE vesicleplugin.i PROPERTY CPLUSPLUS ON)
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy; print(numpy.get_include())"
  OUTPUT_VARIABLE NUMPY_INCLUDE_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
find_file(NUMPY_SWIG_FILE numpy.i PATHS ${NUMPY_INCLUDE_DIR}/numpy NO_DEFAULT_PATH REQUIRED)
get_filename_component(NUMPY_SWIG_DIR ${NUMPY_SWIG_FILE} DIRECTORY)
set_property(SOURCE vesicleplugin.i PROPERTY INCLUDE_DIRECTORIES
  ${CMAKE_SOURCE_DIR}/openmmapi/include ${CMAKE_CURRENT_SOURCE_DIR} ${NUMPY_SWIG_DIR})
swig_add_library(vesicleplugin_python TYPE MODULE LANGUAGE python
  OUTPUT_DIR ${PACKAGE_DIR} OUTFILE_DIR ${CMAKE_CURRENT_BINARY_DIR}
  SOURCES vesicleplugin.i)
set_property(TARGET vesicleplugin_python PROPERTY SWIG_COMPILE_OPTIONS -doxygen)
set_property(TARGET vesicleplugin_python PROPERTY SWIG_DEPENDS openmm_bases.i
  ${CMAKE_SOURCE_DIR}/openmmapi/include/MembraneForce.h ${CMAKE_SOURCE_DIR}/openmmapi/include/MPCDIntegrator.h)
set_target_properties(vesicleplugin_python PROPERTIES
  OUTPUT_NAME _vesicleplugin PREFIX ""
  LIBRARY_OUTPUT_DIRECTORY ${PACKAGE_DIR})
vesicle_install_rpath(vesicleplugin_python "$ORIGIN/../../..")
target_include_directories(vesicleplugin_python PRIVATE ${Python3_INCLUDE_DIRS} ${NUMPY_INCLUDE_DIR})
target_link_libraries(vesicleplugin_python PRIVATE VesiclePlugin)
target_compile_options(vesicleplugin_python PRIVATE -Wno-unused-parameter -Wno-missing-field-initializers)

# The pure-Python modules and the package's data (calibrations), copied next to the extension.
file(GLOB PYTHON_SOURCES RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/openmmvesicle
  ${CMAKE_CURRENT_SOURCE_DIR}/openmmvesicle/*.py ${CMAKE_CURRENT_SOURCE_DIR}/openmmvesicle/data/*.csv)
set(COPIED)
foreach(name ${PYTHON_SOURCES})
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/openmmvesicle/${name})
  add_custom_command(OUTPUT ${PACKAGE_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy ${src} ${PACKAGE_DIR}/${name} DEPENDS ${src})
  list(APPEND COPIED ${PACKAGE_DIR}/${name})
endforeach()
add_custom_target(python_package ALL DEPENDS ${COPIED} vesicleplugin_python VesiclePluginReference VesiclePluginCPU)

install(DIRECTORY ${PACKAGE_DIR} DESTINATION ${VESICLE_PYTHON_DIR}
  PATTERN "__pycache__" EXCLUDE)
install(TARGETS vesicleplugin_python LIBRARY DESTINATION ${VESICLE_PYTHON_DIR}/openmmvesicle)

if(VESICLE_BUILD_TESTS)
  # Each pytest file is one ctest test, run against the build tree's package with Debian's interpreter.
  file(GLOB PYTHON_TESTS ${CMAKE_SOURCE_DIR}/tests/python/test_*.py)
  foreach(test ${PYTHON_TESTS})
    get_filename_component(name ${test} NAME_WE)
    add_test(NAME python.${name}
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test})
    set_tests_properties(python.${name} PROPERTIES
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/${VESICLE_PYTHON_DIR}")
  endforeach()
endif()
