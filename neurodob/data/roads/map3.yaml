# map3 -- the paper's alternative training road: like map2 in geometry and curvature range but not
# identical in distribution or length (|kappa| = 0.0045, 0.005, 0.007 1/m, clothoids of curvature
# rate 2.5e-4 1/m^2, 1456 m = 105 s at 50 km/h, so 100 s of driving fit). Hand-designed.
name: map3
lane_width_m: 3.5
friction: 0.9
segments:
  - {length_m: 30, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 20, curvature_start_1pm: 0, curvature_end_1pm: -0.005}
  - {length_m: 130, curvature_start_1pm: -0.005, curvature_end_1pm: -0.005}
  - {length_m: 20, curvature_start_1pm: -0.005, curvature_end_1pm: 0}
  - {length_m: 35, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 28, curvature_start_1pm: 0, curvature_end_1pm: 0.007}
  - {length_m: 95, curvature_start_1pm: 0.007, curvature_end_1pm: 0.007}
  - {length_m: 10, curvature_start_1pm: 0.007, curvature_end_1pm: 0.0045}
  - {length_m: 60, curvature_start_1pm: 0.0045, curvature_end_1pm: 0.0045}
  - {length_m: 18, curvature_start_1pm: 0.0045, curvature_end_1pm: 0}
  - {length_m: 40, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 28, curvature_start_1pm: 0, curvature_end_1pm: -0.007}
  - {length_m: 100, curvature_start_1pm: -0.007, curvature_end_1pm: -0.007}
  - {length_m: 10, curvature_start_1pm: -0.007, curvature_end_1pm: -0.0045}
  - {length_m: 50, curvature_start_1pm: -0.0045, curvature_end_1pm: -0.0045}
  - {length_m: 18, curvature_start_1pm: -0.0045, curvature_end_1pm: 0}
  - {length_m: 40, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 20, curvature_start_1pm: 0, curvature_end_1pm: 0.005}
  - {length_m: 120, curvature_start_1pm: 0.005, curvature_end_1pm: 0.005}
  - {length_m: 20, curvature_start_1pm: 0.005, curvature_end_1pm: 0}
  - {length_m: 30, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 20, curvature_start_1pm: 0, curvature_end_1pm: -0.005}
  - {length_m: 90, curvature_start_1pm: -0.005, curvature_end_1pm: -0.005}
  - {length_m: 38, curvature_start_1pm: -0.005, curvature_end_1pm: 0.0045}
  - {length_m: 60, curvature_start_1pm: 0.0045, curvature_end_1pm: 0.0045}
  - {length_m: 18, curvature_start_1pm: 0.0045, curvature_end_1pm: 0}
  - {length_m: 102, curvature_start_1pm: 0, curvature_end_1pm: 0}
  - {length_m: 28, curvature_start_1pm: 0, curvature_end_1pm: -0.007}
  - {length_m: 100, curvature_start_1pm: -0.007, curvature_end_1pm: -0.007}
  - {length_m: 28, curvature_start_1pm: -0.007, curvature_end_1pm: 0}
  - {length_m: 50, curvature_start_1pm: 0, curvature_end_1pm: 0}
