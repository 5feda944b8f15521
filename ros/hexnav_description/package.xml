<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexnav_description</name>
  <version>0.1.0</version>
  <description>
    The URDF of hexnav's physics hexapod (a box body and six legs of coxa,
    femur and tibia joints), so RViz and Foxglove draw it from the
    /joint_states and /tf of a simulated run. Generated from the hexnav
    repository's robot build; do not edit by hand.
  </description>
  <maintainer email="hexnav-maintainers@example.com">hexnav maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <exec_depend>robot_state_publisher</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
