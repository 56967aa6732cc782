<!-- Laser line extraction: camera frames in, one scanner/LaserLine per frame on laser_lines, with
     the laser id and exposure stamp of the matching event on trigger_events; the frame with the
     detections drawn on line_extractor/debug_image (computed only while someone subscribes).
     The thresholds and sigma can be changed while it runs:
       rosrun rqt_reconfigure rqt_reconfigure -->
<launch>
  <arg name="manager" default="" doc="nodelet manager to load into (shares the camera's frames
       without a copy); empty: run as a plain node"/>
  <arg name="image" default="camera/image_raw" doc="the camera's image topic"/>
  <arg name="color" default="green" doc="laser colour: green, red, blue or white (brightness)"/>
  <arg name="min_signal" default=""
       doc="least laser signal, 8-bit grey levels; empty: the extractor's default (25, the coded
            projector's 6)"/>
  <arg name="high_pass_sigma_px" default=""
       doc="sigma of the background removal before the threshold, px; 0: off; empty: the
            extractor's default (0, the coded projector's 5)"/>
  <arg name="sigma_px" default="1.5"
       doc="Steger's Gaussian scale, px: about max(1, the line profile's sigma)"/>
  <arg name="min_strength" default="2.0" doc="least ridge strength, 8-bit grey levels / px^2"/>
  <arg name="min_points" default="10" doc="shorter polylines are dropped"/>
  <arg name="max_latency_s" default="0.05"
       doc="longest image stamp minus exposure start (exposure + readout) for pairing triggers"/>
  <arg name="max_wait_s" default="0.5" doc="longest a frame waits for its trigger event"/>
  <arg name="calibration" default=""
       doc="the calibration; when its projector is coded, the lines' colours are decoded into its
            sheets (and color is not used); bag:FILE reads the one a bag recorded; empty: the
            cross-line projector"/>
  <arg name="coded_config" default=""
       doc="coded projector: a YAML of the decoder's options (decoder: dp or paper, hues_deg,
            min_saturation, max_hue_distance_deg), e.g. config/coded_decoder_sim.yaml;
            empty: the defaults (nominal hues)"/>

  <group if="$(eval manager == '')">
    <node pkg="scanner" type="line_extractor" name="line_extractor" output="screen">
      <remap from="camera/image_raw" to="$(arg image)"/>
      <param name="color" value="$(arg color)"/>
      <param if="$(eval min_signal != '')" name="min_signal" value="$(arg min_signal)"/>
      <param if="$(eval high_pass_sigma_px != '')" name="high_pass_sigma_px"
             value="$(arg high_pass_sigma_px)"/>
      <param name="sigma_px" value="$(arg sigma_px)"/>
      <param name="min_strength" value="$(arg min_strength)"/>
      <param name="min_points" value="$(arg min_points)"/>
      <param name="max_latency_s" value="$(arg max_latency_s)"/>
      <param name="max_wait_s" value="$(arg max_wait_s)"/>
      <param if="$(eval calibration != '')" name="calibration" value="$(arg calibration)"/>
      <param if="$(eval coded_config != '')" name="coded_config" value="$(arg coded_config)"/>
    </node>
  </group>
  <group unless="$(eval manager == '')">
    <node pkg="nodelet" type="nodelet" name="line_extractor" output="screen"
          args="load scanner/LineExtractorNodelet $(arg manager)">
      <remap from="camera/image_raw" to="$(arg image)"/>
      <param name="color" value="$(arg color)"/>
      <param if="$(eval min_signal != '')" name="min_signal" value="$(arg min_signal)"/>
      <param if="$(eval high_pass_sigma_px != '')" name="high_pass_sigma_px"
             value="$(arg high_pass_sigma_px)"/>
      <param name="sigma_px" value="$(arg sigma_px)"/>
      <param name="min_strength" value="$(arg min_strength)"/>
      <param name="min_points" value="$(arg min_points)"/>
      <param name="max_latency_s" value="$(arg max_latency_s)"/>
      <param name="max_wait_s" value="$(arg max_wait_s)"/>
      <param if="$(eval calibration != '')" name="calibration" value="$(arg calibration)"/>
      <param if="$(eval coded_config != '')" name="coded_config" value="$(arg coded_config)"/>
    </node>
  </group>
</launch>
