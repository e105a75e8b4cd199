"""`neurodob validate`: the CommonRoad adapters, the manoeuvre metrics and the command's quick mode."""
import dataclasses
import json
import math

import numpy as np
import pytest

from neurodob.cli import main
from neurodob.sim.validation import metrics as M
from neurodob.sim.validation.manoeuvres import multisine, run_plant, step_steer
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.commonroad import (MultiBodyReference, SingleTrackParameters, SingleTrackReference,
                                         axle_geometry, single_track_rhs)
from neurodob.vehicle.plant_config import load_plant


def test_per_axle_single_track_equals_the_release_with_equal_coefficients():
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

    p = parameters_vehicle2()
    c_s = -p.tire.p_ky1 / p.tire.p_dy1
    ours = SingleTrackParameters(p.m, p.I_z, p.a, p.b, p.h_s, p.tire.p_dy1, c_s, c_s)
    rng = np.random.default_rng(np.random.SeedSequence(3))
    for _ in range(20):
        x = [rng.normal(), rng.normal(), rng.uniform(-0.3, 0.3), rng.uniform(8, 40), rng.uniform(-3, 3),
             rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.1)]
        u = [rng.uniform(-0.3, 0.3), rng.uniform(-2.0, 2.0)]  # inside the release's input constraints
        np.testing.assert_allclose(single_track_rhs(x, u, ours), vehicle_dynamics_st(x, u, p), rtol=1e-12, atol=1e-12)


def test_multibody_dispatcher_with_one_tyre_set_equals_the_release():
    """With the same tyre set on both axles and no load sensitivity or relaxation, the adapter's
    per-wheel dispatch with the release's slip point and yaw reference gives the release's own
    right-hand side."""
    from vehiclemodels.init_mb import init_mb
    from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

    from neurodob.vehicle.commonroad import release_tyre

    cfg = load_plant("commonroad_v2")  # no load sensitivity, no relaxation
    tyre = release_tyre()
    ref = MultiBodyReference(cfg, tyres=(tyre, tyre), slip_point="sprung", yaw_about="sprung_cg")
    assert MultiBodyReference(cfg).front_tyre.p_ky1 == pytest.approx(tyre.p_ky1, rel=1e-5)  # the profile's own
    p = dataclasses.replace(ref.p, tire=tyre)
    rng = np.random.default_rng(np.random.SeedSequence(4))
    x0 = np.array(init_mb([0, 0, 0.05, 20.0, 0.0, 0.2, 0.02], p))
    for _ in range(10):
        x = (x0 + rng.normal(scale=1e-3, size=x0.shape)).tolist()
        x[2] = 0.05
        ours = ref.rhs(x, 0.05, 0.0, 0.5)
        theirs = vehicle_dynamics_mb(list(x), [0.0, 0.5], p)
        theirs[2] = 0.0
        np.testing.assert_array_equal(ours, theirs)


def test_multibody_reference_has_the_per_axle_understeer_of_the_paper_car():
    """The paper's car: 31 /rad per unit load in front, 67 at the rear. Routed per axle, the multi-body
    model's small-steer yaw gain is the bicycle model's (one tyre set on all wheels would make it
    oversteer or plow by tens of per cent)."""
    cfg = load_plant("nominal").replace(**{"tyre.model": "magic_formula", "tyre.relaxation_length_m": 0.0})
    v = cfg.speed.speed_mps
    t = np.arange(0, 2.5, 0.002)
    r = MultiBodyReference(cfg).simulate(t, np.full_like(t, 0.005), v, substeps=1)
    gain = float(np.mean(r.r_radps[-100:])) / 0.005
    assert gain == pytest.approx(BicycleModel.from_plant(cfg).yaw_rate_gain(v), rel=0.01)


def test_adapter_places_the_sprung_mass_so_the_whole_car_cg_is_the_plants():
    cfg = load_plant("default")
    g = axle_geometry(cfg)
    # moment balance about the front axle: sprung mass at a, rear unsprung at L
    L = cfg.vehicle.wheelbase_m
    assert (g.m_s_kg * g.a_m + g.m_u_kg * L) / g.m_kg == pytest.approx(cfg.vehicle.lf_m, rel=1e-12)
    assert g.m_s_kg + 2 * g.m_u_kg == pytest.approx(cfg.vehicle.mass_kg)


def test_first_crossing_handles_an_overshooting_response():
    t = np.linspace(0, 2, 2001)
    y = 1 - np.exp(-3 * t) * np.cos(8 * t)  # overshoots 1
    t90 = M.first_crossing_s(t, y, 0.9)
    assert 1 - math.exp(-3 * t90) * math.cos(8 * t90) == pytest.approx(0.9, abs=1e-4)
    assert t90 < 0.25  # the first crossing, not one on the way back down


