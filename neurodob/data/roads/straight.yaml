# straight -- 1400 m of straight road along +x (about 100 s at 50 km/h), for tests and calibration.
name: straight
lane_width_m: 3.5
friction: 0.9
segments:
  - {length_m: 1400, curvature_start_1pm: 0, curvature_end_1pm: 0}
