# The Python package openmmvesicle: a SWIG module beside pure-Python modules, laid out in the build tree
# exactly as in the install tree (lib/python3/dist-packages/openmmvesicle).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
find_package(SWIG 4.0 REQUIRED)
include(UseSWIG)

# The Python module openmm of the OpenMM found above: an OpenMM built from source installs it under its prefix, where
# the interpreter does not look. OPENMM_PYTHONPATH is that folder when the interpreter does not import this very
# module by itself (then it goes on the tests' PYTHONPATH, and on a user's), else empty (Debian's).
get_filename_component(OPENMM_PREFIX ${OPENMM_INCLUDE_DIR} DIRECTORY)
set(PYVER python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR})
find_path(OPENMM_PYTHON_DIR openmm/__init__.py
  PATHS ${OPENMM_PREFIX}/lib/${PYVER}/site-packages ${OPENMM_PREFIX}/lib64/${PYVER}/site-packages
        ${OPENMM_PREFIX}/local/lib/${PYVER}/dist-packages ${OPENMM_PREFIX}/lib/python3/dist-packages
  NO_DEFAULT_PATH)
set(OPENMM_PYTHONPATH)
if(OPENMM_PYTHON_DIR)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=PYTHONPATH ${Python3_EXECUTABLE} -c
      "import os, openmm; print(os.path.dirname(os.path.dirname(os.path.realpath(openmm.__file__))))"
    OUTPUT_VARIABLE default_openmm OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  get_filename_component(openmm_python_dir ${OPENMM_PYTHON_DIR} REALPATH)
  if(NOT default_openmm STREQUAL openmm_python_dir)
    set(OPENMM_PYTHONPATH ${OPENMM_PYTHON_DIR})
  endif()
  message(STATUS "OpenMM's Python module: ${OPENMM_PYTHON_DIR}")
else()
  message(WARNING "No Python module openmm under ${OPENMM_PREFIX}: the package openmmvesicle builds, but its tests "
    "need the one of this OpenMM on PYTHONPATH")
endif()
# PYTHONPATH of the tests (and the example test above this folder): the build tree's package, then OpenMM's.
set(VESICLE_TEST_PYTHONPATH ${CMAKE_BINARY_DIR}/${VESICLE_PYTHON_DIR} ${OPENMM_PYTHONPATH})
string(REPLACE ";" ":" VESICLE_TEST_PYTHONPATH "${VESICLE_TEST_PYTHONPATH}")
set(VESICLE_TEST_PYTHONPATH ${VESICLE_TEST_PYTHONPATH} PARENT_SCOPE)
set(OPENMM_PYTHONPATH ${OPENMM_PYTHONPATH} PARENT_SCOPE)

set(PACKAGE_DIR ${CMAKE_BINARY_DIR}/${VESICLE_PYTHON_DIR}/openmmvesicle)
# The package knows which openmm it was built against, for its import to name the right one when another comes first.
set(OPENMM_PYTHON_VERSION "")
if(OPENMM_PYTHON_DIR)
  file(STRINGS ${OPENMM_PYTHON_DIR}/openmm/version.py version_line REGEX "^short_version = ")
  string(REGEX REPLACE "^short_version = '(.*)'$" "\\1" OPENMM_PYTHON_VERSION "${version_line}")
endif()
file(CONFIGURE OUTPUT ${PACKAGE_DIR}/_openmm_build.py CONTENT
"\"\"\"The OpenMM that this package was built against (written by CMake).\"\"\"
VERSION = \"${OPENMM_PYTHON_VERSION}\"
PYTHONPATH = \"${OPENMM_PYTHONPATH}\"
")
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
      ENVIRONMENT "PYTHONPATH=${VESICLE_TEST_PYTHONPATH}")
  endforeach()
endif()
