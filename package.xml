<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grf_modal</name>
  <version>0.1.0</version>
  <description>Modal decomposition of running vertical ground reaction forces (Zanetti 2021), streamed through ROS 2: dataset player, stance segmenter, modal decomposer, LPM simulator, MCAP recorder and bag player.</description>
  <maintainer email="grf-modal@example.org">grf_modal developers</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- grf-modal batch: Parquet output and Dask clusters (from PyPI on a pip install) -->
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <!-- the foxglove node: foxglove-sdk (PyPI) -->
  <exec_depend>foxglove_sdk</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
