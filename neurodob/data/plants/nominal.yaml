# What the paper's linear bicycle model assumes: tyres linear in slip with constant cornering
# stiffness (no saturation, no load sensitivity), no relaxation length, ideal steering, and a stiff,
# well-damped suspension: with the default 1.5 Hz ride the body roll moves the wheels sideways in
# transients and the step-steer yaw response rises ~9 ms faster than the bicycle model's.
name: nominal
tyre:
  model: linear
  slip_point: wheel_centre
  load_sensitivity: 0.0
  relaxation_length_m: 0.0
  rolling_resistance: 0.0
steering:
  delay_s: 0.0
  lag_s: 0.0
  rate_limit_radps: 0.0
  servo_kp_nmprad: 200000.0
suspension:
  ride_frequency_hz: 5.0
  damping_ratio: 1.0
