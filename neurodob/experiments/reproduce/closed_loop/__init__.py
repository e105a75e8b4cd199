"""The reproduction's closed-loop section: the paper's recipe and ours, side by side.

**Ours** (:func:`neurodob.sim.aggregation.learn`: the recipe chosen per driver on validation roads --
seeded roads of the training road's family -- among the linear and linear-history laws (``REPRO_RECIPES``), synchronised
DAgger rounds kept only when they improve validation): for every training seed, D0 on map1 (Cases 1 and 2) and on
map3 (Case 3) and every other built-in driver on map1 -- D1-D3 (the preview follower) and D4-D9 (the two-point,
intermittent and optimal-preview families, ``ReproduceConfig.family_drivers``) -- each with ``rounds`` rounds of
DAgger (round 0 is the paper's data recipe: the driver's own 100 s).
**The paper's recipe**: the models the main pipeline trains (D0 on map1 and map3 for every seed,
one model per driver on map1 with the base seed).

Measured, all in closed loop on the default plant:

* Cases 1-3 for both recipes (every seed), and the e_y/e_psi ranges of the training states of each
  case (the driver's drive for the paper's recipe, all aggregated rounds for ours) beside the range
  the test drive visits;
* on map2 (held out), every personal model of both recipes (the paper's: D0-D3), plain LQR, and every
  driver itself with and without its noise, for every seed: ``rmse_e_y_vs_driver_m`` of model i
  against driver j's quiet drive (the closed-loop personalisation matrix, D0-D9 for ours), |e_y|,
  ``steer_power_above_2hz_fraction``, the steering-rate RMS against the driver's own;
* on ``closed_loop_test_roads`` seeded roads of map2's family (:func:`seeded_test_roads`; seeds apart
  from the validation roads'), our model and LQR against each driver's quiet drive;
* the local-linear check (:mod:`neurodob.learning.safeguard`) of every personal model of both recipes:
  at its training states and along its map2 run.

:func:`report_lines` prints the tables, the issue's targets (each against its value, met or not) and
a discussion whose every sentence is computed from these numbers.
"""
from neurodob.experiments.reproduce.closed_loop.jobs import (DriveJob, LearnJob, StabilityJob, drive_job,  # noqa: F401
                                                             learn_job, ours_drivers, seeded_test_roads, stability_job)
from neurodob.experiments.reproduce.closed_loop.report import (LABEL, closed_loop_figure, discussion,  # noqa: F401
                                                               report_lines, targets)
from neurodob.experiments.reproduce.closed_loop.section import closed_loop_section, learn_jobs, learn_stage  # noqa: F401

__all__ = ["LearnJob", "DriveJob", "StabilityJob", "learn_job", "drive_job", "stability_job", "ours_drivers",
           "seeded_test_roads", "learn_jobs", "learn_stage", "closed_loop_section", "report_lines", "targets", "discussion",
           "closed_loop_figure", "LABEL"]
