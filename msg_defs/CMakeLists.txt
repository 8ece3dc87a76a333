cmake_minimum_required(VERSION 3.16)
project(roller_twin_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

# ROS 2 from PyPI wheels: the exported *__rosidl_generator_py (and other) imported targets of the
# wheels list include directories of the machine the wheels were built on. CMake refuses to
# generate with non-existent INTERFACE_INCLUDE_DIRECTORIES, so drop those entries here. On a
# regular ROS 2 install every entry exists and this loop changes nothing.
function(roller_twin_prune_missing_includes)
  get_property(_dirs DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _dirs)
    get_target_property(_incs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_incs)
      set(_kept "")
      foreach(_inc IN LISTS _incs)
        if(_inc MATCHES "^\\$<" OR EXISTS "${_inc}")
          list(APPEND _kept "${_inc}")
        endif()
      endforeach()
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
    endif()
  endforeach()
endfunction()
roller_twin_prune_missing_includes()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/RollerVibration.msg"
  "msg/SoilStiffness.msg"
  "msg/ExcitationCommand.msg"
  "msg/TwinTruth.msg"
  DEPENDENCIES std_msgs
)

# rosidl_generate_interfaces imports more targets (type support of the dependencies)
roller_twin_prune_missing_includes()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
