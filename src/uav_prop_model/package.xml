<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_prop_model</name>
  <version>0.1.0</version>
  <description>Dynamic propulsion model of an electric UAV (Gong and Verstraete 2015) as a ROS-free Python
    core, plus the propulsion, EKF estimator and simulation nodes around it.</description>
  <maintainer email="maintainers@uav-prop.example.org">uav_prop maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>uav_prop_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- not in rosdistro's python.yaml at the time of writing: resolved by rosdep/uav_prop.yaml (see README), as are the two pip-only test keys below -->
  <exec_depend>python3-filterpy-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- the MAVLink bridge and log importers (pymavlink, pyulog), and the terminal dashboard (rich) -->
  <exec_depend>python3-pymavlink-pip</exec_depend>
  <!-- pyserial: pymavlink's serial connections (mavlink_bridge on a TELEM/SERIAL port) -->
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-pyulog-pip</exec_depend>
  <exec_depend>python3-rich-pip</exec_depend>
  <!-- uav_prop fleet: Parquet tables (pyarrow) and the Dask engine (dask, distributed) -->
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-dask-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <!-- the MCAP reader cross-check of bags/, and NASA ProgPy for the benchmark (make bench) only -->
  <test_depend>python3-mcap-pip</test_depend>
  <test_depend>python3-progpy-pip</test_depend>
  <!-- DuckDB: the tests query the fleet tables as an analyst would -->
  <test_depend>python3-duckdb-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
