# What the paper's linear bicycle model assumes: tyres linear in slip with constant cornering
# stiffness (no saturation, no load sensitivity), no relaxation length, ideal steering.
name: nominal
tyre:
  model: linear
  load_sensitivity: 0.0
  relaxation_length_m: 0.0
  rolling_resistance: 0.0
steering:
  delay_s: 0.0
  lag_s: 0.0
  rate_limit_radps: 0.0
  servo_kp_nmprad: 200000.0
