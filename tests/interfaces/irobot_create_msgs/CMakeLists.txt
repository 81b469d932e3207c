cmake_minimum_required(VERSION 3.8)
project(irobot_create_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/HazardDetection.msg"
  "msg/HazardDetectionVector.msg"
  DEPENDENCIES std_msgs)

# The pip wheels' exported Python generator targets name the Python and NumPy headers of
# the machine they were built on; point them at this interpreter's.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
foreach(dep std_msgs builtin_interfaces service_msgs type_description_interfaces)
  set(target ${dep}::${dep}__rosidl_generator_py)
  if(TARGET ${target})
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    list(FILTER dirs EXCLUDE REGEX "^/opt/python")
    list(APPEND dirs ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${dirs}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
