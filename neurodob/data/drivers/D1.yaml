# D1: smooth and late. Looks far ahead (2.5 s, near point 0.8 s), reacts after 0.1 s through a slow
# arm (0.2 s lag), steers gently (gain 0.95) and takes only half of each curve from its curvature,
# read 0.5 s ahead: it turns in late and softly and runs wide in every curve.
model: preview
description: smooth and late - long preview, slow arm, low gain, runs wide in curves
preview_time_s: 2.5
near_preview_time_s: 0.8
near_weight: 0.5
curvature_ff_weight: 0.5
curvature_ff_time_s: 0.5
delay_s: 0.1
lag_s: 0.2
gain: 0.95
noise_std_rad: 0.0005
noise_bandwidth_hz: 1.0
