cmake_minimum_required(VERSION 3.16)
project(hcs_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MruMotion.msg"
  "msg/WinchState.msg"
  "msg/ServoCommand.msg"
  "msg/ControllerStatus.msg"
  "msg/PlantTruth.msg"
  "msg/TuningReport.msg"
  "msg/EStop.msg"
  "msg/ServoStatus.msg"
  "srv/SetMode.srv"
  DEPENDENCIES std_msgs
)

# The PyPI ROS wheels export include paths of the machine they were built on
# (/opt/python/cp3XX-.../include, .../numpy/_core/include). Replace them by this
# machine's Python and NumPy include dirs. Must come after
# rosidl_generate_interfaces(): some imported targets are only found inside it.
get_property(_hcs_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_tgt IN LISTS _hcs_imported)
  get_target_property(_dirs ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_fixed "")
    set(_changed FALSE)
    foreach(_d IN LISTS _dirs)
      if(_d MATCHES "^/opt/python/.*numpy")
        list(APPEND _fixed ${Python3_NumPy_INCLUDE_DIRS})
        set(_changed TRUE)
      elseif(_d MATCHES "^/opt/python/")
        list(APPEND _fixed ${Python3_INCLUDE_DIRS})
        set(_changed TRUE)
      else()
        list(APPEND _fixed ${_d})
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _fixed)
      set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fixed}")
    endif()
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
