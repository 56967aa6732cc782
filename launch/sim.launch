<!-- The scanner simulator alone, in simulated time: camera frames, camera_info, the encoder's
     joint states, laser states, trigger events and ground truth, in place of the hardware. -->
<launch>
  <arg name="scene" default="$(find scanner)/config/scenes/tank_clear.yaml"
       doc="scene YAML (docs/design.md schema, scanner_base metres)"/>
  <arg name="rig" default="$(find scanner)/config/sim_rig.yaml" doc="rig YAML"/>
  <arg name="revolutions" default="1" doc="joint revolutions, then it stops; 0 turns for ever"/>
  <arg name="speed_deg_s" default="10" doc="joint speed"/>
  <arg name="frame_rate_hz" default="20" doc="camera frame rate in simulated time"/>
  <arg name="encoding" default="bgr8" doc="bgr8, mono8, bayer_rggb8, bgr16, mono16, bayer_rggb16"/>
  <arg name="trigger_mode" default="internal"
       doc="internal, external (renders the trigger_events it is sent), or firmware (the
            microcontroller's firmware inside; run scanner_devices.launch device:=sim with it)"/>
  <arg name="truth_dir" default="" doc="folder for the true calibration and per-frame truth"/>
  <arg name="frames_dir" default="" doc="folder for every frame as PNG"/>
  <arg name="noise" default="true" doc="sensor noise"/>
  <arg name="exit_when_done" default="false" doc="stop everything when the revolutions are done"/>
  <arg name="lasers" default="true" doc="fire the lasers (false: plain images, for calibration)"/>

  <param name="/use_sim_time" value="true"/>
  <node pkg="scanner" type="scanner_sim" name="scanner_sim" output="screen" clear_params="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="rig" value="$(arg rig)"/>
    <param name="revolutions" value="$(arg revolutions)"/>
    <param name="speed_deg_s" value="$(arg speed_deg_s)"/>
    <param name="frame_rate_hz" value="$(arg frame_rate_hz)"/>
    <param name="encoding" value="$(arg encoding)"/>
    <param name="trigger_mode" value="$(arg trigger_mode)"/>
    <param name="truth_dir" value="$(arg truth_dir)"/>
    <param name="frames_dir" value="$(arg frames_dir)"/>
    <param name="noise" value="$(arg noise)"/>
    <param name="shutdown_when_done" value="$(arg exit_when_done)"/>
    <param name="lasers" value="$(arg lasers)"/>
  </node>
</launch>
