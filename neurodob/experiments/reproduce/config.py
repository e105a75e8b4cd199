"""What ``neurodob reproduce`` runs: the paper's cases, its published numbers, :class:`ReproduceConfig`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neurodob.config import check_range

CASES = {"case1": ("map1", "map1"), "case2": ("map1", "map2"), "case3": ("map3", "map2")}
CONTROLLERS = ("lqr", "neurodob", "driver", "lqr-ff", "dob", "lqr-ff-dob", "preview", "preview-dob")
CONTROLLER_LABELS = {"lqr": "LQR", "neurodob": "LQR+NeuroDOB", "driver": "driver (D0)", "lqr-ff": "LQR+FF",
                     "dob": "LQR+DOB", "lqr-ff-dob": "LQR+FF+DOB", "preview": "preview (optimal)",
                     "preview-dob": "preview+DOB"}
# The paper's Tables (RMSE): e_y [m], e_psi [rad]; steering experiment [deg? the paper gives no unit]
PAPER = {
    "case1": {"lqr": (0.1096, 0.0232), "neurodob": (0.0150, 0.0232)},
    "case2": {"lqr": (0.0374, 0.0083), "neurodob": (0.0225, 0.0083)},
    "case3": {"lqr": (0.0374, 0.0083), "neurodob": (0.0173, 0.0083)},
    "steering": (0.7817, 0.2518),
}
DRIVERS = ("D0", "D1", "D2", "D3")
# the other built-in driver families (neurodob.controllers.humans: two-point, intermittent, optimal preview),
# imitated by our learner in the closed-loop section (the paper's recipe is run for DRIVERS only)
FAMILY_DRIVERS = ("D4", "D5", "D6", "D7", "D8", "D9")


@dataclass(frozen=True)
class ReproduceConfig:
    """What the job runs; ``quick()`` gives the test-suite variant."""

    seeds: int = 3
    base_seed: int = 0
    plant: str = "default"
    driver: str = "D0"
    collect_duration_s: float | None = 100.0  # the paper's 100 s of driver data per road (None: whole road)
    eval_duration_s: float | None = None
    max_epochs: int = 1000
    drivers: tuple = DRIVERS
    family_drivers: tuple = FAMILY_DRIVERS
    closed_loop_test_roads: int = 2   # seeded roads of the test road's family, beside the test road itself
    closed_loop_test_road_duration_s: float | None = 60.0
    personal_train_road: str = "map1"
    personal_test_road: str = "map2"
    personal_ablation_features: tuple = ("curvature_preview",)  # extra inputs for a second personal matrix
    log_train_fraction: float = 0.6
    log_duration_s: float | None = None
    video_duration_s: float = 20.0
    video_size: tuple = (480, 360)
    video_fps: int = 25
    workers: int | None = None
    quick: bool = False
    # sensor profile every closed-loop run reads through (neurodob.sensing presets or a YAML path; resolved in
    # each worker); None: the true state, as the paper's tables are made
    sensors: str | None = None
    # a second sensor profile the paper's cases, the trade-off and the many-roads statistics also run under, side
    # by side with ``sensors`` (the paper's recipe trained on what the car logs through it); None: not run
    compare_sensors: str | None = "production"

    def __post_init__(self):
        check_range("--seeds", self.seeds, 1, 100)
        check_range("log_train_fraction", self.log_train_fraction, 0.1, 0.9)

    @classmethod
    def quick_config(cls, seeds: int = 1, **kw) -> "ReproduceConfig":
        return cls(seeds=seeds, collect_duration_s=30.0, eval_duration_s=30.0, max_epochs=40,
                   drivers=("D0", "D2"), family_drivers=("D5",), closed_loop_test_roads=1,
                   closed_loop_test_road_duration_s=20.0, personal_ablation_features=(), log_duration_s=40.0, video_duration_s=2.0, video_size=(160, 120),
                   video_fps=10, quick=True, **kw)


def diagonal_best(matrix) -> list[bool]:
    """Per column j: is row j the smallest?"""
    M = np.asarray(matrix, float)
    return [bool(np.argmin(M[:, j]) == j) for j in range(M.shape[1])] if M.size else []


def stats(values) -> dict:
    v = np.asarray(values, float)
    return {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0}
