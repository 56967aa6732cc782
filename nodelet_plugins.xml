<library path="lib/libscanner_ros">
  <class name="scanner/SimNodelet" type="scanner::SimNodelet" base_class_type="nodelet::Nodelet">
    <description>The underwater scanner simulator: renders camera frames, encoder and laser
      state in simulated time, in place of the hardware.</description>
  </class>
</library>
