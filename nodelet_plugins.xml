<library path="lib/libscanner_ros">
  <class name="scanner/SimNodelet" type="scanner::SimNodelet" base_class_type="nodelet::Nodelet">
    <description>The underwater scanner simulator: renders camera frames, encoder and laser
      state in simulated time, in place of the hardware.</description>
  </class>
  <class name="scanner/LineExtractorNodelet" type="scanner::LineExtractorNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Laser line extraction: camera frames in, scanner/LaserLine with the laser id and
      exposure stamp of the matching trigger event out, and a lazy debug image.</description>
  </class>
</library>
