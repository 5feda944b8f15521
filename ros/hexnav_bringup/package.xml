<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexnav_bringup</name>
  <version>0.1.0</version>
  <description>
    Launch file and configuration for hexnav, ROS 2 navigation for hexapod
    robots: starts the `hexnav run` node with its parameter file, and
    optionally RViz2 (with a hexnav view) and foxglove_bridge (a Foxglove
    layout is installed beside it).
  </description>
  <maintainer email="hexnav-maintainers@example.com">hexnav maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>hexnav_msgs</exec_depend>
  <exec_depend>rviz2</exec_depend>
  <exec_depend>rviz_default_plugins</exec_depend>
  <exec_depend>grid_map_rviz_plugin</exec_depend>
  <exec_depend>foxglove_bridge</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
