<!-- Laser line extraction: camera frames in, one scanner/LaserLine per frame on laser_lines, with
     the laser id and exposure stamp of the matching event on trigger_events; the frame with the
     detections drawn on line_extractor/debug_image (computed only while someone subscribes).
     A setting left empty is not set: the extractor's own default, or with settings:=bag:FILE
     the one that bag recorded. The thresholds and sigma can be changed while it runs:
       rosrun rqt_reconfigure rqt_reconfigure -->
<launch>
  <arg name="manager" default="" doc="nodelet manager to load into (shares the camera's frames
       without a copy); empty: run as a plain node"/>
  <arg name="image" default="camera/image_raw" doc="the camera's image topic"/>
  <arg name="color" default="" doc="laser colour: green (the default), red, blue or white"/>
  <arg name="min_signal" default=""
       doc="least laser signal, 8-bit grey levels (the default: 25, the coded projector's 6)"/>
  <arg name="high_pass_sigma_px" default=""
       doc="sigma of the background removal before the threshold, px; 0: off (the default: 0,
            the coded projector's 5)"/>
  <arg name="sigma_px" default=""
       doc="Steger's Gaussian scale, px: about max(1, the line profile's sigma) (1.5)"/>
  <arg name="min_strength" default="" doc="least ridge strength, 8-bit grey levels / px^2 (2; the coded projector's 1)"/>
  <arg name="min_points" default="" doc="shorter polylines are dropped (10)"/>
  <arg name="max_latency_s" default=""
       doc="longest image stamp minus exposure start (exposure + readout) for pairing triggers
            (0.05)"/>
  <arg name="max_wait_s" default="" doc="longest a frame waits for its trigger event (0.5)"/>
  <arg name="calibration" default=""
       doc="the calibration; when its projector is coded, the lines' colours are decoded into its
            sheets (and color is not used); bag:FILE reads the one a bag recorded; empty: the
            cross-line projector"/>
  <arg name="coded_config" default=""
       doc="coded projector: a YAML of the decoder's options (decoder: dp or paper, hues_deg,
            min_saturation, max_hue_distance_deg), e.g. config/coded_decoder_sim.yaml;
            empty: the defaults (nominal hues)"/>
  <arg name="settings" default=""
       doc="bag:FILE: start from the settings that bag recorded (the settings given here
            override them)"/>
  <arg name="exit_when_done" default="false" doc="stop at the scan's end (scan_end)"/>

  <arg name="nodelet" value="$(eval manager != '')"/>
  <node pkg="$(eval 'nodelet' if nodelet else 'scanner')"
        type="$(eval 'nodelet' if nodelet else 'line_extractor')" name="line_extractor"
        args="$(eval 'load scanner/LineExtractorNodelet ' + manager if nodelet else '')"
        output="screen" clear_params="true">
    <remap from="camera/image_raw" to="$(arg image)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param if="$(eval color != '')" name="color" value="$(arg color)"/>
    <param if="$(eval min_signal != '')" name="min_signal" value="$(arg min_signal)"/>
    <param if="$(eval high_pass_sigma_px != '')" name="high_pass_sigma_px"
           value="$(arg high_pass_sigma_px)"/>
    <param if="$(eval sigma_px != '')" name="sigma_px" value="$(arg sigma_px)"/>
    <param if="$(eval min_strength != '')" name="min_strength" value="$(arg min_strength)"/>
    <param if="$(eval min_points != '')" name="min_points" value="$(arg min_points)"/>
    <param if="$(eval max_latency_s != '')" name="max_latency_s" value="$(arg max_latency_s)"/>
    <param if="$(eval max_wait_s != '')" name="max_wait_s" value="$(arg max_wait_s)"/>
    <param if="$(eval calibration != '')" name="calibration" value="$(arg calibration)"/>
    <param if="$(eval coded_config != '')" name="coded_config" value="$(arg coded_config)"/>
    <param if="$(eval settings != '')" name="settings" value="$(arg settings)"/>
  </node>
</launch>
