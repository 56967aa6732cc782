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
  <class name="scanner/TriangulatorNodelet" type="scanner::TriangulatorNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Triangulation: scanner/LaserLine in, one PointCloud2 per frame in camera_optical
      out (each centre's camera ray through the port intersected with its laser plane).</description>
  </class>
  <class name="scanner/AccumulatorNodelet" type="scanner::AccumulatorNodelet"
         base_class_type="nodelet::Nodelet">
    <description>The 360-degree cloud: per-frame clouds placed with the encoder angle at their
      exposure, published latched and saved as PLY and PCD.</description>
  </class>
  <class name="scanner/BenchPlayerNodelet" type="scanner::BenchPlayerNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Benchmark only: replays pre-rendered frames with trigger events and encoder at
      a fixed wall-clock rate into the pipeline and reports rate, drops and latency.</description>
  </class>
</library>
