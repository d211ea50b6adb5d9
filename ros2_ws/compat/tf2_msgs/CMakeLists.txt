cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# ROS 2 Jazzy's tf2_msgs reduced to TFMessage (ros2_ws/compat/README.md): built only
# where the system has no tf2_msgs.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
