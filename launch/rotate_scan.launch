<!-- The scanner's main job: one command, a calibrated 360-degree cloud, live in rviz and in a file.

       roslaunch scanner rotate_scan.launch [sim:=true] [projector:=cross_line|coded]
                 [scene:=FILE] [calibration:=FILE] [output:=FILE.{ply,las,pcd}] [revolutions:=1]
                 [speed_deg_s:=20] [rviz:=auto]

     projector:=coded is the single-shot coded projector: every sheet fires in every frame and
     the line extractor tells the sheets apart by their colours (the calibration says the
     projector is coded). Rendering its 54 sheets takes the simulator about 6 s a frame.

     The microcontroller's nodes (launch/scanner_devices.launch) trigger the camera, fire the
     lasers on their schedule and turn the joint: trigger_sync publishes each exposure's time and
     laser, joint_driver the encoder. In the simulator they drive the same firmware inside
     scanner_sim. The image chain runs as nodelets in one manager, so camera frames are never
     copied between processes: (scanner_sim, or the camera driver) -> line_extractor ->
     triangulator -> accumulator. The accumulator places each frame with the encoder angle at its exposure and saves
     the cloud (in the format output's extension names, PCD beside it) when the revolutions are done, then everything stops
     and a summary is printed. Ctrl-C saves what the scan has so far. -->
<launch>
  <arg name="sim" default="true"
       doc="true: scanner_sim stands in for the camera and the microcontroller; false: the
            microcontroller on its serial ports, and a camera driver publishing camera/image_raw"/>
  <arg name="trigger_port" default="/dev/ttyACM0" doc="hardware: the trigger channel's port"/>
  <arg name="laser_port" default="/dev/ttyACM1" doc="hardware: the laser channel's port"/>
  <arg name="joint_port" default="/dev/ttyACM2" doc="hardware: the joint channel's port"/>
  <arg name="projector" default="cross_line"
       doc="cross_line (two green lasers in turn) or coded (54 coloured sheets in one shot); picks
            the simulated rig, the calibration, the wiring, the schedule and the extraction"/>
  <arg name="coded" value="$(eval projector == 'coded')"/>
  <arg name="schedule" default="$(eval 'all' if coded else 'alternate')"
       doc="laser schedule: alternate, alternate_ambient (with a frame of ambient light), all"/>
  <arg name="laser_outputs"
       default="$(eval '[red, yellow, green, cyan, blue, magenta]' if coded else '[0, 1]')"
       doc="what each laser output drives: a laser id, or every sheet of a colour"/>
  <arg name="power_percent"
       default="$(eval '[100, 100, 100, 100, 100, 100]' if coded else '[100, 100]')"
       doc="PWM power per output"/>
  <arg name="exposure_us" default="400" doc="exposure (the trigger pulse's width), us"/>
  <arg name="scene" default="$(find scanner)/config/scenes/tank_clear.yaml" doc="sim: scene YAML"/>
  <arg name="base_pose" default=""
       doc="sim: the scanner's base in the scene, a mount file or its YAML text
            ({translation_m: [x, y, z], rpy_deg: [r, p, y]}); empty: the scene's origin"/>
  <arg name="rig"
       default="$(eval find('scanner') + ('/config/sim_rig_coded.yaml' if coded else '/config/sim_rig.yaml'))"
       doc="sim: rig YAML"/>
  <arg name="calibration"
       default="$(eval find('scanner') + ('/config/calibration_sim_truth_coded.yaml' if coded else '/config/calibration_sim_truth.yaml'))"
       doc="the calibration the pipeline uses; the default is the simulator's true one"/>
  <arg name="coded_config"
       default="$(eval find('scanner') + '/config/coded_decoder_sim.yaml' if coded else '')"
       doc="coded projector: the line extractor's decoder parameters (decoder, hues_deg, ...)"/>
  <arg name="output" default="$(env HOME)/.ros/scanner/scan.ply"
       doc="the cloud file, in the format its extension names: .ply (binary PLY), .las (LAS 1.4)
            or .pcd; a PCD is written beside a PLY or LAS; empty: not saved"/>
  <arg name="revolutions" default="1" doc="joint revolutions, then the scan is saved; 0: until Ctrl-C"/>
  <arg name="speed_deg_s" default="20" doc="joint speed, deg/s"/>
  <arg name="frame_rate_hz" default="20" doc="camera frame rate (the trigger's)"/>
  <arg name="noise" default="true" doc="sim: sensor noise"/>
  <arg name="encoding" default="bgr8"
       doc="sim: the camera's pixel format (bgr8, bayer_rggb8 as the Blackfly sends it raw, ...)"/>
  <arg name="rviz" default="$(eval optenv('DISPLAY', '') != '')"
       doc="rviz with rviz/rotate_scan.rviz; default: when a display is available"/>
  <arg name="voxel_m" default="0" doc="voxel down-sampling of the cloud as it grows, m; 0: off"/>
  <arg name="standstill_deg" default="0.1"
       doc="the joint stands still when it moved at most this far in 0.25 s: then a laser's
            points within this of its last kept ones repeat that view and are left out (the
            frames before and after the sweep); 0: keep every frame"/>
  <arg name="outlier_mean_k" default="0"
       doc="statistical outlier removal on save: neighbours per point; 0: off"/>
  <arg name="encoder_smoothing_s" default="0.04"
       doc="window of the straight-line fit to encoder samples around each exposure, s; 0:
            linear interpolation between the two samples around it"/>
  <arg name="encoder_latency_s" default="$(eval 0.002 if sim else 0.0)"
       doc="how long before its stamp the encoder measured (the simulated encoder: 2 ms)"/>
  <arg name="exit_when_done" default="true"
       doc="every node stops on its own once the cloud is saved (or the scan ends early)"/>
  <arg name="idle_timeout_s" default="20"
       doc="the scan ends incomplete after this long without a frame: seconds of simulated time
            in the simulator, which waits while the simulator is rendering a slow frame"/>
  <arg name="sim_min_frame_wall_s" default="0"
       doc="sim: each frame takes at least this long on the wall clock, as on a loaded machine"/>
  <arg name="record" default=""
       doc="record the raw topics (images, camera_info, trigger events, joint and laser states, the
            calibration and settings in use) into this bag; empty: no bag"/>
  <arg name="record_compression" default="lz4"
       doc="lz4 (a default revolution in about 1 GB; reconstruct_bag about 6.5 times faster
            than real time), none (2.5 GB; then reading the disk limits it), or bz2 (smallest
            and slowest; reconstruct_bag does not read it, offline_reconstruct.launch does)"/>
  <arg name="min_signal" default="$(eval 6.0 if coded else 25.0)"
       doc="line extractor: least laser signal, 8-bit grey levels (lower for murky water)"/>
  <arg name="high_pass_sigma_px" default="$(eval 5.0 if coded else 0.0)"
       doc="line extractor: background (backscatter) removal before the threshold, px; 0: off
            (the coded projector's extraction needs it)"/>

  <param name="/use_sim_time" value="$(arg sim)"/>

  <!-- Every node clears its private parameters first (clear_params): a master kept running keeps
       the last launch's, which would otherwise mix with these. None is required: at the scan's
       end every node stops on its own (exit_when_done, include/scanner/ros/scan_end.h), and a
       node that cannot start ends the scan, saying why. -->
  <node pkg="nodelet" type="nodelet" name="scanner_manager" args="manager" output="screen"
        clear_params="true">
    <param name="num_worker_threads" value="4"/>
  </node>

  <node if="$(arg sim)" pkg="nodelet" type="nodelet" name="scanner_sim" output="screen"
        args="load scanner/SimNodelet scanner_manager" clear_params="true">
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="rig" value="$(arg rig)"/>
    <param name="noise" value="$(arg noise)"/>
    <param name="encoding" value="$(arg encoding)"/>
    <param name="trigger_mode" value="firmware"/>
    <param name="min_frame_wall_s" value="$(arg sim_min_frame_wall_s)"/>
    <param name="base_pose" value="$(arg base_pose)"/>
  </node>

  <include file="$(find scanner)/launch/scanner_devices.launch">
    <arg name="device" value="$(eval 'sim' if sim else 'serial')"/>
    <arg name="trigger_port" value="$(arg trigger_port)"/>
    <arg name="laser_port" value="$(arg laser_port)"/>
    <arg name="joint_port" value="$(arg joint_port)"/>
    <arg name="calibration" value="$(arg calibration)"/>
    <arg name="schedule" value="$(arg schedule)"/>
    <arg name="laser_outputs" value="$(arg laser_outputs)"/>
    <arg name="power_percent" value="$(arg power_percent)"/>
    <arg name="rate_hz" value="$(arg frame_rate_hz)"/>
    <arg name="exposure_us" value="$(arg exposure_us)"/>
    <arg name="sweep_speed_deg_s" value="$(arg speed_deg_s)"/>
    <arg name="sweep_revolutions" value="$(arg revolutions)"/>
    <arg name="exit_when_done" value="$(arg exit_when_done)"/>
    <!-- The camera fires once the chain can take every frame, the first too. -->
    <arg name="wait_for_stages" value="[line_extractor, triangulator, accumulator]"/>
  </include>

  <include file="$(find scanner)/launch/line_extractor.launch">
    <arg name="manager" value="scanner_manager"/>
    <arg name="min_signal" value="$(arg min_signal)"/>
    <arg name="high_pass_sigma_px" value="$(arg high_pass_sigma_px)"/>
    <arg name="calibration" value="$(arg calibration)"/>
    <arg name="coded_config" value="$(arg coded_config)"/>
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
    <param name="revolutions" value="$(arg revolutions)"/>
    <param name="output" value="$(arg output)"/>
    <param name="voxel_m" value="$(arg voxel_m)"/>
    <param name="standstill_deg" value="$(arg standstill_deg)"/>
    <param name="outlier_mean_k" value="$(arg outlier_mean_k)"/>
    <param name="encoder_smoothing_s" value="$(arg encoder_smoothing_s)"/>
    <param name="encoder_latency_s" value="$(arg encoder_latency_s)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="idle_timeout_s" value="$(arg idle_timeout_s)"/>
  </node>

  <!-- Everything downstream can be redone from these (reconstruct_bag, offline_reconstruct.launch):
       the raw topics, and the settings, calibration and versions every stage published. -->
  <node if="$(eval record != '')" pkg="scanner" type="scan_recorder" name="recorder"
        output="screen" clear_params="true">
    <param name="output" value="$(arg record)"/>
    <param name="compression" value="$(arg record_compression)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <rosparam param="topics">[/camera/image_raw, /camera/camera_info, /trigger_events,
      /joint_states, /laser_state, /laser_settings, /calibration, /line_extractor_settings,
      /triangulator_settings, /scan_settings, /scan_end, /diagnostics]</rosparam>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" clear_params="true"
        args="-d $(find scanner)/rviz/rotate_scan.rviz"/>
</launch>
