cmake_minimum_required(VERSION 3.25)
project(gradcomp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GRADCOMP_WERROR "Treat compiler warnings as errors" OFF)
option(GRADCOMP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GRADCOMP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(GRADCOMP_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(GRADCOMP_BUILD_PYTHON "Build the Python module gradcomp (python/, needs pybind11)" ON)

# The static libraries are linked into the Python module (a shared object) too, so
# they are position-independent; without semantic interposition, -fPIC makes the same
# inlining decisions as the executables' default -fPIE (GCC's -O3 warnings differ
# otherwise) and costs them nothing.
if(GRADCOMP_BUILD_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  add_compile_options($<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-fno-semantic-interposition>)
endif()

# Warnings for our own targets only; third-party headers come in as SYSTEM.
add_library(gradcomp_warnings INTERFACE)
target_compile_options(gradcomp_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual)
if(GRADCOMP_WERROR)
  target_compile_options(gradcomp_warnings INTERFACE -Werror)
endif()
if(GRADCOMP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  # Eigen switches to its own aligned allocator (a header word before each block)
  # when __SANITIZE_ADDRESS__ is set; the libraries we link (pagmo, Ceres) were built
  # without it and allocate with plain malloc. Objects crossing that boundary (e.g.
  # pagmo::cmaes' Eigen members, freed in our code) would then be freed with the wrong
  # allocator. glibc's and ASan's malloc are 16-byte aligned, which is all Eigen needs
  # here (SSE2, EIGEN_DEFAULT_ALIGN_BYTES 16): keep the libraries' choice.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(NLopt REQUIRED)
find_package(Pagmo REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

# Git commit for the run manifest (empty when not a checkout).
execute_process(COMMAND git rev-parse --short=12 HEAD
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE GRADCOMP_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)

add_subdirectory(model)
add_subdirectory(estimators)
add_subdirectory(experiments)

if(GRADCOMP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(GRADCOMP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(GRADCOMP_BUILD_PYTHON)
  add_subdirectory(python)
endif()
