<!-- Mobile mapping: the scanner on a moving vehicle (a towing carriage, an ROV, an AUV), its cross
     of lines swept over the scene by the vehicle's motion, each frame placed where the navigation
     says the vehicle was at the middle of its exposure (docs/design.md, "Mobile mapping").

       roslaunch scanner mobile_scan.launch [scene:=FILE] [trajectory:=FILE] [navigation:=FILE]
                 [calibration:=FILE] [mount:=FILE] [output:=FILE.ply] [rviz:=auto] [record:=BAG]

     In the simulator (the default) scanner_sim carries the scanner's base along the trajectory
     file, renders each frame from where it truly is, and publishes the navigation's estimate of
     the vehicle's pose with the errors of the navigation file on nav/odometry and tf odom ->
     vehicle (the truth on nav/truth). The chain: scanner_sim -> line_extractor -> triangulator
     -> accumulator, as nodelets in one manager. The accumulator places each frame with tf
     odom <- scanner_base at its moment (odom -> vehicle from the navigation, vehicle ->
     scanner_base from the mount file, scanner_base -> scanner_rotor from the encoder), waiting
     for navigation that is late, and counting the frames it cannot place. rviz shows the
     growing cloud and the path. When the trajectory ends, the cloud is saved (each point with its
     time and laser id), with the trajectory beside it (NAME.trajectory.csv) and the frames file,
     and everything stops. Ctrl-C saves what the scan has.

     On the vehicle (sim:=false) the microcontroller drives the camera's trigger, the lasers and
     the joint on its serial ports (scanner_devices.launch: the joint held at joint_deg, or swung
     over sweep_deg), a camera driver publishes camera/image_raw, and the vehicle's navigation
     (nav_msgs/Odometry, world_frame -> vehicle_frame) comes on navigation_topic. The scan ends
     with Ctrl-C, or idle_timeout_s after the last frame, saving what it has. -->