def test_step_metrics_of_a_first_order_lag():
    tau = 0.08
    t = np.arange(0, 3, 0.002)
    from neurodob.vehicle.commonroad import Response

    r = np.where(t >= 0.1, 0.1 * (1 - np.exp(-(t - 0.1) / tau)), 0.0)
    z = np.zeros_like(t)
    m = M.step_metrics(Response(t, z + 10, z, r, z, np.where(t >= 0.1, 0.02, 0.0), z, z, z), 0.1)
    assert m["rise_time_s"] == pytest.approx(tau * math.log(9), rel=1e-3)
    assert m["yaw_rate_gain_1ps"] == pytest.approx(5.0, rel=1e-6)


def test_multisine_lines_are_recovered_exactly():
    man = multisine("frf", 0.01, 0.5, 2.0, 10.0, 0.9, 0.002)
    start = man.marks["analysis_start_s"]
    c = M.line_coefficients(man.t_s, man.delta_cmd_rad, man.marks["freqs_hz"], start)
    amps = np.abs(c)
    np.testing.assert_allclose(amps, amps[0], rtol=1e-9)  # equal lines
    assert np.max(np.abs(man.delta_cmd_rad)) == pytest.approx(0.01, rel=1e-9)


def test_nominal_plant_against_the_single_track_model_in_a_step():
    cfg = load_plant("nominal")
    v = cfg.speed.speed_mps
    man = step_steer("step", 0.01, v, cfg.tyre.friction, cfg.simulation.physics_timestep_s, 2.0)
    rp = run_plant(cfg, man)
    rs = SingleTrackReference(cfg).simulate(rp.t_s, rp.delta_rad, v)
    mp, ms = M.step_metrics(rp, 0.1), M.step_metrics(rs, 0.1)
    assert mp["yaw_rate_ss_radps"] == pytest.approx(ms["yaw_rate_ss_radps"], rel=5e-3)
    assert mp["rise_time_s"] == pytest.approx(ms["rise_time_s"], rel=0.03)


