"""Roads in three dimensions: the files' new fields, the exact 3-D geometry, the 3-D Frenet errors,
ISO 8608 roughness, the generator's profiles with their design-guide values, and `neurodob road`."""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from neurodob.cli import main
from neurodob.errors import ConfigError
from neurodob.road.geometry import (
    ROAD_DIR, FrenetTracker, Road, RoadRoughness, RoadSegment, RoadSpec, load_road, load_road_spec,
    road_spec_to_yaml, save_road_spec,
)
from neurodob.road.profiles import (
    PROFILE_FAMILIES, ProfileParams, apply_profile, banked_for, max_relative_gradient, side_friction_factor,
    superelevation_rate, task_road_specs, vertical_curve_k_m,
)
from neurodob.road.roughness import (
    ISO_CLASSES, RoughnessField, iso_class_of, iso_psd_coefficient_m3, profile_psd,
)

TASK_ROADS = ("banked", "crown", "hilly", "rough", "split_mu")
SHIPPED_3D = TASK_ROADS + ("map2_crown",)
MIXED = (RoadSegment(50, 0, 0, grade_start=0.0, grade_end=0.05, bank_start_rad=0.0, bank_end_rad=0.04,
                     crown_slope=0.02),
         RoadSegment(60, 0, 0.01, grade_start=0.05, grade_end=-0.03, bank_start_rad=0.04, bank_end_rad=0.08,
                     crown_slope=0.02),
         RoadSegment(80, 0.01, 0.01, grade_start=-0.03, bank_start_rad=0.08, friction_left=0.3))


@pytest.fixture(scope="module")
def mixed():
    """Curve, clothoid, grade changes, bank ramps, crown, split mu and class C roughness in 190 m."""
    return Road(RoadSpec(segments=MIXED, name="mixed", roughness=RoadRoughness(iso_class="C", seed=2)))


def _lane_frame(road, s, lat):
    """The lane surface's frame at (s, lat): road frame tilted by the crown of that half."""
    t, la, nr = (np.asarray(v) for v in road.frame_at(s))
    crown = road.crown_at(s)
    a = crown if lat < road.crown_line_m else -crown
    return t, (la + a * nr) / math.hypot(1, a), (nr - a * la) / math.hypot(1, a)


# ------------------------------------------------------------------------------------------- files
def test_flat_roads_are_flat_and_their_files_unchanged():
    for name in ("map1", "map2", "map3", "highway", "straight"):
        road = load_road(name)
        assert road.is_flat and not road.has_split_friction and road.roughness is None
        text = (ROAD_DIR / f"{name}.yaml").read_text()
        assert "bank" not in text and "grade" not in text and "roughness" not in text
        s = np.linspace(0.0, road.length_m, 501)
        assert not np.any(road.position(s, 1.0)[2]) and not np.any(road.elevation_at(s))


def test_omitted_profile_ends_equal_the_start_and_3d_files_round_trip(tmp_path):
    seg = RoadSegment(10.0, 0.0, 0.0, bank_start_rad=0.05, grade_start=-0.02)
    assert seg.bank_end_rad == 0.05 and seg.grade_end == -0.02
    spec = RoadSpec(segments=MIXED, name="mixed", roughness=RoadRoughness(psd_n0_m3=1e-4, seed=9, waviness=2.2),
                    crown_line_m=-1.0)
    path = save_road_spec(spec, tmp_path / "mixed.yaml")
    assert load_road_spec(path) == spec
    assert road_spec_to_yaml(load_road("map2").spec) == road_spec_to_yaml(load_road_spec(ROAD_DIR / "map2.yaml"))


EXTREME = {
    "bank": ("bank_start_rad: 1.5", r"segments\[1\]\.bank_start_rad = 1\.5 is out of range; allowed \[-0\.6, 0\.6\]"),
    "bank_end": ("bank_end_rad: -0.7", r"segments\[1\]\.bank_end_rad = -0\.7 is out of range"),
    "grade": ("grade_start: 2", r"segments\[1\]\.grade_start = 2\.0 is out of range; allowed \[-0\.35, 0\.35\]"),
    "crown": ("crown_slope: 0.5", r"segments\[1\]\.crown_slope = 0\.5 is out of range; allowed \[-0\.1, 0\.1\]"),
    "split_mu": ("friction_right: 3", r"segments\[1\]\.friction_right = 3\.0 is out of range; allowed \[0\.05, 1\.5\]"),
    "bad_type": ("grade_end: steep", r"segments\[1\]\.grade_end: expected a number"),
    "unknown": ("banking: 0.1", r"segments\[1\]\.banking: unknown key"),
}


