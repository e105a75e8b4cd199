"""The speed-profile table of docs/results.md: e_y RMSE [mm] of the model-based controllers on map2 and map3 when the
default plant brakes into curves (``speed.profile: curves``), each designed once at the top speed ("fixed")
and scheduled over the measured speed ("scheduled", what ``make_controller`` builds for such a plant and
``neurodob evaluate --speed-profile curves --lat-accel-limit A`` runs).

    python tools/speed_schedule_table.py [--models M.pt ...]

``--models``: NeuroDOB checkpoints to add as rows (their internal LQR fixed, then scheduled).
"""
from __future__ import annotations

import argparse

import numpy as np

from neurodob import signals as S
from neurodob.controllers import make_controller
from neurodob.road.geometry import load_road
from neurodob.sim.rollout import rollout
from neurodob.vehicle.plant import Plant
from neurodob.vehicle.plant_config import load_plant

CONTROLLERS = ("lqr-ff", "dob", "lqr-ff-dob", "preview", "preview-dob")
CASES = (("map2", 0.5), ("map2", 1.0), ("map3", 0.5), ("map3", 1.0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=[], metavar="M.pt")
    args = ap.parse_args()
    const = load_plant("default")
    builders = {c: (lambda design, c=c: make_controller(c, plant=design)) for c in CONTROLLERS}
    builders |= {m: (lambda design, m=m: make_controller("neurodob", plant=design, model=m)) for m in args.models}
    rows = {k: [] for k in builders}
    speeds = []
    for road_name, a in CASES:
        cfg = const.replace(**{"speed.profile": "curves", "speed.lat_accel_limit_mps2": a})
        plant = Plant(cfg, road=load_road(road_name))
        for k, build in builders.items():
            e = []
            for design in (const, cfg):   # fixed at the top speed, then scheduled over the plant's profile
                tr = rollout(build(design), plant=plant, seed=0, record_qpos=False)
                e.append(1e3 * float(np.sqrt(np.mean(tr.e_y_m ** 2))))
            rows[k].append(f"{e[0]:.2f} → {e[1]:.2f}")
        speeds.append((float(tr.obs[:, S.SPEED].min()), float(tr.obs[:, S.SPEED].max())))   # the last run's
    head = [f"{r}, {a} ({lo:.1f}–{hi:.1f} m/s)" for (r, a), (lo, hi) in zip(CASES, speeds)]
    print("| controller | " + " | ".join(head) + " |")
    print("|---|" + "---|" * len(CASES))
    for k, v in rows.items():
        print(f"| {k} | " + " | ".join(v) + " |")


if __name__ == "__main__":
    main()
