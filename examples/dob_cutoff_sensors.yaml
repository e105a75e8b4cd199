# The DOB's Q-filter cutoff under sensing (issue 22), on map1 ONLY (the training road), default plant, the whole
# road, one seed: LQR+FF+DOB (steady-state projection, first order -- DOBConfig's form) at 0.5-20 Hz, and LQR+FF,
# each through three sensor profiles: ideal (the true state), production (camera 20 Hz / 80 ms / 3 cm, IMU,
# Kalman filter) and the same sensors without the filter (sensors_production_raw.yaml). 24 runs.
#   neurodob sweep examples/dob_cutoff_sensors.yaml --out out/sweeps/dob_cutoff_sensors
# docs/results.md, "Sensors", has the table this prints.
name: dob_cutoff_sensors
roads: [map1]
plants: [default]
seeds: [0]
shadow_driver: false
group_by: [controller]
sensors: [ideal, production, sensors_production_raw.yaml]
controllers:
  - {name: lqr-ff-dob, label: lqr-ff-dob/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/1Hz, options: {dob: {cutoff_hz: 1, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/2Hz, options: {dob: {cutoff_hz: 2, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/3Hz, options: {dob: {cutoff_hz: 3, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/5Hz, options: {dob: {cutoff_hz: 5, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/10Hz, options: {dob: {cutoff_hz: 10, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/20Hz, options: {dob: {cutoff_hz: 20, order: 1, projection: steady_state}}}
  - {name: lqr-ff, label: lqr-ff}
