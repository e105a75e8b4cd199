# D3: noisy and hesitant. Long reaction delay (0.25 s), a slow arm (0.12 s lag, at most 0.5 rad/s
# at the road wheel), moderate preview, curvature anticipated only 0.3 s ahead (about its own
# reaction time), and visible motor noise (4 mrad at the road wheel, about 3.4 deg at the steering
# wheel, band-limited to 1.5 Hz): the wandering, corrective steering of an unsure or tired driver.
model: preview
description: noisy and hesitant - 0.25 s delay, slow arm, steering noise
preview_time_s: 1.6
near_preview_time_s: 0.6
near_weight: 0.3
curvature_ff_weight: 0.8
curvature_ff_time_s: 0.3
delay_s: 0.25
lag_s: 0.12
steer_rate_limit_radps: 0.5
gain: 0.9
noise_std_rad: 0.004
noise_bandwidth_hz: 1.5
