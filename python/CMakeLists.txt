# The Python module (issue #22): package gradcomp = python/gradcomp/*.py around the
# extension gradcomp._gradcomp, which links the C++ libraries. Built into
# build/<preset>/python/gradcomp/ by every build, so that
#   PYTHONPATH=build/<preset>/python python3 -c "import gradcomp"
# works from the build tree; `cmake --install build/<preset> --prefix P` installs it
# into P/${GRADCOMP_PYTHON_INSTALL_DIR}.

# The interpreter: the one the caller names (-DPython3_EXECUTABLE=... or
# -DPython3_ROOT_DIR=...), an active virtual environment's, else the system's
# (/usr/bin/python3, whose numpy, pandas, pybind11 and pytest come from Debian's
# packages, scripts/install-deps.sh) before any other python3 earlier on PATH.
if(NOT DEFINED Python3_EXECUTABLE AND NOT DEFINED Python3_ROOT_DIR AND NOT DEFINED ENV{VIRTUAL_ENV}
   AND EXISTS /usr/bin/python3)
  set(Python3_ROOT_DIR /usr)
endif()
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

# NO_EXTRAS: no link-time optimisation of the module (it links static libraries built
# without it; LTO would only lengthen the build).
pybind11_add_module(_gradcomp MODULE NO_EXTRAS module.cpp recording.cpp calibration.cpp run.cpp field.cpp)
target_link_libraries(_gradcomp PRIVATE gradcomp_experiments_usecase gradcomp_warnings)
target_compile_definitions(_gradcomp PRIVATE GRADCOMP_VERSION="${PROJECT_VERSION}")
set(GRADCOMP_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/gradcomp)
set_target_properties(_gradcomp PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${GRADCOMP_PYTHON_PACKAGE_DIR})

# The pure-Python files of the package, copied next to the extension at build time.
set(_gradcomp_py_files __init__.py __init__.pyi py.typed)
set(_gradcomp_py_outputs)
foreach(_f IN LISTS _gradcomp_py_files)
  add_custom_command(OUTPUT ${GRADCOMP_PYTHON_PACKAGE_DIR}/${_f}
                     COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/gradcomp/${_f}
                             ${GRADCOMP_PYTHON_PACKAGE_DIR}/${_f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gradcomp/${_f}
                     COMMENT "Copying python/gradcomp/${_f}")
  list(APPEND _gradcomp_py_outputs ${GRADCOMP_PYTHON_PACKAGE_DIR}/${_f})
endforeach()
add_custom_target(gradcomp_python_package ALL DEPENDS ${_gradcomp_py_outputs})
add_dependencies(_gradcomp gradcomp_python_package)

# Install: the layout of a virtual environment and of a plain prefix
# (lib/pythonX.Y/site-packages); Debian's own /usr uses lib/python3/dist-packages:
# -DGRADCOMP_PYTHON_INSTALL_DIR=lib/python3/dist-packages there.
set(GRADCOMP_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "Where cmake --install puts the gradcomp package, relative to the prefix")
install(TARGETS _gradcomp gradcomp_cmaes_pagmo LIBRARY DESTINATION ${GRADCOMP_PYTHON_INSTALL_DIR}/gradcomp
        COMPONENT python)
list(TRANSFORM _gradcomp_py_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/gradcomp/ OUTPUT_VARIABLE _gradcomp_py_sources)
install(FILES ${_gradcomp_py_sources} DESTINATION ${GRADCOMP_PYTHON_INSTALL_DIR}/gradcomp COMPONENT python)

# The pytest suite (tests/python/), one ctest per file, with the system interpreter.
# Not under GRADCOMP_SANITIZE: the extension is then instrumented but the interpreter
# is not, so Python would have to run with libasan and libubsan preloaded
# (LD_PRELOAD) and the preset's detect_leaks=1 would report the interpreter's own
# allocations at exit; the module is still built there (warnings as errors at -O1).
# The C++ code it calls is what the GoogleTest suites check under the sanitizers.
if(GRADCOMP_BUILD_TESTS AND NOT GRADCOMP_SANITIZE)
  file(GLOB _gradcomp_py_tests ${PROJECT_SOURCE_DIR}/tests/python/test_*.py)
  foreach(_t IN LISTS _gradcomp_py_tests)
    get_filename_component(_name ${_t} NAME_WE)
    add_test(NAME python_${_name}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${_t})
    set_tests_properties(python_${_name} PROPERTIES
      LABELS python
      TIMEOUT 300
      ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};GRADCOMP_EXE=$<TARGET_FILE:gradcomp>;GRADCOMP_SOURCE_DIR=${PROJECT_SOURCE_DIR};GRADCOMP_BUILD_DIR=${PROJECT_BINARY_DIR};GRADCOMP_PYTHON_INSTALL_DIR=${GRADCOMP_PYTHON_INSTALL_DIR}")
  endforeach()
endif()