@pytest.mark.parametrize("case", sorted(EXTREME))
def test_extreme_3d_values_are_refused_with_one_line_naming_the_field(tmp_path, case):
    field, pattern = EXTREME[case]
    p = tmp_path / f"{case}.yaml"
    p.write_text("name: bad\nsegments:\n  - {length_m: 10, curvature_start_1pm: 0, curvature_end_1pm: 0}\n"
                 f"  - {{length_m: 10, curvature_start_1pm: 0, curvature_end_1pm: 0, {field}}}\n")
    with pytest.raises(ConfigError, match=pattern) as exc:
        load_road(p)
    assert str(exc.value).startswith(str(p)) and "\n" not in str(exc.value)


@pytest.mark.parametrize("rough, pattern", [
    ("{iso_class: Z}", r"roughness\.iso_class = 'Z'; allowed one of A, B, C"),
    ("{iso_class: C, psd_n0_m3: 1.0e-4}", r"roughness\.iso_class: give exactly one of iso_class"),
    ("{seed: 3}", r"roughness\.iso_class: give exactly one"),
    ("{iso_class: C, spacing_m: 0}", r"roughness\.spacing_m = 0\.0 is out of range"),
    ("{iso_class: C, seed: -1}", r"roughness\.seed = -1 is out of range"),
], ids=["class", "both", "neither", "spacing", "seed"])
def test_bad_roughness_is_refused_with_one_line(tmp_path, rough, pattern):
    p = tmp_path / "r.yaml"
    p.write_text(f"name: r\nroughness: {rough}\nsegments:\n  - {{length_m: 10, curvature_start_1pm: 0, curvature_end_1pm: 0}}\n")
    with pytest.raises(ConfigError, match=pattern) as exc:
        load_road(p)
    assert str(exc.value).startswith(str(p)) and "\n" not in str(exc.value)


# ---------------------------------------------------------------------------------------- geometry
def test_elevation_is_the_integral_of_the_grade_and_the_plan_is_unchanged(mixed):
    for s in (30.0, 77.7, 120.0, 189.0):
        assert mixed.elevation_at(s) == pytest.approx(quad(mixed.grade_at, 0.0, s, limit=200)[0], abs=1e-9)
    flat = Road(RoadSpec(segments=tuple(RoadSegment(g.length_m, g.curvature_start_1pm, g.curvature_end_1pm)
                                        for g in MIXED), name="plan"))
    s = np.linspace(0.0, 190.0, 333)
    np.testing.assert_array_equal(mixed.heading_at(s), flat.heading_at(s))
    x, y, z = mixed.position(s, 0.0, roughness=False)
    xf, yf, _ = flat.position(s)
    np.testing.assert_allclose(x, xf, atol=1e-12)   # the centreline: no crown at the lane centre
    np.testing.assert_allclose(z, mixed.elevation_at(s), atol=1e-12)


@pytest.mark.parametrize("phi", [0.05, -0.2])
def test_a_point_across_a_banked_straight_is_the_offset_rotated_by_the_bank(phi):
    road = Road(RoadSpec(segments=(RoadSegment(100.0, 0.0, 0.0, bank_start_rad=phi),), name="bank"))
    x, y, z = road.position(40.0, np.array([-1.5, 0.7, 3.0]))
    np.testing.assert_allclose(y, np.array([-1.5, 0.7, 3.0]) * math.cos(phi), atol=1e-14)
    np.testing.assert_allclose(z, -np.array([-1.5, 0.7, 3.0]) * math.sin(phi), atol=1e-14)   # left lower for phi > 0
    np.testing.assert_allclose(x, 40.0, atol=1e-14)


def test_crown_falls_away_from_the_crown_line_which_is_the_left_lane_line_by_default():
    road = Road(RoadSpec(segments=(RoadSegment(50.0, 0.0, 0.0, crown_slope=0.02),), name="crown"))
    assert road.crown_line_m == 1.75
    lat = np.array([-2.0, -0.75, 0.0, 0.75, 1.75, 2.5])
    np.testing.assert_allclose(road.position(10.0, lat)[2], 0.02 * (1.75 - np.abs(lat - 1.75)), atol=1e-15)


