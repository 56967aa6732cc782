# The issue's navigation errors (config/navigation/dvl_ins_issue17.yaml) with every fault of the
# stream the accumulator must name and count (test_mobile_scan): it starts 1 s after the camera,
# drops out for a second, jumps by 0.3 m, steps back in time once, and stops 1.5 s early.
rate_hz: 50
velocity_scale_error: 0.02
heading_bias_deg: 0.5
heading_walk_deg_per_sqrt_s: 0.01
position_walk_m_per_sqrt_s: 0.0005
latency_s: 0.02
seed: 1
faults:
  start_s: 1.0
  dropout_s: [4.0, 5.0]
  jump: {at_s: 8.01, offset_m: [0.3, 0.0, 0.0]}
  backwards: {at_s: 11.0, by_s: 0.3}
  stop_s: 13.5
