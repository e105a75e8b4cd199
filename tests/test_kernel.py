"""The compiled control step (neurodob.sim.kernel) against the Python loop of neurodob.sim.rollout (the reference).

Stated tolerance: every logged signal (observations, commands, tyre states, qpos) and the state the run leaves
in the plant and the controller are equal to the last bit (``np.array_equal``); the module promises 1e-12 at worst.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from neurodob.controllers import make_controller
from neurodob.controllers.lqr import LQRController
from neurodob.controllers.neurodob import NeuroDOBController
from neurodob.errors import InputError
from neurodob.learning.runtime import FoldedMLP
from neurodob.road.geometry import load_road
from neurodob.sim.rollout import rollout
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant import Plant
from neurodob.vehicle.plant_config import load_plant

GUSTS = {"wind.gust_force_n": 900.0, "wind.gust_interval_s": 3.0, "wind.gust_duration_s": 1.5, "wind.steady_force_n": 40.0}
# Ackermann, drag and a crosswind centre of pressure ahead of and above the CG: every branch of the plant step
CHASSIS = {"steering.ackermann": 0.5, "aero.drag_coefficient": 0.32, "aero.centre_of_pressure_m": 0.3,
           "aero.centre_of_pressure_height_m": 0.6}


@pytest.fixture(scope="module")
def cfg():
    return load_plant("default").replace(**GUSTS)


@pytest.fixture(scope="module")
def plant(cfg):
    return Plant(cfg, load_road("map1"))


def tiny_neurodob(cfg, seed=0, mirror=False, linear=False, features=("e_y", "e_y_dot", "e_psi", "e_psi_dot", "delta_lqr")):
    """A NeuroDOB of a random folded 5-16-16-1 network with a compensation large enough to move the car."""
    rng = np.random.default_rng(seed)
    n = len(features)
    Ws = [rng.standard_normal((16, n)) * 0.8, rng.standard_normal((16, 16)) * 0.3, rng.standard_normal((1, 16)) * 0.004]
    bs = [rng.standard_normal(16) * 0.1, rng.standard_normal(16) * 0.1, np.array([0.0005])]
    net = FoldedMLP(Ws, bs, features, linear=rng.standard_normal(n) * 0.01 if linear else None,
                    mirror=-np.ones(n) if mirror else None)
    model = BicycleModel.from_plant(cfg)
    return NeuroDOBController(net, LQRController(model).K, epsilon1_rad=0.01, ts_s=model.ts_s)


_PYTHON_TWINS: dict = {}


def python_twin(plant):
    """The same plant on the Python step path: every part of its step and observation is Python code
    (MuJoCo through its Python bindings), the reference the compiled code must equal."""
    key = id(plant)
    if key not in _PYTHON_TWINS:
        _PYTHON_TWINS[key] = (plant, Plant(plant.cfg, plant.road, step_path="python"))
    twin = _PYTHON_TWINS[key][1]
    assert twin._fast is None and plant._fast is not None
    return twin


def both(ctrl, plant, **kw):
    """(Python run, compiled run) of the same controller and seed: the Python loop on the all-Python twin of
    ``plant``, then the compiled loop on ``plant``; the Python loop on ``plant`` itself (whose per-step calls are
    compiled, :mod:`neurodob.vehicle.step_kernel`) must give the same run too."""
    twin = python_twin(plant)
    a = rollout(ctrl, plant=twin, kernel=False, **kw)
    state_a = plant_state(twin)
    b = rollout(ctrl, plant=plant, kernel=True, **kw)
    assert a.info["step_kernel"] == "python" and b.info["step_kernel"] == "compiled"
    assert plant_state(plant) == state_a   # the plant is left exactly as the Python loop leaves it
    c = rollout(ctrl, plant=plant, kernel=False, **kw)
    assert c.info["step_kernel"] == "python" and plant_state(plant) == state_a
    assert_identical(a, c)
    return a, b


def plant_state(p):
    tr = p.tracker
    return (p.time_s, p.steering.output, p.steering._i, tuple(p.steering._buf), p.speed_hold._integral_m,
            p.wind.force_n, None if tr is None else (tr._i, tr.s_m, tr.e_y_m, tr.e_psi_rad, tr.curvature_1pm, tr.done),
            p.data.qpos.tobytes(), p.data.qvel.tobytes(), p.tyres.state.tobytes())


def assert_identical(a, b):
    assert len(a) == len(b) and a.info["termination"] == b.info["termination"]
    for name in ("obs", "steer_cmd_rad", "tyre", "qpos"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and np.array_equal(x, y), (name, float(np.max(np.abs(x - y))))


@pytest.mark.parametrize("name", ["lqr", "lqr-ff", "dob", "dob-known-curvature", "lqr-ff-dob", "preview", "preview-dob"])
def test_compiled_run_equals_the_python_run_bit_for_bit_over_60_s_with_gusts(name, cfg, plant):
    ctrl = make_controller(name, plant=cfg)
    a, b = both(ctrl, plant, duration_s=60.0, seed=11)
    assert len(a) == 6000 and a.info["termination"] == "time_limit"
    assert_identical(a, b)
    assert np.ptp(a.obs[:, 0]) > 0.01   # the gusts moved the car: the comparison is not of a car at rest
    if hasattr(ctrl, "observer"):       # the observer's state after the run is the Python one's
        o = ctrl.observer
        after_compiled = (tuple(o._stages), o._prev, o.d_hat, o.d_raw)
        rollout(ctrl, plant=plant, kernel=False, duration_s=60.0, seed=11)
        assert (tuple(o._stages), o._prev, o.d_hat, o.d_raw) == after_compiled and o.d_hat != 0.0


@pytest.mark.parametrize("variant", [{}, {"mirror": True}, {"linear": True},
                                     {"features": ("e_psi", "e_y", "speed", "delta_lqr", "e_psi_dot")},
                                     {"features": ("e_y", "e_y_dot", "e_psi", "e_psi_dot", "delta_lqr", "e_y_ago_0.1s",
                                                   "e_psi_ago_0.05s", "delta_cmd_ago_0.02s", "delta_cmd_ago_0.1s",
                                                   "curvature_ahead_0.5s", "curvature_ahead_1s")}])
def test_compiled_neurodob_equals_the_python_run_bit_for_bit(variant, cfg, plant):
    ctrl = tiny_neurodob(cfg, **variant)
    a, b = both(ctrl, plant, duration_s=40.0, seed=5)
    assert_identical(a, b)
    last = (ctrl.last_delta_c, ctrl.last_delta_lqr, ctrl.nonfinite_inputs)
    rollout(ctrl, plant=plant, kernel=False, duration_s=40.0, seed=5)
    assert (ctrl.last_delta_c, ctrl.last_delta_lqr, ctrl.nonfinite_inputs) == last
    lqr = rollout(make_controller("lqr", plant=cfg), plant=plant, duration_s=40.0, seed=5)
    assert np.max(np.abs(a.steer_cmd_rad - lqr.steer_cmd_rad)) > 1e-3   # the network acts


def test_every_chassis_branch_compiles_bit_for_bit():
    cfg = load_plant("default").replace(**GUSTS, **CHASSIS)
    p = Plant(cfg, load_road("map3"))
    a, b = both(make_controller("lqr-ff-dob", plant=cfg), p, duration_s=30.0, seed=2)
    assert_identical(a, b)


def test_terminations_match_end_of_road_off_road_and_left_lane(cfg):
    p = Plant(load_plant("default"), load_road("map2"))
    a, b = both(make_controller("lqr", plant=p.cfg), p, record_qpos=False, duration_s=p.road_time_s() + 5.0)
    assert a.info["termination"] == "end_of_road" and len(a) > 9000
    assert_identical(a, b)
    unstable = make_controller("lqr", plant=p.cfg)
    unstable._k1 = -unstable._k1   # positive feedback on e_y, with gusts: the car leaves its lane
    p = Plant(cfg, load_road("map2"))
    a, b = both(unstable, p, duration_s=60.0, seed=4)
    assert a.info["termination"] == "off_road" and len(a) < 6000
    assert_identical(a, b)
    a, b = both(unstable, p, duration_s=60.0, seed=4, end_at_lane_departure=True)
    assert a.info["termination"] == "left_lane" and len(a) < 6000
    assert_identical(a, b)


def test_open_ground_runs_compiled(cfg):
    p = Plant(cfg, None)
    a, b = both(make_controller("lqr", plant=cfg), p, duration_s=5.0, seed=1)
    assert_identical(a, b)


def test_a_non_finite_command_raises_the_same_line_on_both_paths(cfg, plant):
    ctrl = make_controller("lqr", plant=cfg)
    ctrl._k1 = math.nan
    msgs = []
    for kernel in (False, True):
        with pytest.raises(InputError) as exc:
            rollout(ctrl, plant=plant, duration_s=1.0, kernel=kernel)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1] and "steering command must be finite, got nan" in msgs[0]


class MyController(LQRController):
    """A plug-in: a subclass whose step the kernel cannot know."""

    def step(self, obs):
        return 0.9 * super().step(obs)


def test_plug_ins_and_what_the_kernel_does_not_cover_run_in_python(cfg, plant):
    from neurodob.sim.kernel import compiled_reason

    mine = MyController(BicycleModel.from_plant(cfg))
    tr = rollout(mine, plant=plant, duration_s=2.0)
    assert tr.info["step_kernel"] == "python" and "not one of the compiled kinds" in compiled_reason(mine, plant)
    with pytest.raises(InputError, match="cannot be compiled: controller MyController"):
        rollout(mine, plant=plant, duration_s=1.0, kernel=True)
    lqr = make_controller("lqr", plant=cfg)
    assert compiled_reason(lqr, plant) is None
    assert "its own shadow" in compiled_reason(lqr, plant, shadow={"d": lqr})
    tr = rollout(lqr, plant=plant, duration_s=1.0, shadow={"again": lqr})
    assert tr.info["step_kernel"] == "python"
    hist = tiny_neurodob(cfg, features=("e_y", "e_y_dot", "e_psi", "e_psi_dot", "delta_lqr", "e_y_ago_0.1s"))
    assert compiled_reason(hist, plant) is None
    split = Plant(cfg, load_road("split_mu"))
    assert compiled_reason(lqr, split) is not None


def test_the_environment_variable_sends_runs_to_python(cfg, plant, monkeypatch):
    monkeypatch.setenv("NEURODOB_KERNEL", "0")
    tr = rollout(make_controller("lqr", plant=cfg), plant=plant, duration_s=1.0)
    assert tr.info["step_kernel"] == "python"


def test_shadows_of_a_compiled_run_log_what_they_log_in_the_python_loop(cfg, plant):
    def shadows():  # a driver (a Python controller with its own noise and arm) and a plug-in
        return {"driver": make_controller("driver", plant=cfg, driver="D1"),
                "mine": MyController(BicycleModel.from_plant(cfg))}
    ctrl = make_controller("lqr-ff-dob", plant=cfg)
    a = rollout(ctrl, plant=plant, kernel=False, duration_s=30.0, seed=8, shadow=shadows())
    b = rollout(ctrl, plant=plant, kernel=True, duration_s=30.0, seed=8, shadow=shadows())
    assert b.info["step_kernel"] == "compiled"
    assert_identical(a, b)
    assert set(a.shadow_steer_rad) == set(b.shadow_steer_rad) == {"driver", "mine"}
    for name in a.shadow_steer_rad:
        assert np.array_equal(a.shadow_steer_rad[name], b.shadow_steer_rad[name]), name
    assert np.ptp(b.shadow_steer_rad["driver"]) > 1e-3


def test_the_plant_step_and_observation_per_call_equal_the_python_code_bit_for_bit():
    """What dm_control, the Gym adapter and a user's loop call: Plant.step and Plant.observation, compiled per
    call on a qualifying plant, against the all-Python plant; the Python objects stay the plant's state."""
    from neurodob import signals as S

    cfg = load_plant("default").replace(**GUSTS, **CHASSIS)
    road = load_road("map1")
    fast, ref = Plant(cfg, road), Plant(cfg, road, step_path="python")
    assert fast._fast is not None and fast.kernel_fallback_reason is None and ref._fast is None
    for p in (fast, ref):
        p.reset(seed=9)
    o_fast, o_ref = np.zeros(S.N_OBS), np.zeros(S.N_OBS)
    for k in range(4000):
        u = 0.03 * math.sin(0.004 * k) - 0.4 * o_ref[S.E_Y] - 0.3 * o_ref[S.E_PSI]
        fast.step(u)
        ref.step(u)
        fast.observation(o_fast)
        ref.observation(o_ref)
        assert np.array_equal(o_fast, o_ref), k
    assert plant_state(fast) == plant_state(ref)
    assert np.array_equal(fast.observation(), ref.observation())          # a fresh vector, default preview
    assert np.array_equal(fast.observation(preview_m=3.0), ref.observation(preview_m=3.0))
    for p in (fast, ref):   # a reset draws new gusts (a schedule of the same length too): the kernel follows
        p.reset(seed=10)
        for _ in range(1500):
            p.step(0.001)
    assert plant_state(fast) == plant_state(ref)
    twin = fast.copy()                                                    # a copy steps on its own, compiled too
    assert twin._fast is not None and twin._fast.arrays.plant is twin
    twin.step(0.01)
    fast.step(0.01)
    assert plant_state(twin) == plant_state(fast)