def test_road_frame_is_orthonormal_and_its_normal_is_the_surface_normal(mixed):
    eps = 1e-6
    P = mixed.packed
    for s0, l0 in [(20.0, 0.7), (49.99, 0.3), (75.0, -1.2), (150.0, 2.5)]:
        t, la, nr = (np.asarray(v) for v in mixed.frame_at(s0))
        M = np.stack([t, la, nr])
        np.testing.assert_allclose(M @ M.T, np.eye(3), atol=1e-13)
        np.testing.assert_allclose(np.cross(t, la), nr, atol=1e-13)
        # the compiled surface point under a wheel centre and its normal against finite differences
        centre = np.asarray(mixed.position(s0, l0)) + np.array([0.01, -0.02, 0.31])
        out = P.surface_under(*centre)
        s1, l1 = out[6], out[7]

        def Pt(s, lat):
            return np.asarray(mixed.position(s, lat))
        np.testing.assert_allclose(out[:3], Pt(s1, l1), atol=1e-12)
        n_fd = np.cross((Pt(s1 + eps, l1) - Pt(s1 - eps, l1)) / (2 * eps), (Pt(s1, l1 + eps) - Pt(s1, l1 - eps)) / (2 * eps))
        np.testing.assert_allclose(out[3:6], n_fd / np.linalg.norm(n_fd), atol=2e-8)
        # the foot (one Newton step for a wheel): the centre is within 0.1 mm of the normal plane at s1
        t1 = np.asarray(mixed.frame_at(s1)[0])
        assert abs(np.dot(centre - Pt(s1, 0.0) - l1 * np.asarray(mixed.frame_at(s1)[1]), t1)) < 1e-4
        assert out[8] == (0.3 if (s1 >= 110.0 and l1 >= 0.0) else 0.9)


def test_path_curvature_is_the_tangents_turn_within_the_road_plane(mixed):
    for s0 in (30.0, 80.0, 120.0, 170.0):
        eps = 1e-4
        dt = (np.asarray(mixed.frame_at(s0 + eps)[0]) - np.asarray(mixed.frame_at(s0 - eps)[0])) / (2 * eps)
        n = math.sqrt(1.0 + mixed.grade_at(s0) ** 2)
        assert mixed.path_curvature_at(s0) == pytest.approx(dt @ np.asarray(mixed.frame_at(s0)[1]) / n, abs=1e-9)
    assert load_road("map1").path_curvature_at(100.0) == load_road("map1").curvature_at(100.0)


def test_split_friction_by_side_of_the_lane_centre():
    road = load_road("split_mu")
    assert road.friction_at(20.0, 1.0) == road.friction_at(20.0, -1.0) == 0.9
    assert road.friction_at(500.0, 0.6) == 0.9 and road.friction_at(500.0, -0.6) == 0.3
    assert road.friction_at(500.0) == 0.9
    assert not RoadSpec(segments=road.spec.segments).with_friction(0.5).has_split_friction


# ---------------------------------------------------------------------------------------- Frenet 3-D
@pytest.mark.parametrize("name", TASK_ROADS + ("mixed",))
def test_3d_frenet_errors_are_exact_in_the_lane_plane(name, mixed):
    road = mixed if name == "mixed" else load_road(name)
    tr = FrenetTracker(road)
    worst = np.zeros(6)
    for s0 in np.arange(1.0, min(road.length_m, 400.0) - 1.0, 0.37):
        l0, ep, h = 0.8 * math.sin(s0 / 13.0), 0.03 * math.cos(s0 / 7.0), 0.5
        t, le, ne = _lane_frame(road, s0, l0)
        pos = np.asarray(road.position(s0, l0, roughness=False)) + h * ne
        fwd = math.cos(ep) * t + math.sin(ep) * le
        vel = 14.0 * fwd + 0.3 * np.cross(ne, fwd)
        omega = 0.2 * ne + np.array([0.01, -0.02, 0.0])
        s, e_y, e_y_dot, e_psi, e_psi_dot, kap, vx, vy, r = tr.update_3d(pos, fwd, vel, omega)
        worst = np.maximum(worst, np.abs([s - s0, e_y - l0, e_psi - ep, vx - 14.0, vy - 0.3, r - omega @ ne]))
        assert kap == pytest.approx(road.path_curvature_at(s0), abs=1e-9)
        assert e_y_dot == pytest.approx(vy + vx * e_psi) and e_psi_dot == pytest.approx(r - vx * kap)
    assert np.all(worst < [1e-7, 1e-9, 1e-9, 1e-9, 1e-9, 1e-12]), worst