def test_validate_quick_mode_prints_the_headline_keys_and_writes_its_files(tmp_path, capsys):
    assert main(["validate", "--quick", "--json", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    res = json.loads(text, parse_constant=lambda c: pytest.fail(f"not strict JSON: {c}"))
    assert json.loads((tmp_path / "validate.json").read_text(), parse_constant=lambda c: pytest.fail(c)) == res
    keys = ["nominal_vs_st_yaw_rate_ss_pct", "nominal_vs_st_rise_time_pct", "nominal_vs_st_frf_gain_max_pct",
            "default_vs_mb_rise_time_pct", "default_vs_mb_frf_gain_max_pct", "default_vs_mb_ay_max_pct"]
    for k in keys:
        assert math.isfinite(res[k]), k
    # the bicycle-model checks: the nominal plant is the single-track model
    assert abs(res["nominal_vs_st_yaw_rate_ss_pct"]) < 0.5
    assert abs(res["nominal_vs_st_rise_time_pct"]) < 3.0
    assert abs(res["nominal_vs_st_frf_gain_max_pct"]) < 1.0
    # issue 15's targets for the default plant against the multi-body model (quick subset: 50 km/h)
    assert abs(res["default_vs_mb_rise_time_pct"]) < 5.0
    assert abs(res["default_vs_mb_frf_gain_max_pct"]) < 3.0
    assert abs(res["default_vs_mb_ay_max_pct"]) < 5.0
    # at the limit both saturate near mu g
    ramp = res["cases"]["default_vs_mb"]["manoeuvres"]["ramp_mu0.9"]
    assert 0.85 < ramp["plant"]["ay_max_over_mu_g"] <= 1.0
    assert 0.85 < ramp["reference"]["ay_max_over_mu_g"] <= 1.0
    for name in ("validate.json", "validate.txt", "handling_diagram.png", "yaw_rate_responses.png",
                 "frequency_response.png"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_validate_refuses_an_output_path_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    assert main(["validate", "--quick", "--out", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and "not a folder" in err[0]
    assert f.read_text() == "x"


def test_validate_refuses_an_unknown_plant_before_any_work(tmp_path, capsys):
    assert main(["validate", "--quick", "--plant", "no_such_car", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_car" in err[0]
    assert not (tmp_path / "o").exists()


def test_axle_slip_variant_agrees_in_steady_state_and_differs_only_in_transients():
    """The release takes each tyre's slip from the sprung mass's lateral velocity at its centre of mass;
    ``slip_point="axle"`` (the adapter's default) from the unsprung mass's at the contact patch: the same
    steady state (no roll rate), a different transient (the body's roll rate no longer enters the slip)."""
    cfg = load_plant("default")
    v = cfg.speed.speed_mps
    t = np.arange(0, 2.5, 0.002)
    delta = np.where(t >= 0.1, 0.01, 0.0)
    out = {}
    for sp in ("sprung", "axle"):
        r = MultiBodyReference(cfg, slip_point=sp).simulate(t, delta, v, substeps=1)
        out[sp] = M.step_metrics(r, 0.1)
    assert out["axle"]["yaw_rate_ss_radps"] == pytest.approx(out["sprung"]["yaw_rate_ss_radps"], rel=5e-3)
    assert out["axle"]["rise_time_s"] < 0.99 * out["sprung"]["rise_time_s"]
    with pytest.raises(ValueError, match="slip_point"):
        MultiBodyReference(cfg, slip_point="hub")


def _step_rise_s(cfg, **kwargs) -> float:
    t = np.arange(0, 0.8, 0.002)
    r = MultiBodyReference(cfg, **kwargs).simulate(t, np.where(t >= 0.1, 0.01, 0.0), cfg.speed.speed_mps, substeps=2)
    return M.step_metrics(r, 0.1)["rise_time_s"]


def test_the_lateral_pin_is_rigid_for_the_tyres(monkeypatch):
    """The pin between sprung and unsprung mass is in series with the tyres: a soft one acts as extra
    relaxation length (2 C / K per axle). At the adapter's stiffness, four times stiffer moves the
    step-steer rise by under 1 % (measured 0.5 %); the earlier 2e6 N/m was 8 % slower."""
    import neurodob.vehicle.commonroad as cr

    cfg = load_plant("default")
    rise = {}
    for k in (cr.PIN_STIFFNESS_NPM / 10, cr.PIN_STIFFNESS_NPM, 4 * cr.PIN_STIFFNESS_NPM):
        monkeypatch.setattr(cr, "PIN_STIFFNESS_NPM", k)
        rise[k] = _step_rise_s(cfg)
    soft, ours, stiff = rise.values()
    assert abs(ours / stiff - 1) < 0.01
    assert soft > 1.03 * stiff


def test_yaw_moments_about_the_car_cg_give_the_rigid_cars_steady_state():
    """Heavy unsprung masses put the sprung mass's CG 92 mm off the car's: the release's yaw moments
    about the sprung CG shift the steady yaw gain by 2 %; about the car's CG the multi-body model has
    the per-axle bicycle model's gain (linear range)."""
    cfg = load_plant("nominal").replace(**{"tyre.model": "magic_formula", "tyre.relaxation_length_m": 0.0,
                                          "vehicle.wheel_mass_kg": 80.0, "vehicle.yaw_inertia_kgm2": 3500.0})
    v = cfg.speed.speed_mps
    bike = BicycleModel.from_plant(cfg).yaw_rate_gain(v)
    t = np.arange(0, 2.5, 0.002)
    gain = {}
    for about in ("car_cg", "sprung_cg"):
        r = MultiBodyReference(cfg, yaw_about=about).simulate(t, np.full_like(t, 0.005), v, substeps=1)
        gain[about] = float(np.mean(r.r_radps[-100:])) / 0.005
    assert MultiBodyReference(cfg).x_g_m == pytest.approx(-0.0916, abs=1e-3)
    assert gain["car_cg"] == pytest.approx(bike, rel=0.005)
    assert abs(gain["sprung_cg"] / bike - 1) > 0.015  # measured 2.1 %
    with pytest.raises(ValueError, match="yaw_about"):
        MultiBodyReference(cfg, yaw_about="front_axle")


def test_the_reference_has_the_plants_aligning_moment_in_yaw():
    """Release 3.0.2 has no aligning moment; with the plant's (pneumatic and caster trail) the adapter
    adds it to the yaw equation, and the multi-body model's steady yaw gain is the linear formula's
    with the forces acting the trails behind the contact centres."""
    from neurodob.vehicle.steering import steady_yaw_gain

    t_p, t_m = 0.06, 0.04  # long trails: the yaw gain drops 2 %
    cfg = load_plant("nominal").replace(**{"tyre.model": "magic_formula", "tyre.relaxation_length_m": 0.0,
                                          "tyre.aligning_moment": True, "tyre.pneumatic_trail_m": t_p,
                                          "steering.caster_trail_m": t_m})
    v, veh, ty = cfg.speed.speed_mps, cfg.vehicle, cfg.tyre
    c_f, c_r = ty.cornering_stiffness_front_npr, ty.cornering_stiffness_rear_npr
    t = np.arange(0, 2.5, 0.002)
    r = MultiBodyReference(cfg).simulate(t, np.full_like(t, 0.005), v, substeps=1)
    gain = float(np.mean(r.r_radps[-100:])) / 0.005
    predicted = steady_yaw_gain(veh.mass_kg, veh.lf_m, veh.lr_m, c_f, c_r, v, t_p + t_m, t_p)
    assert gain == pytest.approx(predicted, rel=0.005)
    assert gain < 0.985 * steady_yaw_gain(veh.mass_kg, veh.lf_m, veh.lr_m, c_f, c_r, v)
