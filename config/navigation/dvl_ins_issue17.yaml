# The navigation errors of issue 17's figures (sim/navigation_model.h): a DVL-aided INS whose
# velocity reads 2 % high along the track, its heading 0.5 degrees off and wandering, its
# position wandering a little, each sample arriving 20 ms late.
rate_hz: 50
velocity_scale_error: 0.02
heading_bias_deg: 0.5
heading_walk_deg_per_sqrt_s: 0.01
position_walk_m_per_sqrt_s: 0.0005
latency_s: 0.02
seed: 1