def test_3d_frenet_equals_the_plane_tracker_on_a_flat_road():
    road = load_road("map1")
    a, b = FrenetTracker(road), FrenetTracker(road)
    for s0 in np.arange(0.5, 600.0, 0.139):
        psi = road.heading_at(s0) + 0.02
        x, y, _ = road.position(s0, -0.4)
        fwd = (math.cos(psi), math.sin(psi), 0.0)
        flat = a.update(x, y, psi, 13.9, 0.2, 0.1)
        vel = (13.9 * fwd[0] - 0.2 * fwd[1], 13.9 * fwd[1] + 0.2 * fwd[0], 0.0)
        three = b.update_3d((x, y, 0.52), fwd, vel, (0.0, 0.0, 0.1))
        np.testing.assert_allclose(three[:6], flat, rtol=0, atol=1e-9)


# ---------------------------------------------------------------------------------------- roughness
def test_iso_classes_and_their_coefficients():
    assert [iso_psd_coefficient_m3(c) for c in "ABCDE"] == pytest.approx([16e-6, 64e-6, 256e-6, 1024e-6, 4096e-6])
    assert [iso_class_of(iso_psd_coefficient_m3(c)) for c in ISO_CLASSES] == list(ISO_CLASSES)
    assert iso_class_of(31e-6) == "A" and iso_class_of(33e-6) == "B" and iso_class_of(600e-6) == "D"


@pytest.mark.parametrize("iso_class", ["B", "C", "E"])
def test_roughness_has_the_iso_8608_psd_slope_and_level(iso_class):
    field = RoughnessField(RoadRoughness(iso_class=iso_class, seed=1), 1500.0)
    g0 = iso_psd_coefficient_m3(iso_class)
    slopes, levels = [], []
    for j in (12, 16, 20):     # lines 1 m apart across the lane
        n, g = profile_psd(field.height_m[j], field.spacing_m)
        sel = (n >= 0.05) & (n <= 2.0)
        p = np.polyfit(np.log10(n[sel]), np.log10(g[sel]), 1)
        slopes.append(p[0])
        levels.append(10 ** np.polyval(p, math.log10(0.1)) / g0)
    assert np.all(np.abs(np.array(slopes) + 2.0) < 0.1), slopes            # w = 2
    assert np.all((np.array(levels) > 0.7) & (np.array(levels) < 1.4)), levels   # well inside the class (0.5-2)
    # the variance is the PSD's integral over the generated band
    var = g0 * 0.1 ** 2 * (1 / 0.011 - 2 * field.spacing_m)
    assert field.height_m.var() == pytest.approx(var, rel=0.15)


def test_roughness_is_seeded_bilinear_and_part_of_the_surface():
    a = RoughnessField(RoadRoughness(iso_class="C", seed=4), 200.0)
    b = RoughnessField(RoadRoughness(iso_class="C", seed=4), 200.0)
    c = RoughnessField(RoadRoughness(iso_class="C", seed=5), 200.0)
    np.testing.assert_array_equal(a.height_m, b.height_m)
    assert not np.allclose(a.height_m, c.height_m)
    assert a.height(30.0, 0.0) == pytest.approx(a.height_m[16, 300], abs=1e-15)
    assert a.height(30.05, 0.0) == pytest.approx(0.5 * (a.height_m[16, 300] + a.height_m[16, 301]), abs=1e-15)
    road = load_road("rough")
    s = np.linspace(5.0, 50.0, 7)
    np.testing.assert_allclose(road.position(s, 0.5)[2] - road.position(s, 0.5, roughness=False)[2],
                               road.roughness.height(s, 0.5), atol=1e-12)


# ---------------------------------------------------------------------------------------- profiles
def test_design_guide_values():
    assert side_friction_factor(30 * 1.609344) == pytest.approx(0.20)
    assert side_friction_factor(50.0) == pytest.approx(0.20 - 0.04 * (50 / 1.609344 - 30) / 10)
    assert max_relative_gradient(80 * 1.609344) == pytest.approx(0.0035)
    assert vertical_curve_k_m(50.0, crest=True) == 7.0 and vertical_curve_k_m(100.0, crest=False) == 45.0
    v = 50 / 3.6
    p = ProfileParams(design_speed_kmh=50.0, max_superelevation=0.08)
    k_rmin = 9.81 * (0.08 + side_friction_factor(50.0)) / v ** 2      # AASHTO method 1: e = e_max kappa / kappa(R_min)
    assert superelevation_rate(0.5 * k_rmin, p) == pytest.approx(0.04) and superelevation_rate(-2 * k_rmin, p) == -0.08
    bal = dataclasses.replace(p, superelevation="balanced", max_superelevation=0.2)
    assert superelevation_rate(0.01, bal) == pytest.approx(v * v * 0.01 / 9.81)
    assert math.tan(banked_for(0.01, v)) == pytest.approx(v * v * 0.01 / 9.81)


