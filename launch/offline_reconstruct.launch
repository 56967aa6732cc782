<!-- Offline reconstruction by replay: a bag recorded with rotate_scan.launch record:=BAG played
     back in simulated time through the same nodes (line_extractor, triangulator, accumulator, as
     nodelets in one manager), with the calibration and accumulator settings recorded in the bag
     unless a calibration is given. Writes the cloud and stops.
       roslaunch scanner offline_reconstruct.launch bag:=BAG output:=FILE.ply [calibration:=FILE]
     The same cloud, faster, in one process: rosrun scanner reconstruct_bag BAG -o FILE.ply -->
<launch>
  <arg name="bag" doc="the bag to replay"/>
  <arg name="output" doc="the cloud file (binary PLY; the PCD is written beside it)"/>
  <arg name="calibration" default="" doc="a calibration YAML; empty: the one recorded in the bag"/>
  <arg name="coded_config" default=""
       doc="a coded projector's decoder options (config/coded_decoder_sim.yaml for the
            simulator's); empty: the defaults"/>
  <arg name="rate" default="1" doc="playback speed; 1 replays in the scan's own time"/>
  <arg name="exit_when_done" default="true" doc="stop everything once the cloud is saved"/>

  <param name="/use_sim_time" value="true"/>
  <node pkg="nodelet" type="nodelet" name="scanner_manager" args="manager" output="screen"
        required="true">
    <param name="num_worker_threads" value="4"/>
  </node>
  <include file="$(find scanner)/launch/line_extractor.launch">
    <arg name="manager" value="scanner_manager"/>
    <arg name="calibration" value="$(eval 'bag:' + bag if calibration == '' else calibration)"/>
    <arg name="coded_config" value="$(arg coded_config)"/>
  </include>
  <node pkg="nodelet" type="nodelet" name="triangulator" output="screen"
        args="load scanner/TriangulatorNodelet scanner_manager" required="true">
    <param name="calibration" value="$(eval 'bag:' + bag if calibration == '' else calibration)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="accumulator" output="screen"
        args="load scanner/AccumulatorNodelet scanner_manager" required="true">
    <param name="calibration" value="$(eval 'bag:' + bag if calibration == '' else calibration)"/>
    <param name="scan_settings" value="bag:$(arg bag)"/>
    <param name="output" value="$(arg output)"/>
    <param name="shutdown_when_done" value="$(arg exit_when_done)"/>
    <param name="idle_timeout_s" value="10"/>
  </node>
  <!-- The recorded /calibration and /scan_settings are not replayed: the accumulator publishes
       its own. A short delay lets the nodelets subscribe before the first frame. -->
  <node pkg="rosbag" type="play" name="player" output="screen"
        args="--clock --quiet --delay=3 --rate=$(arg rate) $(arg bag)
              --topics /camera/image_raw /camera/camera_info /trigger_events /joint_states
              /laser_state"/>
</launch>
