# The production profile (neurodob/data/sensors/production.yaml) without its estimator: controllers read the
# raw camera, IMU, speed and steering values, held between frames (estimator: none). Used by
# examples/dob_cutoff_sensors.yaml to show what the Kalman filter is worth to the DOB.
name: production-raw
description: series lane camera (20 Hz, 80 ms), ESC-grade gyro, wheel speed, steering-angle sensor; Kalman filter
camera:
  rate_hz: 20                       # [F] 15-30 Hz
  latency_s: 0.08                   # [F] 50-150 ms; [K], [S]: the delay that must be compensated
  e_y_noise_std_m: 0.03             # [F] centimetre-level
  e_psi_noise_std_rad: 0.003        # 0.17 deg: a 3 cm lateral error over a 10 m look-ahead
  curvature_noise_std_1pm: 0.0003   # a radius of 3.3 km seen as straight: the curvature of a gentle motorway bend
  range_m: 60                       # lane markings resolved to about 60 m ahead (4.3 s at 50 km/h)
  dropout_rate_per_s: 0.05          # one lane-lost episode every 20 s (worn markings, junctions)
  dropout_mean_duration_s: 0.5
imu:
  rate_hz: 100
  latency_s: 0.01                   # one CAN cycle
  yaw_rate_noise_std_radps: 0.002   # [M] 0.11 deg/s RMS
  yaw_rate_bias_radps: 0.001        # [M] 0.06 deg/s, slowly varying (100 s correlation time by default)
speed: {noise_std_mps: 0.05}        # wheel-speed based, 0.2 km/h
steering: {resolution_rad: 0.0005}  # 0.03 deg at the road wheel (0.5 deg at a 16:1 steering wheel): issue 22 value, coarser than a 0.1 deg sensor
estimator: none
