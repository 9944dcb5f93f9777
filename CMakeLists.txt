# The compiled part of tskill: the force/impedance law's control step (tactile_dsl.control.native_law),
# a nanobind extension on Eigen (header-only, from the cmeel-eigen build requirement). Built by
# scikit-build-core when the project is installed (pip install ., pip install -e .).
cmake_minimum_required(VERSION 3.18...3.31)
project(tskill_native LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)
# Eigen's headers as the cmeel-eigen wheel installs them, wherever the build's Python has it
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import importlib.metadata as m; print(m.distribution('cmeel-eigen').locate_file('cmeel.prefix/include/eigen3'))"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE EIGEN3_INCLUDE_DIR COMMAND_ERROR_IS_FATAL ANY)
if(NOT EXISTS "${EIGEN3_INCLUDE_DIR}/Eigen/Core")
  message(FATAL_ERROR "Eigen's headers were not found at ${EIGEN3_INCLUDE_DIR}")
endif()

nanobind_add_module(native_law NOMINSIZE tactile_dsl/control/native_law.cpp)
target_include_directories(native_law SYSTEM PRIVATE "${EIGEN3_INCLUDE_DIR}")
install(TARGETS native_law LIBRARY DESTINATION tactile_dsl/control)
