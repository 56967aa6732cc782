<!-- Benchmark (prints; not a test): the pipeline as nodelets in one manager, fed 1920x1200 frames
     at a fixed wall-clock rate by scanner/BenchPlayerNodelet (pre-rendered by the simulator, with
     trigger events and a 200 Hz encoder). It prints the sustained rate, the frames lost and the
     latency from exposure to the accumulated cloud, then stops. The single-thread per-stage
     figures: rosrun scanner bench_pipeline.
       roslaunch scanner bench_pipeline.launch [rate_hz:=41] [duration_s:=30] [voxel_m:=0]
         [report_every_s:=0]
     A soak (scripts/soak.sh): duration_s:=1800 voxel_m:=0.002 report_every_s:=60, a line a
     minute; the voxels keep the replayed revolutions' points from piling up. -->
<launch>
  <arg name="rate_hz" default="41" doc="frames per second to play (the camera's maximum: 41)"/>
  <arg name="duration_s" default="30" doc="how long to play"/>
  <arg name="frames" default="72" doc="distinct frames pre-rendered round a revolution"/>
  <arg name="voxel_m" default="0" doc="the accumulator's voxel filter, m; 0: every point kept"/>
  <arg name="report_every_s" default="0"
       doc="a line of lost frames, latency and memory every so many seconds; 0: at the end"/>
  <arg name="scene" default="$(find scanner)/config/scenes/tank_clear.yaml"/>
  <arg name="rig" default="$(find scanner)/config/sim_rig.yaml"/>
  <arg name="calibration" default="$(find scanner)/config/calibration_sim_truth.yaml"/>

  <param name="/use_sim_time" value="false"/>
  <node pkg="nodelet" type="nodelet" name="bench_manager" args="manager" output="screen"
        required="true">
    <param name="num_worker_threads" value="4"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="bench_player" output="screen"
        args="load scanner/BenchPlayerNodelet bench_manager">
    <param name="scene" value="$(arg scene)"/>
    <param name="rig" value="$(arg rig)"/>
    <param name="frames" value="$(arg frames)"/>
    <param name="rate_hz" value="$(arg rate_hz)"/>
    <param name="duration_s" value="$(arg duration_s)"/>
    <param name="report_every_s" value="$(arg report_every_s)"/>
  </node>
  <include file="$(find scanner)/launch/line_extractor.launch">
    <arg name="manager" value="bench_manager"/>
  </include>
  <node pkg="nodelet" type="nodelet" name="triangulator" output="screen"
        args="load scanner/TriangulatorNodelet bench_manager">
    <param name="calibration" value="$(arg calibration)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="accumulator" output="screen"
        args="load scanner/AccumulatorNodelet bench_manager">
    <param name="calibration" value="$(arg calibration)"/>
    <param name="revolutions" value="0"/>
    <param name="voxel_m" value="$(arg voxel_m)"/>
    <param name="output" value=""/>
    <param name="encoder_smoothing_s" value="0.04"/>
  </node>
</launch>
