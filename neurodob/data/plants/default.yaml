# What a real car adds to the bicycle model: Magic Formula saturation at road friction mu, load
# sensitivity of cornering stiffness (so lateral load transfer costs grip), tyre relaxation length,
# a steering actuator with transport delay, first-order lag and rate limit, body roll on the
# suspension. All values are the dataclass defaults, written out so the profile documents itself.
name: default
vehicle: {mass_kg: 1274.0, yaw_inertia_kgm2: 1523.0, lf_m: 1.016, lr_m: 1.562, cg_height_m: 0.52,
          track_width_m: 1.50, wheel_radius_m: 0.31, wheel_mass_kg: 20.0}
tyre: {model: magic_formula, cornering_stiffness_front_npr: 118800.0, cornering_stiffness_rear_npr: 165300.0,
       friction: 0.9, shape_c: 1.3, curvature_e: -0.5, load_sensitivity: 0.3, relaxation_length_m: 0.5}
steering: {max_angle_rad: 0.6, delay_s: 0.02, lag_s: 0.04, rate_limit_radps: 1.0}
suspension: {ride_frequency_hz: 1.5, damping_ratio: 0.4}
speed: {speed_mps: 13.888889}
simulation: {physics_timestep_s: 0.002, control_timestep_s: 0.01}
