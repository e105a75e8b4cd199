# D2: sporty corner-cutter. Short preview (0.9 s), quick reactions (0.12 s delay, 0.08 s lag),
# high gain (1.2) and an inner line: the aim point moves 25 m per 1/m of curvature towards the
# inside of the curve (0.25 m on a 100 m radius, at most 0.6 m).
model: preview
description: sporty corner-cutter - short preview, high gain, inner line in curves
preview_time_s: 0.9
curvature_ff_weight: 0.3
curvature_ff_time_s: 0.3
cut_gain_m_per_1pm: 25.0
cut_max_m: 0.6
delay_s: 0.12
lag_s: 0.08
gain: 1.2
noise_std_rad: 0.001
noise_bandwidth_hz: 3.0
