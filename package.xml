<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grf_modal</name>
  <version>0.1.0</version>
  <description>Modal decomposition of running vertical ground reaction forces (Zanetti 2021), streamed through ROS 2: dataset player, stance segmenter, modal decomposer, LPM simulator, MCAP recorder and bag player.</description>
  <maintainer email="grf-modal@example.org">grf_modal developers</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <!-- rosdep installs these two with pip (rosdistro's rosdep/python.yaml); mcap-ros2-support
       brings mcap, which the recorder writes with -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- Not in rosdep's database, so not declared here: on a ROS install, pip-install them
       (README, "On a ROS install"): c3d (C3D files), pyarrow and dask[distributed]
       (grf-modal batch's Parquet and clusters), foxglove-sdk (the foxglove node),
       threadpoolctl (the runner model's BLAS threads). Only the code that needs them imports
       them. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-flake8</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