<launch>
  <arg name="sim" default="true" doc="true: scanner_sim stands in for the camera, the joint and
       the navigation; false: the microcontroller on its serial ports, a camera driver publishing
       camera/image_raw and the vehicle's navigation on navigation_topic"/>
  <arg name="trigger_port" default="/dev/ttyACM0" doc="hardware: the trigger channel's port"/>
  <arg name="laser_port" default="/dev/ttyACM1" doc="hardware: the laser channel's port"/>
  <arg name="joint_port" default="/dev/ttyACM2" doc="hardware: the joint channel's port"/>
  <arg name="exposure_us" default="400" doc="hardware: exposure (the trigger pulse's width), us"/>
  <arg name="navigation_topic" default="nav/odometry"
       doc="hardware: the vehicle's navigation (nav_msgs/Odometry, world_frame -> vehicle_frame),
            relayed onto nav/odometry, which the accumulator reads and a bag records"/>
  <arg name="world_frame" default="odom" doc="the navigation's world frame"/>
  <arg name="vehicle_frame" default="vehicle" doc="the navigation's vehicle frame (child_frame_id)"/>
  <arg name="scene" default="$(find scanner)/config/scenes/towing_tank.yaml"
       doc="sim: scene YAML, in the vehicle's world frame (odom)"/>
  <arg name="trajectory" default="$(find scanner)/config/trajectories/towing_tank_linear.yaml"
       doc="sim: the vehicle's path (sim/trajectory.h); the scan lasts as long as it"/>
  <arg name="navigation" default="$(find scanner)/config/navigation/dvl_ins_issue17.yaml"
       doc="sim: the navigation's errors (sim/navigation_model.h); empty: none"/>
  <arg name="rig" default="$(find scanner)/config/sim_rig.yaml" doc="sim: rig YAML"/>
  <arg name="calibration"
       default="$(eval find('scanner') + '/config/calibration_sim_truth.yaml' if sim else '')"
       doc="the calibration the pipeline uses; in the simulator its true one by default, on the
            vehicle required (the scanner's own)"/>
  <arg name="mount" default="$(find scanner)/config/mounts/towing_carriage.yaml"
       doc="the scanner on the vehicle as the pipeline is told (vehicle -> scanner_base)"/>
  <arg name="output" default="$(env HOME)/.ros/scanner/mobile_scan.ply"
       doc="the cloud file (.ply, .las or .pcd by its extension; the PCD, frames and trajectory
            files beside it)"/>
  <arg name="joint_deg" default="90"
       doc="the joint's angle: 90 looks to the vehicle's left (+y), 0 ahead"/>
  <arg name="sweep_deg" default="0"
       doc="> 0: the joint swings back and forth over this many degrees from joint_deg"/>
  <arg name="sweep_speed_deg_s" default="10" doc="the joint's speed when it sweeps"/>
  <arg name="frame_rate_hz" default="20" doc="camera frame rate"/>
  <arg name="noise" default="true" doc="sim: sensor noise"/>
  <arg name="seed" default="1" doc="sim: the sensor noise's seed"/>
  <arg name="truth_dir" default=""
       doc="sim: a folder for the truth (calibration, every frame's true pose, the vehicle's true
            path, the true mount); empty: none"/>
  <arg name="rviz" default="$(eval optenv('DISPLAY', '') != '')"
       doc="rviz with rviz/mobile_scan.rviz; default: when a display is available"/>
  <arg name="record" default=""
       doc="record the raw topics and the navigation into this bag; empty: no bag"/>
  <arg name="exit_when_done" default="true" doc="every node stops once the cloud is saved"/>
  <arg name="idle_timeout_s" default="30"
       doc="the scan ends after this long without a frame (simulated seconds)"/>
  <arg name="min_signal" default="25.0" doc="line extractor: least laser signal"/>
  <arg name="max_wait_s" default="2.0"
       doc="wall seconds a frame waits for the encoder and the navigation after it"/>

  <param name="/use_sim_time" value="$(arg sim)"/>

  <node pkg="nodelet" type="nodelet" name="scanner_manager" args="manager" output="screen"
        clear_params="true">
    <param name="num_worker_threads" value="4"/>
  </node>

  <node if="$(arg sim)" pkg="nodelet" type="nodelet" name="scanner_sim" output="screen"
        args="load scanner/SimNodelet scanner_manager" clear_params="true">
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="rig" value="$(arg rig)"/>
    <param name="trajectory" value="$(arg trajectory)"/>
    <param name="navigation" value="$(arg navigation)"/>
    <param name="trigger_mode" value="internal"/>
    <param name="revolutions" value="0"/>
    <param name="start_angle_deg" value="$(arg joint_deg)"/>
    <param name="sweep_deg" value="$(arg sweep_deg)"/>
    <param name="speed_deg_s" value="$(eval sweep_speed_deg_s if float(sweep_deg) > 0 else 0)"/>
    <param name="frame_rate_hz" value="$(arg frame_rate_hz)"/>
    <param name="noise" value="$(arg noise)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="truth_dir" value="$(arg truth_dir)"/>
    <rosparam param="wait_for_stages">[line_extractor, triangulator, accumulator]</rosparam>
  </node>

  <include unless="$(arg sim)" file="$(find scanner)/launch/scanner_devices.launch">
    <arg name="device" value="serial"/>
    <arg name="trigger_port" value="$(arg trigger_port)"/>
    <arg name="laser_port" value="$(arg laser_port)"/>
    <arg name="joint_port" value="$(arg joint_port)"/>
    <arg name="calibration" value="$(arg calibration)"/>
    <arg name="rate_hz" value="$(arg frame_rate_hz)"/>
    <arg name="exposure_us" value="$(arg exposure_us)"/>
    <arg name="hold_deg" value="$(arg joint_deg)"/>
    <arg name="swing_deg" value="$(arg sweep_deg)"/>
    <arg name="swing_speed_deg_s" value="$(arg sweep_speed_deg_s)"/>
    <arg name="exit_when_done" value="$(arg exit_when_done)"/>
    <arg name="wait_for_stages" value="[line_extractor, triangulator, accumulator]"/>
  </include>

  <!-- The vehicle's navigation onto nav/odometry: the accumulator reads it there and a bag
       records it there, as reconstruct_bag expects. -->
  <node if="$(eval not sim and navigation_topic.lstrip('/') != 'nav/odometry')" pkg="topic_tools"
        type="relay" name="navigation_relay" args="$(arg navigation_topic) nav/odometry"
        clear_params="true"/>

  <include file="$(find scanner)/launch/line_extractor.launch">
    <arg name="manager" value="scanner_manager"/>
    <arg name="min_signal" value="$(arg min_signal)"/>
    <arg name="calibration" value="$(arg calibration)"/>
    <arg name="exit_when_done" value="$(arg exit_when_done)"/>
  </include>

  <node pkg="nodelet" type="nodelet" name="triangulator" output="screen"
        args="load scanner/TriangulatorNodelet scanner_manager" clear_params="true">
    <param name="calibration" value="$(arg calibration)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="accumulator" output="screen"
        args="load scanner/AccumulatorNodelet scanner_manager" clear_params="true">
    <param name="calibration" value="$(arg calibration)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="vehicle_frame" value="$(arg vehicle_frame)"/>
    <!-- The vehicle's poses from its odometry, put into the accumulator's own tf buffer. -->
    <param name="odometry_tf" value="$(eval not sim)"/>
    <param name="mount" value="$(arg mount)"/>
    <param name="revolutions" value="0"/>
    <param name="standstill_deg" value="0"/>
    <param name="output" value="$(arg output)"/>
    <param name="encoder_latency_s" value="$(eval 0.002 if sim else 0.0)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="idle_timeout_s" value="$(arg idle_timeout_s)"/>
    <param name="max_wait_s" value="$(arg max_wait_s)"/>
  </node>

  <node if="$(eval record != '')" pkg="scanner" type="scan_recorder" name="recorder"
        output="screen" clear_params="true">
    <param name="output" value="$(arg record)"/>
    <!-- The bag is closed at the scan's end, whether or not the rest stays up: what comes after
         is not the scan. -->
    <param name="exit_when_done" value="true"/>
    <rosparam param="topics">[/camera/image_raw, /camera/camera_info, /trigger_events,
      /joint_states, /laser_state, /nav/odometry, /nav/truth, /tf, /tf_static, /calibration,
      /line_extractor_settings, /triangulator_settings, /scan_settings, /scan_end,
      /diagnostics]</rosparam>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" clear_params="true"
        args="-d $(find scanner)/rviz/mobile_scan.rviz"/>
</launch>
