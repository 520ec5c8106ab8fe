# wbto's compiled core (wbto._native): the knot models, Box-FDDP, the whole-horizon QP and the wbc
# step in C++, with nanobind bindings. Built by the project's install (scikit-build-core,
# pyproject.toml) against the Pinocchio, ProxSuite and Eigen headers that the pin, proxsuite and
# cmeel-eigen wheels ship, i.e. exactly the Pinocchio that runs it (tests/test_native_build.py
# checks the versions).
cmake_minimum_required(VERSION 3.18)
project(wbto_native LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)

# the cmeel prefix of the running Python's site-packages (pin, proxsuite, cmeel-eigen, boost)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import cmeel; print(cmeel.__path__[0] + '.prefix')"
  OUTPUT_VARIABLE WBTO_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
if(NOT EXISTS "${WBTO_CMEEL_PREFIX}/lib/cmake/pinocchio")
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
            "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix')"
    OUTPUT_VARIABLE WBTO_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
list(PREPEND CMAKE_PREFIX_PATH "${WBTO_CMEEL_PREFIX}")
message(STATUS "wbto: cmeel prefix ${WBTO_CMEEL_PREFIX}")

execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)
find_package(pinocchio CONFIG REQUIRED)
# ProxSuite's dense ProxQP is header-only: its headers from the proxsuite wheel (its CMake config
# asks for cereal, which only its serialisation uses)
find_path(WBTO_PROXSUITE_INCLUDE proxsuite/proxqp/dense/dense.hpp PATHS "${WBTO_CMEEL_PREFIX}/include"
          NO_DEFAULT_PATH REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import importlib.metadata as m; print(m.version('proxsuite'))"
  OUTPUT_VARIABLE proxsuite_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
message(STATUS "wbto: Pinocchio ${pinocchio_VERSION}, ProxSuite ${proxsuite_VERSION}")

# -DWBTO_NATIVE_SYMBOLS=ON keeps the symbols (profiling with perf; nanobind strips them otherwise)
option(WBTO_NATIVE_SYMBOLS "keep the extension's symbols" OFF)
set(WBTO_STRIP "")
if(WBTO_NATIVE_SYMBOLS)
  set(WBTO_STRIP NOSTRIP)
endif()
nanobind_add_module(
  _native NB_STATIC ${WBTO_STRIP}
  src/native/module.cpp
  src/native/box_qp.cpp
  src/native/dense_kernels.cpp
  src/native/fddp.cpp
  src/native/robot_knots.cpp
  src/native/dynamics_contact.cpp
  src/native/dynamics_free.cpp
  src/native/dynamics_impulse.cpp
  src/native/wbc.cpp
  src/native/wbc_bindings.cpp
  src/native/ipqp.cpp
  src/native/ipqp_bindings.cpp)
# the AVX2 + FMA build of the dense knot kernels (src/native/dense_kernels.hpp), chosen at run
# time on CPUs that have them; on other compilers and CPUs only the generic build exists
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2 -mfma" WBTO_COMPILER_HAS_AVX2)
if(WBTO_COMPILER_HAS_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(_native PRIVATE src/native/dense_kernels_avx2.cpp)
  set_source_files_properties(src/native/dense_kernels_avx2.cpp PROPERTIES
                              COMPILE_OPTIONS "-mavx2;-mfma")
  set_source_files_properties(src/native/dense_kernels.cpp PROPERTIES
                              COMPILE_DEFINITIONS WBTO_HAVE_AVX2_KERNELS=1)
  message(STATUS "wbto: dense knot kernels: generic + avx2-fma")
else()
  message(STATUS "wbto: dense knot kernels: generic only")
endif()
target_include_directories(_native PRIVATE src/native "${WBTO_PROXSUITE_INCLUDE}")
target_link_libraries(_native PRIVATE pinocchio::pinocchio_default)
target_compile_definitions(_native PRIVATE WBTO_PINOCCHIO_VERSION="${pinocchio_VERSION}"
                                           WBTO_PROXSUITE_VERSION="${proxsuite_VERSION}")
target_compile_options(_native PRIVATE -O3 -Wno-deprecated-declarations)
# the shared libraries of the wheels, found beside the installed module (site-packages/wbto)
set_target_properties(_native PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib"
                                         BUILD_WITH_INSTALL_RPATH OFF)
install(TARGETS _native LIBRARY DESTINATION wbto)
