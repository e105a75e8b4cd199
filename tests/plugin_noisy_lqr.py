"""A plug-in driver for tests/test_learn.py: the plant's own LQR plus white steering noise of
``sigma_rad``; its quiet twin is the LQR exactly, so nothing learned from its noisy drive can be closer to
it than plain LQR (this file is code and runs as such)."""
from __future__ import annotations

import numpy as np

import neurodob


class NoisyLQR(neurodob.Driver):
    def __init__(self, plant, sigma_rad=0.01):
        from neurodob.controllers import make_controller

        self.plant, self.sigma = plant, float(sigma_rad)
        self.lqr = make_controller("lqr", plant=plant)
        self.noisy = self.sigma > 0
        self.reset()

    def reset(self, road=None, seed=None):
        self.lqr.reset(road, seed)
        self.rng = np.random.default_rng(seed)

    def quiet(self):
        return NoisyLQR(self.plant, 0.0)

    def step(self, obs):
        return self.lqr.step(obs) + (self.sigma * float(self.rng.standard_normal()) if self.sigma else 0.0)
