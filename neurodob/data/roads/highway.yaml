# highway -- a motorway-like road for 80-90 km/h: gentle curvature |kappa| <= 0.002 1/m (radius >= 500 m,
# <= 1.25 m/s^2 at 90 km/h), long clothoids (curvature rate 4e-5 1/m^2), 2300 m, 3.75 m lanes. Hand-designed.
name: highway
lane_width_m: 3.75
friction: 0.9
segments:
  - {length_m: 150, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 37.5, curvature_start_1pm: 0, curvature_end_1pm: 0.0015}
  - {length_m: 250, curvature_start_1pm: 0.0015, curvature_end_1pm: 0.0015}
  - {length_m: 37.5, curvature_start_1pm: 0.0015, curvature_end_1pm: 0}
  - {length_m: 180, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 50, curvature_start_1pm: 0, curvature_end_1pm: -0.002}
  - {length_m: 220, curvature_start_1pm: -0.002, curvature_end_1pm: -0.002}
  - {length_m: 25, curvature_start_1pm: -0.002, curvature_end_1pm: -0.001}
  - {length_m: 120, curvature_start_1pm: -0.001, curvature_end_1pm: -0.001}
  - {length_m: 25, curvature_start_1pm: -0.001, curvature_end_1pm: 0}
  - {length_m: 150, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 25, curvature_start_1pm: 0, curvature_end_1pm: 0.001}
  - {length_m: 200, curvature_start_1pm: 0.001, curvature_end_1pm: 0.001}
  - {length_m: 25, curvature_start_1pm: 0.001, curvature_end_1pm: 0}
  - {length_m: 120, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 37.5, curvature_start_1pm: 0, curvature_end_1pm: -0.0015}
  - {length_m: 200, curvature_start_1pm: -0.0015, curvature_end_1pm: -0.0015}
  - {length_m: 37.5, curvature_start_1pm: -0.0015, curvature_end_1pm: 0}
  - {length_m: 100, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 30, curvature_start_1pm: 0, curvature_end_1pm: 0.0012}
  - {length_m: 180, curvature_start_1pm: 0.0012, curvature_end_1pm: 0.0012}
  - {length_m: 30, curvature_start_1pm: 0.0012, curvature_end_1pm: 0}
  - {length_m: 70, curvature_start_1pm: 0, curvature_end_1pm: 0}
