# A small sweep: 2 roads x 1 driver x 3 controllers x 2 speeds x 2 seeds = 24 runs of 20 s.
# Run:    neurodob sweep examples/sweep_small.yaml --out out/sweeps/small       (process pool, all cores)
#         neurodob sweep examples/sweep_small.yaml --executor serial
#         neurodob sweep examples/sweep_small.yaml --executor ray --address auto
# Stop it at any time and run the same command again: finished runs are skipped.
name: small
roads: [map1, map2]            # built-in names or road YAML files (relative to this file)
drivers: [D0]                  # used by the 'driver' controller and run in shadow for rmse_steer_vs_driver_rad
shadow_driver: true
controllers:                   # make_controller names; 'neurodob' needs a checkpoint:
  - lqr                        #   - {name: neurodob, model: ../runs/neurodob.pt, label: neurodob}
  - lqr-ff
  - {name: dob, label: lqr-dob}
speeds_kmh: [40, 50]
frictions: [null]              # road surface mu; null = the road's own
plants: [default]
seeds: [0, 1]
duration_s: 20.0               # simulated seconds per run; null = the whole road
group_by: [controller, road]   # summary groups (also: driver, plant, speed_kmh, friction, seed)
