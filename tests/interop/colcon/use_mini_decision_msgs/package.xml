<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>use_mini_decision_msgs</name>
  <version>0.1.0</version>
  <description>A downstream package of the colcon check: C and C++ programs built against mini_decision_msgs the way a node's package would be.</description>
  <maintainer email="mini-decision@example.org">mini-decision developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <depend>mini_decision_msgs</depend>
  <depend>rosidl_typesupport_cpp</depend>
  <depend>rosidl_typesupport_introspection_cpp</depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
