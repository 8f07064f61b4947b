<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>anglenav_ros</name>
  <version>0.1.0</version>
  <description>
    Angle-based homing for a mobile robot with a panoramic camera, after Bekris, Argyros and
    Kavraki, "Angle-Based Methods for Mobile Robot Navigation: Reaching the Entire Plane":
    a colour-blob tracker node that turns panoramic images into landmark bearings, a homing
    node that runs the basic law, the complementary law and their hybrid automaton on those
    bearings and drives a B21R-style base, a durable goal-snapshot service, a simulated robot
    and camera, and MCAP bag tooling for replay tests.
  </description>
  <maintainer email="maintainers@anglenav-ros.dev">anglenav_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- mcap, mcap-ros2-support and rosbags have no rosdep keys: install them with
       pip as README.md says (pip install -r .ci/requirements-ros.txt). -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
