<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>roller_twin</name>
  <version>0.1.0</version>
  <description>Digital twin of a vibratory roller compactor (van Susante and Mooney 2008 lumped
    drum/frame/soil models): simulator, continuous soil stiffness estimator, excitation controller,
    rosbag2 MCAP recording and replay.</description>
  <maintainer email="roller-twin@example.org">roller_twin developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>roller_twin_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- mcap, zstandard, lz4, foxglove-sdk, dask[distributed] and pyarrow have no rosdep keys (rosdistro
       rosdep/python.yaml): pip install -r requirements/pip-only.txt
       (pinned; it also pins numba and rosbags to the tested versions) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