def test_the_plant_falls_back_to_python_where_the_kernel_does_not_reach(monkeypatch):
    cfg = load_plant("default")
    assert "3-D" in Plant(cfg, load_road("banked")).kernel_fallback_reason
    assert "step path" in Plant(cfg, load_road("map1"), step_path="python").kernel_fallback_reason
    monkeypatch.setenv("NEURODOB_KERNEL", "0")
    assert Plant(cfg, load_road("map1"))._fast is None


def test_the_radial_tyre_on_flat_ground_compiles_bit_for_bit_and_carries_the_static_loads():
    """tyre.flat_road_vertical: radial_spring -- the wheels touch nothing, the radial spring carries the car."""
    from neurodob.errors import ConfigError
    from neurodob.vehicle.plant import static_loads_n

    cfg = load_plant("default").replace(**GUSTS, **{"tyre.flat_road_vertical": "radial_spring"})
    p = Plant(cfg, load_road("map2"))
    assert p.ground is not None and p.contact is None and p.kernel_fallback_reason is None
    assert p.substeps.path == "c" and python_twin(p).substeps.path == "python"
    a, b = both(make_controller("lqr-ff-dob", plant=cfg), p, duration_s=60.0, seed=3)
    assert_identical(a, b)
    # after the start transient the tyres carry the car: each axle its static load within 0.5 % (the gusts and
    # the curves move load from side to side), all four the car's weight within 0.1 %
    fz = a.tyre[200:300, 3].mean(axis=0)
    f0 = static_loads_n(cfg)
    assert fz[:2].sum() == pytest.approx(f0[:2].sum(), rel=5e-3) and fz[2:].sum() == pytest.approx(f0[2:].sum(), rel=5e-3)
    assert fz.sum() == pytest.approx(f0.sum(), rel=1e-3)
    # the plane contact and the radial tyre drive the same car: e_y RMS (about 1.3 mm here) within 0.2 mm
    plane = rollout(make_controller("lqr-ff-dob", plant=cfg), plant=Plant(load_plant("default").replace(**GUSTS),
                                                                           load_road("map2")), duration_s=60.0, seed=3)
    assert np.sqrt(np.mean(a.e_y_m ** 2)) == pytest.approx(np.sqrt(np.mean(plane.e_y_m ** 2)), abs=2e-4)
    assert p.data.ncon == 0   # the wheels collide with nothing: no contact for MuJoCo to solve
    with pytest.raises(ConfigError, match="vertical_model"):
        load_plant("default").replace(**{"tyre.flat_road_vertical": "radial_spring", "tyre.vertical_model": "mujoco_contact"})
