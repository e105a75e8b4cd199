# Q-filter tuning of the conventional DOB, on map1 ONLY (the paper's training road), default plant,
# the whole road (100 s), one seed (the plant and the DOB are deterministic). Every (cutoff, order,
# projection) point is one controller entry (label controller/projection/order/cutoff); the summary has one row each.
#   neurodob sweep examples/dob_tuning.yaml --out out/sweeps/dob_tuning
# Grid: cutoff 0.5-5 Hz (the usual DOB range: the residual differentiates measured states, so a real
# car's sensor noise bounds the bandwidth; this simulator has no sensor noise, and its e_y keeps
# falling above 5 Hz), order 1-3, projection steady_state / least_squares (see
# neurodob/controllers/dob.py). The chosen point is DOBConfig's default; docs/results.md, "Baselines", has
# the table this prints. 2 controllers x 42 points + 2 above the grid = 86 runs, about 30 s on 2 cores.
name: dob_tuning
roads: [map1]
plants: [default]
seeds: [0]
shadow_driver: false
group_by: [controller]
controllers:
  - {name: dob, label: dob/ss/n1/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 1, projection: steady_state}}}
  - {name: dob, label: dob/ss/n1/1Hz, options: {dob: {cutoff_hz: 1, order: 1, projection: steady_state}}}
  - {name: dob, label: dob/ss/n1/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 1, projection: steady_state}}}
  - {name: dob, label: dob/ss/n1/2Hz, options: {dob: {cutoff_hz: 2, order: 1, projection: steady_state}}}
  - {name: dob, label: dob/ss/n1/3Hz, options: {dob: {cutoff_hz: 3, order: 1, projection: steady_state}}}
  - {name: dob, label: dob/ss/n1/4Hz, options: {dob: {cutoff_hz: 4, order: 1, projection: steady_state}}}
  - {name: dob, label: dob/ss/n1/5Hz, options: {dob: {cutoff_hz: 5, order: 1, projection: steady_state}}}
  - {name: dob, label: dob/ss/n2/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 2, projection: steady_state}}}
  - {name: dob, label: dob/ss/n2/1Hz, options: {dob: {cutoff_hz: 1, order: 2, projection: steady_state}}}
  - {name: dob, label: dob/ss/n2/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 2, projection: steady_state}}}
  - {name: dob, label: dob/ss/n2/2Hz, options: {dob: {cutoff_hz: 2, order: 2, projection: steady_state}}}
  - {name: dob, label: dob/ss/n2/3Hz, options: {dob: {cutoff_hz: 3, order: 2, projection: steady_state}}}
  - {name: dob, label: dob/ss/n2/4Hz, options: {dob: {cutoff_hz: 4, order: 2, projection: steady_state}}}
  - {name: dob, label: dob/ss/n2/5Hz, options: {dob: {cutoff_hz: 5, order: 2, projection: steady_state}}}
  - {name: dob, label: dob/ss/n3/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 3, projection: steady_state}}}
  - {name: dob, label: dob/ss/n3/1Hz, options: {dob: {cutoff_hz: 1, order: 3, projection: steady_state}}}
  - {name: dob, label: dob/ss/n3/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 3, projection: steady_state}}}
  - {name: dob, label: dob/ss/n3/2Hz, options: {dob: {cutoff_hz: 2, order: 3, projection: steady_state}}}
  - {name: dob, label: dob/ss/n3/3Hz, options: {dob: {cutoff_hz: 3, order: 3, projection: steady_state}}}
  - {name: dob, label: dob/ss/n3/4Hz, options: {dob: {cutoff_hz: 4, order: 3, projection: steady_state}}}
  - {name: dob, label: dob/ss/n3/5Hz, options: {dob: {cutoff_hz: 5, order: 3, projection: steady_state}}}
  - {name: dob, label: dob/ls/n1/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 1, projection: least_squares}}}
  - {name: dob, label: dob/ls/n1/1Hz, options: {dob: {cutoff_hz: 1, order: 1, projection: least_squares}}}
  - {name: dob, label: dob/ls/n1/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 1, projection: least_squares}}}
  - {name: dob, label: dob/ls/n1/2Hz, options: {dob: {cutoff_hz: 2, order: 1, projection: least_squares}}}
  - {name: dob, label: dob/ls/n1/3Hz, options: {dob: {cutoff_hz: 3, order: 1, projection: least_squares}}}
  - {name: dob, label: dob/ls/n1/4Hz, options: {dob: {cutoff_hz: 4, order: 1, projection: least_squares}}}
  - {name: dob, label: dob/ls/n1/5Hz, options: {dob: {cutoff_hz: 5, order: 1, projection: least_squares}}}
  - {name: dob, label: dob/ls/n2/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 2, projection: least_squares}}}
  - {name: dob, label: dob/ls/n2/1Hz, options: {dob: {cutoff_hz: 1, order: 2, projection: least_squares}}}
  - {name: dob, label: dob/ls/n2/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 2, projection: least_squares}}}
  - {name: dob, label: dob/ls/n2/2Hz, options: {dob: {cutoff_hz: 2, order: 2, projection: least_squares}}}
  - {name: dob, label: dob/ls/n2/3Hz, options: {dob: {cutoff_hz: 3, order: 2, projection: least_squares}}}
  - {name: dob, label: dob/ls/n2/4Hz, options: {dob: {cutoff_hz: 4, order: 2, projection: least_squares}}}
  - {name: dob, label: dob/ls/n2/5Hz, options: {dob: {cutoff_hz: 5, order: 2, projection: least_squares}}}
  - {name: dob, label: dob/ls/n3/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 3, projection: least_squares}}}
  - {name: dob, label: dob/ls/n3/1Hz, options: {dob: {cutoff_hz: 1, order: 3, projection: least_squares}}}
  - {name: dob, label: dob/ls/n3/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 3, projection: least_squares}}}
  - {name: dob, label: dob/ls/n3/2Hz, options: {dob: {cutoff_hz: 2, order: 3, projection: least_squares}}}
  - {name: dob, label: dob/ls/n3/3Hz, options: {dob: {cutoff_hz: 3, order: 3, projection: least_squares}}}
  - {name: dob, label: dob/ls/n3/4Hz, options: {dob: {cutoff_hz: 4, order: 3, projection: least_squares}}}
  - {name: dob, label: dob/ls/n3/5Hz, options: {dob: {cutoff_hz: 5, order: 3, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n1/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n1/1Hz, options: {dob: {cutoff_hz: 1, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n1/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n1/2Hz, options: {dob: {cutoff_hz: 2, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n1/3Hz, options: {dob: {cutoff_hz: 3, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n1/4Hz, options: {dob: {cutoff_hz: 4, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n1/5Hz, options: {dob: {cutoff_hz: 5, order: 1, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n2/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 2, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n2/1Hz, options: {dob: {cutoff_hz: 1, order: 2, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n2/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 2, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n2/2Hz, options: {dob: {cutoff_hz: 2, order: 2, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n2/3Hz, options: {dob: {cutoff_hz: 3, order: 2, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n2/4Hz, options: {dob: {cutoff_hz: 4, order: 2, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n2/5Hz, options: {dob: {cutoff_hz: 5, order: 2, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n3/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 3, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n3/1Hz, options: {dob: {cutoff_hz: 1, order: 3, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n3/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 3, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n3/2Hz, options: {dob: {cutoff_hz: 2, order: 3, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n3/3Hz, options: {dob: {cutoff_hz: 3, order: 3, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n3/4Hz, options: {dob: {cutoff_hz: 4, order: 3, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ss/n3/5Hz, options: {dob: {cutoff_hz: 5, order: 3, projection: steady_state}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n1/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 1, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n1/1Hz, options: {dob: {cutoff_hz: 1, order: 1, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n1/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 1, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n1/2Hz, options: {dob: {cutoff_hz: 2, order: 1, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n1/3Hz, options: {dob: {cutoff_hz: 3, order: 1, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n1/4Hz, options: {dob: {cutoff_hz: 4, order: 1, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n1/5Hz, options: {dob: {cutoff_hz: 5, order: 1, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n2/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 2, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n2/1Hz, options: {dob: {cutoff_hz: 1, order: 2, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n2/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 2, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n2/2Hz, options: {dob: {cutoff_hz: 2, order: 2, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n2/3Hz, options: {dob: {cutoff_hz: 3, order: 2, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n2/4Hz, options: {dob: {cutoff_hz: 4, order: 2, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n2/5Hz, options: {dob: {cutoff_hz: 5, order: 2, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n3/0.5Hz, options: {dob: {cutoff_hz: 0.5, order: 3, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n3/1Hz, options: {dob: {cutoff_hz: 1, order: 3, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n3/1.5Hz, options: {dob: {cutoff_hz: 1.5, order: 3, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n3/2Hz, options: {dob: {cutoff_hz: 2, order: 3, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n3/3Hz, options: {dob: {cutoff_hz: 3, order: 3, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n3/4Hz, options: {dob: {cutoff_hz: 4, order: 3, projection: least_squares}}}
  - {name: lqr-ff-dob, label: lqr-ff-dob/ls/n3/5Hz, options: {dob: {cutoff_hz: 5, order: 3, projection: least_squares}}}
  # above the grid, to show the trend (not candidates: see the header)
  - {name: dob, label: dob/ss/n1/10Hz (above the grid), options: {dob: {cutoff_hz: 10, order: 1, projection: steady_state}}}
  - {name: dob, label: dob/ss/n1/20Hz (above the grid), options: {dob: {cutoff_hz: 20, order: 1, projection: steady_state}}}