@pytest.mark.parametrize("family", sorted(PROFILE_FAMILIES))
def test_profile_families_keep_the_plan_and_respect_their_limits(family):
    params = PROFILE_FAMILIES[family]
    plan = load_road("highway")     # tangents of 150-180 m: longer than any runoff
    road = Road(apply_profile(plan.spec, params, seed=3))
    s = np.linspace(0.0, road.length_m, 4001)
    np.testing.assert_allclose(road.curvature_at(s), plan.curvature_at(s), atol=1e-12)
    np.testing.assert_allclose(road.heading_at(s), plan.heading_at(s), atol=1e-12)
    assert road.length_m == pytest.approx(plan.length_m, abs=1e-9)
    assert np.abs(road.grade_at(s)).max() <= params.max_grade + 1e-12
    lane = np.tan(road.bank_at(s) - np.arctan(road.crown_at(s)))      # the car lane's own cross slope
    assert np.abs(lane).max() <= params.max_superelevation + 1e-9
    assert np.median(lane[plan.curvature_at(s) == 0.0]) == pytest.approx(-params.crown_slope, abs=1e-9)
    # the cross slope turns no faster than the maximum relative gradient over the 3.5 m to the crown line
    rate = max_relative_gradient(params.design_speed_kmh) / 3.5
    assert np.all(np.abs(np.diff(lane)) <= rate * (s[1] - s[0]) * 1.01)
    assert np.all(np.abs(np.diff(road.grade_at(s))) < 0.01)     # grades change on vertical curves, no breaks
    assert road.spec.roughness.iso_class == params.roughness_class
    again = apply_profile(plan.spec, params, seed=3)
    assert again == road.spec and apply_profile(plan.spec, params, seed=4) != road.spec


@pytest.mark.parametrize("name", SHIPPED_3D)
def test_task_roads_are_the_documented_profiles(name):
    spec, header = task_road_specs()[name]
    ship = load_road_spec(ROAD_DIR / f"{name}.yaml")
    assert (ROAD_DIR / f"{name}.yaml").read_text().startswith("# " + header.splitlines()[0])
    assert len(ship.segments) == len(spec.segments) and ship.roughness == spec.roughness
    for a, b in zip(ship.segments, spec.segments):
        for f in dataclasses.fields(a):
            va, vb = getattr(a, f.name), getattr(b, f.name)
            assert va == vb if not isinstance(va, float) else va == pytest.approx(vb, abs=1e-6), f.name   # 10 digits in the file


def test_task_roads_have_their_characters():
    v = 50 / 3.6
    banked = load_road("banked")
    k = banked.curvature_at(np.array([100.0, 420.0, 850.0]))
    np.testing.assert_allclose(np.tan(banked.bank_at(np.array([100.0, 420.0, 850.0]))), np.array(
        [superelevation_rate(x, ProfileParams(crown_slope=0.0)) for x in k]), atol=1e-9)
    assert 0.02 < np.tan(banked.bank_at(850.0)) * -1 < 0.05 and np.tan(v * v * 0.008 / 9.81) > 0.1
    crown = load_road("crown")
    assert {g.crown_slope for g in crown.spec.segments} == {0.02} and crown.bank_at(300.0) == 0.0
    s = np.linspace(0, 1389, 5000)
    assert np.mean(crown.curvature_at(s) == 0.0) > 0.75
    hilly = load_road("hilly")
    assert np.abs(hilly.grade_at(s)).max() == pytest.approx(0.06)
    assert np.mean(np.abs(hilly.grade_at(s)) > 0.059) > 0.4
    assert load_road("rough").spec.roughness.iso_class == "C"


