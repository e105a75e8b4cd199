"""The chassis parts of the plant: steering compliance and aligning moment, wheel spin, driveline and
brakes, anti-roll bars and roll centres, aerodynamics; each off in `nominal` and `default`."""
import math

import numpy as np
import pytest

from neurodob.cli import main
from neurodob.sim.plant_check import steady_state
from neurodob.sim.validation.manoeuvres import power_on_in_turn, run_plant, spin_index
from neurodob.sim.validation.metrics import power_on_metrics
from neurodob.sim.validation.run import _linear_angle_rad
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.driveline import Driveline
from neurodob.vehicle.plant import Plant, static_loads_n
from neurodob.vehicle.plant_config import DrivelineConfig, load_plant
from neurodob.vehicle.steering import effective_front_stiffness, steady_yaw_gain, wheel_angles

G = 9.81


@pytest.mark.parametrize("profile", ["nominal", "default"])
def test_the_bicycle_profiles_have_every_chassis_part_off(profile):
    cfg = load_plant(profile)
    assert not cfg.driveline.wheel_spin and cfg.driveline.layout == "FWD"
    assert not cfg.tyre.aligning_moment
    assert cfg.tyre.slip_point == ("wheel_centre" if profile == "nominal" else "contact_patch")
    assert cfg.tyre.friction_load_sensitivity == 0.0
    assert cfg.steering.ackermann == 0.0 and cfg.steering.column_stiffness_nmprad == 0.0
    s = cfg.suspension
    assert s.anti_roll_front_nmprad == s.anti_roll_rear_nmprad == s.roll_centre_front_m == s.roll_centre_rear_m == 0
    assert cfg.aero.drag_coefficient == 0.0 and cfg.aero.centre_of_pressure_m == 0.0
    plant = Plant(cfg)
    assert plant.model.ntendon == 0 and not plant.tyres.wheel_spin


def test_compliance_lowers_the_steady_yaw_gain_by_the_linear_formula():
    """Linear tyres with a constant trail through a soft steering: the front axle acts with
    C / (1 + C t / k_w), and the trails move the axle forces back; the plant's steady yaw gain drops
    by what the linear steady state with both predicts."""
    base = load_plant("nominal")
    k_w = 2.0e4
    t_p, t_m = 0.03, 0.02
    cfg = base.replace(**{"tyre.aligning_moment": True, "tyre.pneumatic_trail_m": t_p,
                          "steering.caster_trail_m": t_m, "steering.servo_kp_nmprad": k_w})
    v = cfg.vehicle
    c_f, c_r = cfg.tyre.cornering_stiffness_front_npr, cfg.tyre.cornering_stiffness_rear_npr
    c_eff = effective_front_stiffness(c_f, t_p + t_m, k_w)
    assert c_eff < 0.85 * c_f  # a 23 % softer front axle
    speed = cfg.speed.speed_mps
    predicted = steady_yaw_gain(v.mass_kg, v.lf_m, v.lr_m, c_eff, c_r, speed, t_p + t_m, t_p)
    stiff = steady_yaw_gain(v.mass_kg, v.lf_m, v.lr_m, c_f, c_r, speed)
    assert stiff == pytest.approx(BicycleModel.from_plant(cfg).yaw_rate_gain(), rel=1e-12)
    gain_stiff = steady_state(Plant(base), 0.005)["yaw_rate_radps"] / 0.005
    gain = steady_state(Plant(cfg), 0.005)["yaw_rate_radps"] / 0.005
    assert gain == pytest.approx(predicted, rel=3e-3)
    assert gain_stiff - gain == pytest.approx(stiff - predicted, rel=0.05)


def test_aligning_moment_turns_the_road_wheels_back_through_the_compliance():
    cfg = load_plant("realistic")
    plant = Plant(cfg)
    ss = steady_state(plant, 0.02)
    mz = plant.tyre_state[7, :2]
    assert np.all(mz < 0)    # left turn: the aligning moments turn the front wheels to the right
    applied = plant.steer_applied_rad()
    assert applied == pytest.approx(0.02 + np.mean(mz) / cfg.steering.wheel_stiffness_nmprad, rel=0.02)
    assert ss["yaw_rate_radps"] > 0


