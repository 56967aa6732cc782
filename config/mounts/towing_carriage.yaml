# The scanner on the towing carriage as the pipeline is told (vehicle_T_scanner_base, REP 103):
# scanner_base 0.3 m below the carriage's origin, its axes the carriage's. The simulated
# trajectory's nominal mount (config/trajectories/towing_tank_linear.yaml) is the same; the true
# one's angles are off by its boresight error.
translation_m: [0.0, 0.0, -0.3]
rpy_deg: [0.0, 0.0, 0.0]
