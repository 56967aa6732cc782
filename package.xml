<?xml version="1.0"?>
<package format="2">
  <name>scanner</name>
  <version>0.1.0</version>
  <description>
    Underwater structured-light laser scanner on a rotating joint: camera trigger sync, laser
    firing, Steger line extraction, plane triangulation, encoder-driven 360-degree accumulation,
    Ceres calibration, and a physically based simulator of the scanner under water.
  </description>
  <maintainer email="scanner@example.org">scanner developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>image_transport</depend>
  <depend>cv_bridge</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>libopencv-dev</depend>
  <depend>embree</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>geometry_msgs</depend>
  <depend>rosbag</depend>
  <depend>std_srvs</depend>
  <depend>diagnostic_updater</depend>
  <depend>nav_msgs</depend>
  <depend>libceres-dev</depend>
  <depend>libapriltag-dev</depend>
  <depend>libpcl-all-dev</depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>topic_tools</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>roslaunch</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
