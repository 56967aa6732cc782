# The reference experiment's path (issue 17): the scanner towed at a constant 0.1 m/s along an 8 m
# straight line through the tank, with the sway and yaw wobble of a towed body
# (sim/trajectory.h). Scene frame (odom), metres; the vehicle's x axis forward, z up.
type: linear
start: [0.0, 0.0, 0.0]
end: [8.0, 0.0, 0.0]
speed_m_s: 0.1
yaw_deg: 0.0
sway_m: {amplitude: 0.02, period_s: 12.0}
yaw_wobble_deg: {amplitude: 0.5, period_s: 9.0}
# The scanner on the carriage: scanner_base 0.3 m below the vehicle's origin, as the pipeline is
# told; the true mount's angles are off by a degree about each axis.
mount: {translation_m: [0.0, 0.0, -0.3], rpy_deg: [0.0, 0.0, 0.0]}
boresight_error_deg: [1.0, 1.0, 1.0]
