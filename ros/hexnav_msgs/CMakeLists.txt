cmake_minimum_required(VERSION 3.8)
project(hexnav_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# msg/ is a symlink to the hexnav repository's msg/ directory: the definitions
# the Rust crate encodes (src/msgs/hexnav_msgs.rs) are the ones built here.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GaitCommand.msg"
  "msg/GaitPlan.msg"
  "msg/NavigatorStatus.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
