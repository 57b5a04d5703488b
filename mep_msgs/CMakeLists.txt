cmake_minimum_required(VERSION 3.15)
project(mep_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(action_msgs REQUIRED)

# MEP_MSGS_PYTHON_ONLY (scripts/build_interfaces.sh sets it): generate only what rclpy uses, i.e. the C generator,
# the C type supports (introspection, Fast DDS), the type descriptions and the Python generator; no C++ headers and
# no C++ type supports. Off (colcon, a plain cmake build): every generator rosidl_default_generators brings.
option(MEP_MSGS_PYTHON_ONLY "build only the interface code rclpy needs (C, C type supports, Python)" OFF)
if(MEP_MSGS_PYTHON_ONLY)
  list(FILTER AMENT_EXTENSIONS_rosidl_generate_idl_interfaces EXCLUDE REGEX "^rosidl_(generator|typesupport[a-z_]*)_cpp:")
  message(STATUS "mep_msgs: MEP_MSGS_PYTHON_ONLY: generators ${AMENT_EXTENSIONS_rosidl_generate_idl_interfaces}")
endif()

file(GLOB _msgs RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "msg/*.msg")
file(GLOB _srvs RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "srv/*.srv")
file(GLOB _actions RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "action/*.action")
list(SORT _msgs)
list(SORT _srvs)
list(SORT _actions)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${_msgs} ${_srvs} ${_actions}
  DEPENDENCIES builtin_interfaces action_msgs
)

# The PyPI ros-jazzy-* wheels export <pkg>__rosidl_generator_py targets whose include folders are
# those of the machine that built the wheels (/opt/python/cp3XX-.../include); CMake's generate
# step then stops with "non-existent path". Swap in this interpreter's Python and NumPy headers.
# With a normal ROS install no target matches and nothing changes.
get_directory_property(_imported IMPORTED_TARGETS)
foreach(_t IN LISTS _imported)
  get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
  if(_inc AND "${_inc}" MATCHES "/opt/python/")
    list(FILTER _inc EXCLUDE REGEX "^/opt/python/")
    list(APPEND _inc ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    list(REMOVE_DUPLICATES _inc)
    set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
