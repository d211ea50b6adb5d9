cmake_minimum_required(VERSION 3.8)
project(control_msgs)

# ROS 2 Jazzy's control_msgs (5.8.0) reduced to what a FollowJointTrajectory action server
# and its clients exchange (ros2_ws/compat/README.md): built only where the system has no
# control_msgs. The definitions are ros-controls/control_msgs' own (jazzy branch).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "action/FollowJointTrajectory.action"
  "msg/JointComponentTolerance.msg"
  "msg/JointTolerance.msg"
  "msg/JointTrajectoryControllerState.msg"
  "srv/QueryTrajectoryState.srv"
  DEPENDENCIES action_msgs builtin_interfaces geometry_msgs std_msgs trajectory_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