def test_a_wheel_locked_by_the_brake_slides_at_the_friction_limit():
    cfg = load_plant("default").replace(**{"driveline.wheel_spin": True, "tyre.rolling_resistance": 0.0})
    plant = Plant(cfg)
    for _ in range(50):
        plant.step(0.0, -15.0)   # far beyond the grip: every wheel locks
    t = plant.tyre_state
    assert np.all(t[5] == 0.0)   # omega: locked
    sliding = cfg.tyre.friction * math.sin(cfg.tyre.shape_cx * math.pi / 2)  # the Magic Formula's asymptote
    np.testing.assert_allclose(-t[2], sliding * t[3], rtol=0.02)  # F_x = -mu_slide F_z on each tyre
    np.testing.assert_allclose(t[1], 0.0, atol=5.0)
    vx0 = plant.body_velocity()[0]
    for _ in range(50):
        plant.step(0.0, -15.0)
    assert (vx0 - plant.body_velocity()[0]) / 0.5 == pytest.approx(sliding * G, rel=0.03)


def test_drive_torque_spins_the_wheels_up_to_the_slip_that_carries_it():
    cfg = load_plant("default").replace(**{"driveline.wheel_spin": True, "tyre.rolling_resistance": 0.0})
    plant = Plant(cfg)
    for _ in range(100):
        plant.step(0.0, 0.5)
    t = plant.tyre_state
    # front-wheel drive: slip on the front; the rear rolls with only the slip that spins it up
    # (I a / R^2 = 4 N); F_x = C_kappa kappa in the linear range
    assert np.all(t[6, :2] > 2e-3) and np.all(np.abs(t[6, 2:]) < 2e-4)
    c_kappa = cfg.tyre.longitudinal_stiffness_per_load * t[3, :2]
    np.testing.assert_allclose(t[2, :2], c_kappa * t[6, :2], rtol=0.02)
    assert t[2].sum() == pytest.approx(cfg.vehicle.mass_kg * 0.5, rel=0.05)


def test_the_speed_hold_drives_a_spinning_car_and_the_acceleration_command_hands_back_to_it():
    plant = Plant(load_plant("realistic"))
    v0 = plant.body_velocity()[0]
    for _ in range(200):
        plant.step(0.0)
    assert plant.body_velocity()[0] == pytest.approx(v0, abs=0.05)
    for _ in range(200):
        plant.step(0.0, 1.5)
    v1 = plant.body_velocity()[0]
    assert (v1 - v0) / 2.0 == pytest.approx(1.5, rel=0.05)
    for _ in range(300):
        plant.step(0.0)
    assert plant.body_velocity()[0] == pytest.approx(v1, abs=0.1)


def test_open_differential_splits_the_torque_equally_within_the_power_limit():
    d = Driveline(DrivelineConfig(layout="RWD", max_drive_power_w=50e3), 0.3)
    drive, brake = [0.0] * 4, [0.0] * 4
    d.torques(2000.0, drive, brake, [40.0, 40.0, 40.0, 40.0])
    assert drive == [0.0, 0.0, 300.0, 300.0] and brake == [0.0] * 4
    d.torques(2000.0, drive, brake, [40.0, 40.0, 40.0, 200.0])  # one wheel spinning: power limit
    assert drive[2] == drive[3] and (drive[2] + drive[3]) * 120.0 == pytest.approx(50e3)
    d.torques(-1000.0, drive, brake, [40.0] * 4)
    assert brake == pytest.approx([0.33 * 300, 0.33 * 300, 0.17 * 300, 0.17 * 300]) and drive == [0.0] * 4


