<!-- Live camera calibration: the calibration_collector watches the camera, keeps a view whenever
     it adds coverage (position, size, tilt of the target in the image), shows the detections and
     the coverage bars on calibration_collector/debug_image, and writes output_dir/camera.yaml
     (camera_info YAML) with a report on `rosservice call /calibration_collector/calibrate` and
     again when stopped. With sim:=true (the default) the simulator turns the camera past six
     AprilGrids round it (config/scenes/calib_room.yaml), lasers off. -->
<launch>
  <arg name="sim" default="true" doc="the simulator in place of the camera"/>
  <arg name="target" default="$(find scanner)/config/targets/sim_aprilgrid.yaml"
       doc="target YAML (Kalibr checkerboard or aprilgrid, or ours)"/>
  <arg name="output_dir" default="$(env HOME)/.ros/scanner/calibration"
       doc="kept images, camera.yaml and report.txt"/>
  <arg name="scene" default="$(find scanner)/config/scenes/calib_room.yaml" doc="sim scene"/>
  <arg name="rig" default="$(find scanner)/config/sim_rig.yaml" doc="sim rig"/>
  <arg name="revolutions" default="1" doc="sim: joint revolutions"/>
  <arg name="speed_deg_s" default="10" doc="sim: joint speed"/>
  <arg name="frame_rate_hz" default="5" doc="sim: frames per second (simulated time)"/>
  <arg name="auto_capture" default="true" doc="keep views that add coverage without being asked"/>
  <arg name="min_distance" default="0.2" doc="how different a view must be to add coverage"/>
  <arg name="radial_coefficients" default="2" doc="2 (k1 k2) or 3 (and k3)"/>
  <arg name="exit_when_done" default="false" doc="sim: stop after the revolutions (and solve)"/>
  <arg name="rviz" default="$(eval optenv('DISPLAY', '') != '')" doc="show the debug image"/>

  <include if="$(arg sim)" file="$(find scanner)/launch/sim.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="rig" value="$(arg rig)"/>
    <arg name="revolutions" value="$(arg revolutions)"/>
    <arg name="speed_deg_s" value="$(arg speed_deg_s)"/>
    <arg name="frame_rate_hz" value="$(arg frame_rate_hz)"/>
    <arg name="lasers" value="false"/>
    <arg name="exit_when_done" value="$(arg exit_when_done)"/>
  </include>

  <node pkg="scanner" type="calibration_collector" name="calibration_collector" output="screen">
    <param name="target" value="$(arg target)"/>
    <param name="output_dir" value="$(arg output_dir)"/>
    <param name="auto_capture" value="$(arg auto_capture)"/>
    <param name="min_distance" value="$(arg min_distance)"/>
    <param name="radial_coefficients" value="$(arg radial_coefficients)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find scanner)/rviz/calibrate_camera.rviz"/>
</launch>
