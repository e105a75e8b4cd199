# D0: CarSim-like reference driver. A preview path follower with a 1.5 s far point, a 0.4 s near
# point and full curvature anticipation; no reaction delay, no neuromuscular lag, no noise, no
# corner cutting (CarSim's closed-loop driver adds none of these by default). It holds the lane
# centre to millimetres on the linear model: the "ideal" driver NeuroDOB is trained to imitate.
model: preview
description: CarSim-like reference path follower (1.5 s preview, no delay, no noise)
preview_time_s: 1.5
near_preview_time_s: 0.4
near_weight: 0.6
curvature_ff_weight: 1.0
curvature_ff_time_s: 0.0
delay_s: 0.0
lag_s: 0.0
gain: 1.0
noise_std_rad: 0.0