def test_ackermann_geometry():
    L, t = 2.578, 1.5
    left, right = wheel_angles(0.2, 1.0, t, L)
    radius = L / math.tan(0.2)
    assert 1 / math.tan(right) - 1 / math.tan(left) == pytest.approx(t / L, rel=1e-9)
    assert math.tan(left) == pytest.approx(L / (radius - t / 2), rel=1e-12)
    assert wheel_angles(0.2, 0.0, t, L) == (0.2, 0.2)
    half = wheel_angles(-0.2, 0.5, t, L)
    assert half[0] == pytest.approx(-(0.2 + 0.5 * (right - 0.2))) and half[1] == pytest.approx(-(0.2 + 0.5 * (left - 0.2)))


def _lateral_load_transfer(cfg, steer=0.03):
    plant = Plant(cfg)
    steady_state(plant, steer)
    fz = plant.normal_loads_n()
    return 0.5 * (fz[1] - fz[0]), 0.5 * (fz[3] - fz[2]), plant


def test_anti_roll_bars_set_the_front_share_of_the_lateral_load_transfer():
    base = load_plant("default").replace(**{"tyre.load_sensitivity": 0.0})
    for front_bar, rear_bar in ((0.0, 0.0), (30000.0, 0.0), (0.0, 30000.0)):
        cfg = base.replace(**{"suspension.anti_roll_front_nmprad": front_bar, "suspension.anti_roll_rear_nmprad": rear_bar})
        df, dr, _ = _lateral_load_transfer(cfg)
        v, s = cfg.vehicle, cfg.suspension
        omega = 2 * math.pi * s.ride_frequency_hz
        k_roll = [((fz - v.wheel_mass_kg * G) / G) * omega**2 * v.track_width_m**2 / 2 for fz in static_loads_n(cfg)[[0, 2]]]
        share = (k_roll[0] + front_bar) / (k_roll[0] + front_bar + k_roll[1] + rear_bar)
        assert df / (df + dr) == pytest.approx(share, abs=0.03), (front_bar, rear_bar)


def test_roll_centres_take_load_transfer_off_the_springs_and_reduce_body_roll():
    base = load_plant("default")
    _, _, p0 = _lateral_load_transfer(base)
    _, _, p1 = _lateral_load_transfer(base.replace(**{"suspension.roll_centre_front_m": 0.15,
                                                      "suspension.roll_centre_rear_m": 0.15}))
    def roll(plant):
        xm = plant.data.xmat[plant.model.body("chassis").id].reshape(3, 3)
        return math.atan2(xm[2, 1], xm[2, 2])
    h_s = base.vehicle.cg_height_m
    # the roll moment on the springs falls with the roll-centre height: (h - h_rc) / h
    assert roll(p1) / roll(p0) == pytest.approx((h_s - 0.15) / h_s, rel=0.08)


def test_aerodynamic_drag_and_the_crosswind_yaw_moment():
    cfg = load_plant("default").replace(**{"aero.drag_coefficient": 0.35, "aero.frontal_area_m2": 2.0,
                                            "speed.kp_n_per_mps": 0.0, "speed.ki_n_per_m": 0.0,
                                            "tyre.rolling_resistance": 0.0})
    plant = Plant(cfg)
    v0 = plant.body_velocity()[0]
    for _ in range(50):
        plant.step(0.0)
    decel = (v0 - plant.body_velocity()[0]) / 0.5
    assert decel == pytest.approx(0.5 * 1.2 * 0.35 * 2.0 * v0**2 / cfg.vehicle.mass_kg, rel=0.03)
    # a steady crosswind at a centre of pressure ahead of the CG turns the nose downwind
    yaw = {}
    for x_cp in (0.0, 0.5):
        c = load_plant("default").replace(**{"wind.steady_force_n": 500.0, "aero.centre_of_pressure_m": x_cp})
        p = Plant(c)
        for _ in range(100):
            p.step(0.0)
        yaw[x_cp] = p.pose()[2]
    assert yaw[0.5] > yaw[0.0] + 1e-3


