<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cpf_tools</name>
  <version>0.1.0</version>
  <description>Tools around a CPF run: recorder, live monitor, bag metrics and figures, and the single-process closed loop (no ROS).</description>
  <maintainer email="cpf-maintainers@example.com">CPF maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>cpf_msgs</exec_depend>
  <exec_depend>cpf_core</exec_depend>
  <exec_depend>cpf_sim</exec_depend>
  <exec_depend>cpf_agent</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
