cmake_minimum_required(VERSION 3.18)
project(ddarm_core CXX)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# The Python the workspace runs (make passes -DPython3_EXECUTABLE=<venv python>).
if(Python3_EXECUTABLE AND NOT Python_EXECUTABLE)
  set(Python_EXECUTABLE "${Python3_EXECUTABLE}")
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT RESULT_VARIABLE nanobind_missing)
if(nanobind_missing)
  message(FATAL_ERROR "ddarm_core needs nanobind for ${Python_EXECUTABLE} (pip install nanobind)")
endif()
find_package(nanobind CONFIG REQUIRED)

# Pinocchio: the pin wheel's (its cmeel prefix holds the headers and libraries; its
# CMake config asks for packages the wheels do not install, so the target is declared
# here with the config's compile definitions), else an installed Pinocchio's config.
execute_process(COMMAND "${Python_EXECUTABLE}" -c
  "import sysconfig, pathlib; p = pathlib.Path(sysconfig.get_paths()['purelib'], 'cmeel.prefix'); print(p if p.is_dir() else '')"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_PREFIX)
if(CMEEL_PREFIX AND EXISTS "${CMEEL_PREFIX}/lib/libpinocchio_default.so")
  if(NOT EXISTS "${CMEEL_PREFIX}/include/eigen3/Eigen/Dense")
    message(FATAL_ERROR "ddarm_core needs Eigen's headers in ${CMEEL_PREFIX} (pip install cmeel-eigen)")
  endif()
  add_library(ddarm_pinocchio INTERFACE)
  target_include_directories(ddarm_pinocchio SYSTEM INTERFACE "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3")
  target_compile_definitions(ddarm_pinocchio INTERFACE
    BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30 BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
    BOOST_FUSION_INVOKE_MAX_ARITY=12 PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION)
  target_link_libraries(ddarm_pinocchio INTERFACE
    "${CMEEL_PREFIX}/lib/libpinocchio_default.so" "${CMEEL_PREFIX}/lib/libboost_serialization.so")
  set(DDARM_CORE_RPATH "${CMEEL_PREFIX}/lib")
else()
  find_package(pinocchio REQUIRED)
  add_library(ddarm_pinocchio INTERFACE)
  target_link_libraries(ddarm_pinocchio INTERFACE pinocchio::pinocchio)
  set(DDARM_CORE_RPATH "")
endif()

# -ffp-contract=off: no fused multiply-adds, so each product and sum rounds as the Python
# formulation's does (the tests compare the two); no -march=native (against the wheel's
# libraries it breaks Eigen's alignment: TOOLCHAIN.md).
nanobind_add_module(_core NB_STATIC src/bindings.cpp src/plant_tick.cpp)
target_compile_options(_core PRIVATE -O2 -ffp-contract=off -Wall)
target_link_libraries(_core PRIVATE ddarm_pinocchio)
if(DDARM_CORE_RPATH)
  set_target_properties(_core PROPERTIES INSTALL_RPATH "${DDARM_CORE_RPATH}" BUILD_RPATH "${DDARM_CORE_RPATH}")
endif()

ament_python_install_package(${PROJECT_NAME})
install(TARGETS _core LIBRARY DESTINATION "${PYTHON_INSTALL_DIR}/${PROJECT_NAME}")

ament_package()