@pytest.mark.parametrize("profile, verdict", [("realistic", "plows"), ("realistic_rwd", "spins")])
def test_power_on_in_a_turn_rear_drive_spins_front_drive_plows(profile, verdict):
    cfg = load_plant(profile)
    v = 60.0 / 3.6
    man = power_on_in_turn("power", _linear_angle_rad(cfg, v, 0.6 * 0.9 * G), 3.0, v, 0.9,
                           cfg.simulation.physics_timestep_s)
    resp = run_plant(cfg, man)
    assert power_on_metrics(resp, man.marks["power_on_s"], spin_index(resp))["verdict"] == verdict


@pytest.mark.parametrize("text, field", [
    ("driveline: {wheel_spin: true, wheel_spin_inertia_kgm2: -0.5}\n", "driveline.wheel_spin_inertia_kgm2"),
    ("steering: {ratio: 0}\n", "steering.ratio"),
    ("driveline: {layout: 4WD}\n", "driveline.layout"),
    ("tyre: {model: linear}\ndriveline: {wheel_spin: true}\n", "driveline.wheel_spin"),
    ("suspension: {anti_roll_front_nmprad: -1}\n", "suspension.anti_roll_front_nmprad"),
], ids=["negative-inertia", "zero-ratio", "bad-layout", "spin-needs-mf", "negative-bar"])
def test_bad_chassis_parameters_give_one_line(tmp_path, capsys, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\n" + text)
    assert main(["plant-check", "--plant", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0] and str(path) in err[0], err


def test_speed_profile_brakes_into_curves_within_its_limits():
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.speed_profile import SpeedProfile

    road = load_road("map1")
    cfg = load_plant("default").replace(**{"speed.profile": "curves", "speed.speed_mps": 25.0,
                                            "speed.lat_accel_limit_mps2": 3.0, "speed.decel_limit_mps2": 2.0,
                                            "speed.accel_limit_mps2": 1.0})
    prof = SpeedProfile(cfg.speed, road)
    v, s = prof.speed_mps, prof.s_m
    assert np.all(np.abs(road.curvature_1pm) * v**2 <= 3.0 * (1 + 1e-9)) and v.max() <= 25.0
    dv2 = np.diff(v**2) / np.diff(s) / 2
    assert dv2.min() >= -2.0 * (1 + 1e-9) and dv2.max() <= 1.0 * (1 + 1e-9)
    assert v.min() < 0.6 * 25.0  # map1's curves do brake it


def test_the_plant_follows_the_speed_profile_and_the_lqr_schedules_its_gains():
    from neurodob.controllers import make_controller
    from neurodob.controllers.lqr import design_lqr
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout, trajectory_metrics

    road = load_road("map1")
    cfg = load_plant("default").replace(**{"speed.profile": "curves", "speed.speed_mps": 25.0,
                                            "speed.lat_accel_limit_mps2": 3.0})
    ctrl = make_controller("lqr-ff", plant=cfg)
    v_grid = ctrl.schedule_mps
    assert v_grid is not None and make_controller("lqr-ff", plant=load_plant("default")).schedule_mps is None
    bike = BicycleModel.from_plant(cfg)
    import dataclasses
    for v in (v_grid[3], v_grid[10]):
        np.testing.assert_allclose(ctrl.gains_at(v)[:4], design_lqr(dataclasses.replace(bike, vx_mps=v)).ravel(),
                                   rtol=1e-12)
    traj = rollout(ctrl, road=road, plant=cfg, seed=0, duration_s=60.0)
    speed, curvature = traj.signal("speed"), traj.signal("curvature")
    assert np.max(np.abs(curvature) * speed**2) < 3.0 * 1.05
    assert speed.min() < 15.0 and speed.max() > 24.0
    assert trajectory_metrics(traj)["rmse_e_y_m"] < 0.05


def test_evaluate_takes_a_speed_profile(capsys):
    import json

    assert main(["evaluate", "--road", "map1", "--controller", "lqr-ff", "--speed-profile", "curves",
                 "--lat-accel-limit", "2.0", "--duration", "30", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["termination"] == "time_limit" and res["rmse_e_y_m"] < 0.05
    assert main(["evaluate", "--road", "map1", "--controller", "lqr", "--lat-accel-limit", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lat_accel_limit_mps2" in err[0]
