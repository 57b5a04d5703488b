# colcon's build of mep_ros (package.xml: build_type ament_cmake): it builds the nested interface
# package mep_msgs/ and installs it into the same prefix, then installs the Python package with
# setup.py as colcon's ament_python build would. Why one colcon package builds two ament packages:
# colcon (and rosdep) stop looking for packages below a folder that is one, so a nested mep_msgs/
# is never found by `colcon build` (docs/ros.md, "Why this layout"). pip ignores this file.
cmake_minimum_required(VERSION 3.15)
project(mep_ros NONE)

find_package(ament_cmake REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# 1. mep_msgs: its own CMake project (mep_msgs/CMakeLists.txt, the same one scripts/build_interfaces.sh
#    builds into .venv), configured and built with this build, installed with this package.
include(ExternalProject)
ExternalProject_Add(mep_msgs
  SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/mep_msgs"
  BINARY_DIR "${CMAKE_CURRENT_BINARY_DIR}/mep_msgs"
  CMAKE_ARGS
    "-DCMAKE_INSTALL_PREFIX=${CMAKE_INSTALL_PREFIX}"
    "-DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}"
    "-DPython3_EXECUTABLE=${Python3_EXECUTABLE}"
    -DBUILD_TESTING=OFF
  BUILD_ALWAYS TRUE  # mep_msgs' own make decides what is out of date (a new .msg, an edited .srv)
  INSTALL_COMMAND ""
)
install(CODE "
  execute_process(COMMAND \"${CMAKE_COMMAND}\" --install \"${CMAKE_CURRENT_BINARY_DIR}/mep_msgs\"
                  --prefix \"\${CMAKE_INSTALL_PREFIX}\" RESULT_VARIABLE _rc)
  if(_rc)
    message(FATAL_ERROR \"installing mep_msgs failed (exit \${_rc})\")
  endif()
")

# 2. mep_ros itself: setup.py install (setup.cfg puts the executables in lib/mep_ros for `ros2 run`;
#    data_files put worlds/, config/ and package.xml under share/mep_ros), as colcon's ament_python does.
set(_py_build "${CMAKE_CURRENT_BINARY_DIR}/python")
install(CODE "
  execute_process(
    COMMAND \"${Python3_EXECUTABLE}\" setup.py -q
      egg_info --egg-base \"${_py_build}\"
      build --build-base \"${_py_build}/build\"
      install --prefix \"\${CMAKE_INSTALL_PREFIX}\" --single-version-externally-managed
        --record \"${_py_build}/install.log\"
    WORKING_DIRECTORY \"${CMAKE_CURRENT_SOURCE_DIR}\"
    RESULT_VARIABLE _rc)
  if(_rc)
    message(FATAL_ERROR \"setup.py install of mep_ros failed (exit \${_rc})\")
  endif()
")
file(MAKE_DIRECTORY "${_py_build}")

ament_package()
