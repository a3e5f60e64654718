<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mini_decision</name>
  <version>0.1.0</version>
  <description>The decision-making node of the social robot Mini: a motivational model and a learned policy choose Mini's next action every 0.5 s.</description>
  <maintainer email="mini-decision@example.org">mini-decision developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>cargo</buildtool_depend>

  <!-- The node speaks DDS itself (ros2-client); these are for its launch file. -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>mini_decision_msgs</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
