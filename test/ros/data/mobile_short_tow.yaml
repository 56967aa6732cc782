# The mobile rostest's tow (test_mobile_scan): 1.5 m of the towing tank past the crate, 15 s at
# 0.1 m/s, with the towed body's sway and yaw wobble and the issue's degree of boresight error.
type: linear
start: [3.0, 0.0, 0.0]
end: [4.5, 0.0, 0.0]
speed_m_s: 0.1
sway_m: {amplitude: 0.02, period_s: 12.0}
yaw_wobble_deg: {amplitude: 0.5, period_s: 9.0}
mount: {translation_m: [0.0, 0.0, -0.3], rpy_deg: [0.0, 0.0, 0.0]}
boresight_error_deg: [1.0, 1.0, 1.0]
