# The compiled part of tskill: the force/impedance law's control step with the arm's dynamics
# (tactile_dsl.control.native_law), a nanobind extension on Eigen and pinocchio's headers (both
# header-only here; from the cmeel-eigen, libpinocchio and cmeel-boost build requirements); the
# DMP's unit rollout (tactile_dsl.motion.native_dmp) and the run loop's per-cycle arithmetic
# (tactile_dsl.run.native_cycle), plain C++.
# Built by scikit-build-core when the project is installed (pip install ., pip install -e .).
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
# the headers as the cmeel wheels install them, wherever the build's Python has them
function(cmeel_include dist subdir out)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import importlib.metadata as m; print(m.distribution('${dist}').locate_file('cmeel.prefix/include/${subdir}'))"
    OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE dir COMMAND_ERROR_IS_FATAL ANY)
  set(${out} "${dir}" PARENT_SCOPE)
endfunction()
cmeel_include(cmeel-eigen eigen3 EIGEN3_INCLUDE_DIR)
cmeel_include(libpinocchio "" PINOCCHIO_INCLUDE_DIR)
cmeel_include(cmeel-boost "" BOOST_INCLUDE_DIR)
foreach(header "${EIGEN3_INCLUDE_DIR}/Eigen/Core" "${PINOCCHIO_INCLUDE_DIR}/pinocchio/multibody.hpp"
               "${BOOST_INCLUDE_DIR}/boost/variant.hpp")
  if(NOT EXISTS "${header}")
    message(FATAL_ERROR "${header} was not found")
  endif()
endforeach()

nanobind_add_module(native_law NOMINSIZE
  tactile_dsl/control/native_law.cpp tactile_dsl/control/native_chain.cpp)
target_include_directories(native_law SYSTEM PRIVATE
  "${EIGEN3_INCLUDE_DIR}" "${PINOCCHIO_INCLUDE_DIR}" "${BOOST_INCLUDE_DIR}")
# what pinocchio's own CMake configuration asks of its users (its joint variant's size)
target_compile_definitions(native_law PRIVATE
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30 BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
  BOOST_FUSION_INVOKE_MAX_ARITY=12)
install(TARGETS native_law LIBRARY DESTINATION tactile_dsl/control)

nanobind_add_module(native_cycle NOMINSIZE tactile_dsl/run/native_cycle.cpp)
install(TARGETS native_cycle LIBRARY DESTINATION tactile_dsl/run)

nanobind_add_module(native_dmp NOMINSIZE tactile_dsl/motion/native_dmp.cpp)
install(TARGETS native_dmp LIBRARY DESTINATION tactile_dsl/motion)
