# A command to the rotating joint (joint_driver). Angles are the encoder's multi-turn angle, rad.
uint8 VELOCITY=0   # turn at velocity_rad_s until the next command
uint8 POSITION=1   # turn to position_rad, no faster than max_speed_rad_s (0: the driver's limit)
uint8 STOP=2       # decelerate to rest
uint8 HOME=3       # turn to the encoder's zero (max_speed_rad_s), then count turns from there
uint8 mode
float64 velocity_rad_s
float64 position_rad
float64 max_speed_rad_s