# ---------------------------------------------------------------------------------------- CLI
def test_cli_road_json_reports_the_third_dimension(capsys):
    assert main(["road", "hilly", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["grade_abs_max"] == pytest.approx(0.06) and res["elevation_range_m"] > 10.0
    assert res["bank_abs_max_rad"] == 0.0 and res["roughness_class"] is None and not res["is_flat"]
    assert main(["road", "rough", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["roughness_class"] == "C" and res["roughness_psd_n0_m3"] == pytest.approx(256e-6)
    assert main(["road", "banked", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["bank_abs_max_rad"] == pytest.approx(math.atan(superelevation_rate(0.008, ProfileParams())), abs=1e-9)
    assert main(["road", "map2", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["is_flat"] and res["elevation_range_m"] == 0.0 and res["grade_abs_max"] == 0.0


def test_cli_road_text_and_plot_of_a_3d_road(tmp_path, capsys):
    out = tmp_path / "banked.png"
    assert main(["road", "banked", "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert "max|bank| 0.0456 rad" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------------------------- visuals
def test_3d_visuals_lie_on_the_surface_with_the_lines_above_the_asphalt():
    import mujoco
    from neurodob.road.visual import add_road_to_spec

    road = Road(RoadSpec(segments=MIXED, name="mixed"))
    spec = mujoco.MjSpec()
    names = add_road_to_spec(spec, road, center_line=True)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    assert {"road_asphalt_0", "road_line_left_0", "road_verge_left_0", "road_verge_right_0"} <= set(names)
    for g in names:
        assert model.geom(g).contype[0] == 0 and model.geom(g).conaffinity[0] == 0

    def verts(name):
        g = model.geom(name)
        mid = g.dataid[0]
        v = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
        return v @ data.geom_xmat[g.id].reshape(3, 3).T + data.geom_xpos[g.id]

    s = np.linspace(0.0, road.length_m, int(np.ceil(road.length_m / 0.5)) + 1)   # a cross section every 0.5 m
    # columns right to left: edges, lane lines and crown line (1.75 m: the left lane line)
    for name, cols, lift in (("road_asphalt_0", [-2.25, -1.75, 1.75, 2.25], 0.002),
                             ("road_line_left_0", [1.69, 1.75, 1.81], 0.005),
                             ("road_line_right_0", [-1.81, -1.75, -1.69], 0.005)):
        ss, ll = np.repeat(s, len(cols)), np.tile(cols, len(s))
        want = np.column_stack(road.position(ss, ll)) + lift * np.asarray(road.frame_at(ss)[2])
        np.testing.assert_allclose(verts(name), want, atol=2e-5)   # MuJoCo stores mesh vertices in float32


def test_i25_surface_under_a_road_that_passes_over_itself_is_the_near_level():
    """A 1 km-radius loop climbing 1 %: after one turn (6283 m) the road is 63 m above its start. The foot
    point under a point just above the start is the start's surface, not the level above (the nearest
    node was searched in plan alone)."""
    from neurodob.road.geometry import Road, RoadSegment, RoadSpec

    road = Road(RoadSpec(segments=(RoadSegment(7000.0, -0.001, -0.001, grade_start=0.01),), name="loop"))
    for s in [*np.arange(0.0, 700.0, 3.7), 6290.0]:   # the plan-only search gave s = 6283 m and up for 0.7-700 m
        for lat in (-0.8, 0.0, 0.8):
            x, y, z = road.position(s, lat)
            out = road.packed.surface_under(x, y, z + 0.3)   # 0.3 m up: the normal is tilted 1 %, the foot 3 mm on
            assert abs(out[6] - s) < 0.01 and abs(out[7] - lat) < 0.01 and abs(out[2] - z) < 0.01, (s, lat, out[6])


def test_the_wheels_start_on_the_near_level_of_a_road_that_passes_over_itself():
    """The same loop (7 km, 1 km radius, climbing 1 %): the contact's first foot-point search was in plan only,
    so the wheels started on the level 63 m above and a 1 s run ended 20 m/s off its set speed. In 3-D they
    start under the car: the car drives on at its set speed."""
    from neurodob.controllers import make_controller
    from neurodob.road.geometry import Road, RoadSegment, RoadSpec
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    road = Road(RoadSpec(segments=(RoadSegment(7000.0, -0.001, -0.001, grade_start=0.01),), name="loop"))
    traj = rollout(make_controller("lqr", plant=cfg), plant=Plant(cfg, road), duration_s=1.0, seed=0, record_qpos=False)
    from neurodob import signals as S

    assert traj.info["termination"] == "time_limit"
    assert abs(traj.obs[-1, S.SPEED] - cfg.speed.speed_mps) < 0.5 and np.max(np.abs(traj.e_y_m)) < 0.05
