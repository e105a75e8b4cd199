"""Budgets for valid but huge inputs (issue 25, class "budget"): tagged i25-budget-*.

A valid road file of a few kB can describe 200 km with an ISO roughness field: its tables are estimated
from the file (:func:`neurodob.road.geometry.road_table_bytes`) and refused past ``NEURODOB_MAX_ROAD_MB``
before anything is built; what is built is bounded (the visual meshes, the tracker's tables); a road has
at most 20 000 segments, a sweep at most 100 000 runs. Memory is measured in fresh processes (VmHWM).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hostile import assert_refused, cli, snapshot

ROOT = Path(__file__).resolve().parent.parent
MIB = 1 << 20


def _road_file(path: Path, n: int = 20, length_m: float = 10_000.0, roughness: str | None = None) -> Path:
    """``n`` segments of ``length_m`` (alternating gentle arcs), optionally with ``roughness: {...}``."""
    segs = "".join(f"  - {{length_m: {length_m:g}, curvature_start_1pm: {k:g}, curvature_end_1pm: {k:g}}}\n"
                   for k in (0.001 * (-1) ** i for i in range(n)))
    path.write_text(f"name: {path.stem}\n" + (f"roughness: {roughness}\n" if roughness else "") + "segments:\n" + segs)
    return path


def _fresh(code: str, *args, env=None) -> dict:
    """Run ``code`` in a fresh interpreter; it prints one JSON object; VmHWM [MiB] is added as ``peak_mb``."""
    code += ("\nimport json as _j\n_h = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0]\n"
             "OUT['peak_mb'] = int(_h.split()[1]) / 1024\nprint(_j.dumps(OUT))\n")
    proc = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1",
                               **(env or {})}, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_i25_budget_a_200km_rough_road_is_refused_before_it_is_built(tmp_path):
    """The issue's road (1.6 kB: 20 x 10 km with ISO class C) peaked at 13.8 GB in evaluate and 5.4 GB in
    `road`; now one line naming the file, the counts, the estimate and the budget, in milliseconds."""
    f = _road_file(tmp_path / "rough200.yaml", roughness="{iso_class: C, seed: 3}")
    assert f.stat().st_size < 4000
    out = _fresh("import sys, time\nfrom neurodob.road.geometry import load_road\nfrom neurodob.errors import ConfigError\n"
                 "t = time.perf_counter()\ntry:\n    load_road(sys.argv[1]); msg = None\n"
                 "except ConfigError as e:\n    msg = str(e)\nOUT = {'wall_s': time.perf_counter() - t, 'msg': msg}\n", f)
    assert out["msg"] is not None and out["wall_s"] < 1.0 and out["peak_mb"] < 150, out
    for command in (["road", f, "--json"], ["evaluate", "--road", f, "--controller", "lqr", "--duration", "1"]):
        before = snapshot(tmp_path)
        msg = assert_refused(cli(command), str(f), "segments", "2000001 grid nodes", "66000033 roughness nodes",
                             "MiB", "NEURODOB_MAX_ROAD_MB", before=before, root=tmp_path)
        assert "budget is 1024 MiB" in msg


def test_i25_budget_the_road_budget_is_an_environment_variable(tmp_path, monkeypatch):
    f = _road_file(tmp_path / "r.yaml", n=2, length_m=500.0)
    assert cli(["road", f, "--json"]).rc == 0
    monkeypatch.setenv("NEURODOB_MAX_ROAD_MB", "2")   # a 1 km road's tables are about 4 MiB
    assert_refused(cli(["road", f, "--json"]), str(f), "about 4 MiB", "budget is 2 MiB", "NEURODOB_MAX_ROAD_MB")
    monkeypatch.setenv("NEURODOB_MAX_ROAD_MB", "lots")
    assert_refused(cli(["road", f, "--json"]), "NEURODOB_MAX_ROAD_MB", "'lots'")


@pytest.mark.parametrize("kind", ["flat-20km", "rough-1km"])
def test_i25_budget_the_estimate_bounds_what_a_road_costs(tmp_path, kind):
    """The estimate is an upper bound of the peak a road's tables add (grid, packed arrays, tracker), and
    not a wild one (at least a third of it is real)."""
    f = (_road_file(tmp_path / "r.yaml", n=2, length_m=10_000.0) if kind == "flat-20km"
         else _road_file(tmp_path / "r.yaml", n=2, length_m=500.0, roughness="{iso_class: C}"))
    out = _fresh("import sys\nfrom neurodob.road import surface\nfrom neurodob.road.geometry import FrenetTracker, "
                 "load_road_spec, road_table_bytes, Road\n"
                 "base = int([ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0].split()[1]) * 1024\n"
                 "spec = load_road_spec(sys.argv[1])\nroad = Road(spec)\nroad.packed\nt = FrenetTracker(road)\n"
                 "OUT = {'estimate': road_table_bytes(spec), 'base': base}\n", f)
    used = out["peak_mb"] * MIB - out["base"]
    assert out["estimate"] / 3 < used <= out["estimate"], (used / MIB, out["estimate"] / MIB)


def test_i25_budget_a_1s_evaluate_on_a_200km_road_costs_a_bounded_amount(tmp_path):
    """No roughness: 2.67 GB peak before (the visual meshes of 400 000 cross sections and the tracker's
    lists), 0.94 GB with the bounds, 0.42 GB since evaluate builds only the road's head a 1 s run can reach
    (load_road(reach_m=...)); the metrics are the same to the digit as before the bounds."""
    f = _road_file(tmp_path / "flat200.yaml")
    out = _fresh("import sys, io, contextlib, json\nfrom neurodob.cli import main\nbuf = io.StringIO()\n"
                 "with contextlib.redirect_stdout(buf):\n"
                 "    rc = main(['evaluate', '--road', sys.argv[1], '--controller', 'lqr', '--duration', '1', '--json'])\n"
                 "OUT = {'rc': rc, 'res': json.loads(buf.getvalue())}\n", f)
    assert out["rc"] == 0 and out["peak_mb"] < 700, out["peak_mb"]
    assert out["res"]["termination"] == "time_limit" and np.isfinite(out["res"]["rmse_e_y_m"])


def test_i25_budget_visual_meshes_are_bounded_and_the_built_in_roads_unchanged():
    import mujoco

    from neurodob.road.geometry import RoadSegment, RoadSpec, Road, load_road
    from neurodob.road.visual import MAX_VISUAL_VERTICES, add_road_to_spec

    def vertices(road):
        spec = mujoco.MjSpec()
        add_road_to_spec(spec, road)
        return sum(len(m.uservert) // 3 for m in spec.meshes)

    long = Road(RoadSpec(segments=(RoadSegment(10_000.0, 0.001, 0.001),) * 3, name="long"))
    assert vertices(long) <= MAX_VISUAL_VERTICES + 100   # the chunks share their boundary sections
    road = load_road("map1")
    assert vertices(road) == 6 * (int(np.ceil(road.length_m / 0.5)) + 1 + 1)   # 0.5 m sections, 6 columns, a seam


def test_i25_budget_the_tracker_without_lists_is_the_tracker_with_them(monkeypatch):
    """Past 20 km the tracker looks curvature up with a compiled search on the grid instead of Python lists
    (96 bytes a node): the same numbers, to the bit."""
    from neurodob.road import geometry
    from neurodob.road.geometry import FrenetTracker, load_road

    road = load_road("map3")
    with_lists = FrenetTracker(road)
    monkeypatch.setattr(geometry, "_LIST_NODES_MAX", 0)
    without = FrenetTracker(road)
    assert with_lists._S is not None and without._S is None
    for s in np.r_[np.random.default_rng(0).uniform(-5.0, road.length_m + 5.0, 3000), road.s_m[:40], road.s_m[-3:]]:
        with_lists.reset(s)
        without.reset(s)
        assert with_lists._i == without._i
        for d in (0.0, 7.3, 40.0):
            assert with_lists.curvature_ahead(d) == without.curvature_ahead(d)


def test_i25_budget_the_roughness_field_is_the_plain_expression():
    """The field is built in place now (peak 64 bytes a node); the numbers are the plain expressions'."""
    import math

    from neurodob.road.roughness import RoadRoughness, RoughnessField, iso_psd_m3
    from neurodob.seeding import seed_sequence

    p = RoadRoughness(iso_class="D", seed=4, waviness=2.4)
    field = RoughnessField(p, 333.3)
    n_s, n_l = field.n_s, field.n_l
    m_s, m_l = n_s + (n_s % 2), 2 * n_l
    rng = np.random.default_rng(seed_sequence(p.seed))
    n = np.arange(m_s // 2 + 1) / (m_s * p.spacing_m)
    m = np.fft.fftfreq(m_l, p.lateral_spacing_m)
    band = (n >= p.min_frequency_cpm) & (np.arange(len(n)) < m_s // 2)
    nn = np.where(band, n, 1.0)
    weight = (nn[None, :] ** 2 + m[:, None] ** 2) ** (-(p.waviness + 1.0) / 2.0)
    weight /= weight.sum(axis=0, keepdims=True)
    amp = np.sqrt(2.0 * iso_psd_m3(nn, p.coefficient_m3, p.waviness) / (m_s * p.spacing_m) * weight) * band[None, :]
    phase = rng.uniform(0.0, 2.0 * math.pi, size=amp.shape)
    z = np.fft.irfft2(0.5 * m_s * m_l * amp * np.exp(1j * phase), s=(m_l, m_s))[:n_l, :n_s]
    assert np.allclose(field.height_m, z, rtol=0, atol=1e-15 * np.abs(z).max())


def test_i25_budget_a_road_of_too_many_segments_is_refused_by_count(tmp_path):
    """Over 20 000 segments: refused by count before they are built; written with aliases (a 2.7 MB file
    of 380 000 segments) the YAML reader's node limit says so plainly (it called this 'an alias bomb?')."""
    many = tmp_path / "many.yaml"
    many.write_text("name: many\nsegments:\n" + "  - {length_m: 1, curvature_start_1pm: 0, curvature_end_1pm: 0}\n" * 20_001)
    assert_refused(cli(["road", many, "--json"]), str(many), "segments", "20001 segments", "at most 20000")
    aliased = tmp_path / "aliased.yaml"
    aliased.write_text("name: many\nsegments:\n  - &s {length_m: 0.5, curvature_start_1pm: 0, curvature_end_1pm: 0}\n"
                       + "  - *s\n" * 380_000)
    msg = assert_refused(cli(["road", aliased, "--json"]), str(aliased), "more than 2000000 nodes", "aliases",
                         "at most 2000000 nodes")
    assert "bomb" not in msg


def test_i25_budget_a_sweep_of_a_million_runs_is_refused_by_count(tmp_path):
    """The plan is counted from its axes before it is expanded (a million runs planned for over 60 s)."""
    from neurodob.errors import ConfigError
    from neurodob.experiments import sweep as sw

    f = tmp_path / "big.yaml"
    f.write_text("name: big\nroads: [map1]\ncontrollers: [lqr]\nduration_s: 1\n"
                 f"seeds: [{', '.join(map(str, range(1000)))}]\nspeeds_kmh: [{', '.join(str(40 + 0.1 * i) for i in range(1000))}]\n")
    cfg = sw.load_sweep_config(f)
    with pytest.raises(ConfigError, match="1000000 runs; allowed at most 100000"):
        sw.expand(cfg)
    f.write_text("name: big\nroads: [map1]\ncontrollers: [lqr]\nduration_s: 1\n"
                 f"seeds: [{', '.join(map(str, range(1001)))}]\nspeeds_kmh: [{', '.join(str(40 + i) for i in range(100))}]\n")
    assert_refused(cli(["sweep", f, "--out", tmp_path / "out", "--executor", "serial", "--quiet"]), str(f),
                   "100100 runs", "at most 100000")
    assert not (tmp_path / "out").exists()   # refused before the folder, its config copy or its lock exist


def test_i25_budget_the_head_of_a_road_is_the_road_to_the_bit():
    """``road_head``: the whole segments a run can reach; its grid is the full road's prefix, bit for bit."""
    from neurodob.road.geometry import Road, load_road, road_head

    full = load_road("map1")
    head = Road(road_head(full, 300.0))
    n = len(head.s_m)
    assert 300.0 <= head.length_m < full.length_m and len(head.spec.segments) < len(full.spec.segments)
    for name in ("s_m", "x_m", "y_m", "psi_rad", "curvature_1pm", "z_m"):
        assert np.array_equal(getattr(head, name), getattr(full, name)[:n]), name
    s = np.linspace(0.0, head.length_m - 1e-6, 777)
    assert all(np.array_equal(a, b) for a, b in zip(head.position(s, 0.7), full.position(s, 0.7)))
    assert road_head(full, 1e6) is full.spec and road_head(load_road("rough"), 10.0) is load_road("rough").spec
