<!-- Offline reconstruction by replay: a bag recorded with rotate_scan.launch record:=BAG played
     back in simulated time through the same nodes (line_extractor, triangulator, accumulator, as
     nodelets in one manager), each starting from the settings the scan recorded (and the
     calibration it recorded, unless one is given), with any given here over them: every node
     logs its settings and what differs from the recording. Writes the cloud and stops.
       roslaunch scanner offline_reconstruct.launch bag:=BAG output:=FILE.ply [calibration:=FILE]
                 [line_extractor:="{min_signal: 10}"] [triangulator:="{max_range_m: 4}"]
                 [accumulator:="{voxel_m: 0.002}"]
     A mobile scan's bag (mobile_scan.launch record:=BAG) is placed as it was: in the world frame
     its settings recorded, from its navigation (/nav/odometry, put into tf by the accumulator:
     the recorded /tf also holds what the accumulator publishes) and the mount it recorded
     (mount:=FILE instead); the trajectory is saved beside the cloud.
     The same cloud, faster, in one process: rosrun scanner reconstruct_bag BAG -o FILE.ply -->
<launch>
  <arg name="bag" doc="the bag to replay"/>
  <arg name="output" doc="the cloud file (.ply, .las or .pcd by its extension; the PCD is
       written beside it)"/>
  <arg name="calibration" default="" doc="a calibration YAML; empty: the one recorded in the bag"/>
  <arg name="coded_config" default=""
       doc="a coded projector's decoder options over the recorded ones
            (config/coded_decoder_sim.yaml for the simulator's); empty: as recorded"/>
  <arg name="line_extractor" default="{}"
       doc="settings over the line extractor's recorded ones, a YAML map of its parameters"/>
  <arg name="triangulator" default="{}" doc="likewise for the triangulator"/>
  <arg name="accumulator" default="{}" doc="likewise for the accumulator"/>
  <arg name="mount" default=""
       doc="a mobile scan's mount file (vehicle -> scanner_base); empty: the one the bag recorded"/>
  <arg name="rate" default="1" doc="playback speed; 1 replays in the scan's own time"/>
  <arg name="exit_when_done" default="true" doc="stop everything once the cloud is saved"/>
  <arg name="image_queue_size" default="50"
       doc="images the line extractor holds while it falls behind the replay (5 s at 10 frames a
            second, 2.3 MB each at 1920x1200 mono); more are lost, and counted at the end"/>

  <arg name="recorded" value="bag:$(arg bag)"/>
  <arg name="calibration_source" value="$(eval recorded if calibration == '' else calibration)"/>
  <param name="/use_sim_time" value="true"/>
  <!-- As in rotate_scan.launch: every node clears its private parameters first, none is
       required, and every node stops on its own at the scan's end. -->
  <node pkg="nodelet" type="nodelet" name="scanner_manager" args="manager" output="screen"
        clear_params="true">
    <param name="num_worker_threads" value="4"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="line_extractor" output="screen" clear_params="true"
        args="load scanner/LineExtractorNodelet scanner_manager">
    <param name="calibration" value="$(arg calibration_source)"/>
    <param name="settings" value="$(arg recorded)"/>
    <param if="$(eval coded_config != '')" name="coded_config" value="$(arg coded_config)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <!-- A live scan keeps up with the camera by dropping the oldest images (4 queued); a replay
         should see every frame the bag holds, so it queues more. -->
    <param name="image_queue_size" value="$(arg image_queue_size)"/>
    <rosparam subst_value="true">$(arg line_extractor)</rosparam>
  </node>
  <node pkg="nodelet" type="nodelet" name="triangulator" output="screen" clear_params="true"
        args="load scanner/TriangulatorNodelet scanner_manager">
    <param name="calibration" value="$(arg calibration_source)"/>
    <param name="settings" value="$(arg recorded)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <rosparam subst_value="true">$(arg triangulator)</rosparam>
  </node>
  <node pkg="nodelet" type="nodelet" name="accumulator" output="screen" clear_params="true"
        args="load scanner/AccumulatorNodelet scanner_manager">
    <param name="calibration" value="$(arg calibration_source)"/>
    <param name="settings" value="$(arg recorded)"/>
    <param name="output" value="$(arg output)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <!-- Once the bag has played to its end, the clock has no source: 3 s of the wall clock
         without a frame end the scan. -->
    <param name="idle_timeout_s" value="3"/>
    <param name="odometry_tf" value="true"/>
    <param if="$(eval mount != '')" name="mount" value="$(arg mount)"/>
    <rosparam subst_value="true">$(arg accumulator)</rosparam>
  </node>
  <!-- The recorded /calibration, settings and end are not replayed: the nodes publish their own.
       A short delay lets the nodelets subscribe before the first frame. -->
  <node pkg="rosbag" type="play" name="player" output="screen" clear_params="true"
        args="--clock --quiet --delay=3 --rate=$(arg rate) $(arg bag)
              --topics /camera/image_raw /camera/camera_info /trigger_events /joint_states
              /laser_state /nav/odometry"/>
</launch>
