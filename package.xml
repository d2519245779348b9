<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>thickwrap_ros</name>
  <version>0.1.0</version>
  <description>Continuous thick-muscle wrapping (planar) for ROS 2: length, length rate, moment arm and contour of a thick, stretching muscle over a convex bone surface.</description>
  <maintainer email="dev@thickwrap.org">ThickWrap developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key below resolves with rosdep on Jazzy (ROS packages, or rosdep/python.yaml).
       rerun-sdk (the .rrd writer), pyarrow, mcap, zstandard and lz4 have no rosdep key: they
       are installed with pip (README, "Dependencies"). test/test_packaging.py checks each import against this list. -->

  <!-- ROS 2 -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>thickwrap_msgs</exec_depend>
  <!-- launch/thickwrap.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- the solver -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- compiled inner kernels; without numba the scipy reference path runs -->
  <exec_depend>python3-numba</exec_depend>
  <!-- the figures of the chapter4, sweep and process commands -->
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- process: reading rosbag2 recordings, the progress bar (pyarrow and mcap: pip only) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>rosgraph_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
