"""Road geometry, road files, a seeded road generator, built-in maps and the Frenet tracker.

A road is a chain of segments whose curvature varies linearly with arc length (a straight, a
circular arc or a clothoid). It starts at (0, 0, 0) heading +x. Curvature is left positive [1/m].

Road files (YAML), read by a strict loader that names the file and the field on any error::

    name: example
    lane_width_m: 3.5        # optional
    friction: 0.9            # optional road friction coefficient
    roughness: {iso_class: C, seed: 3}     # optional, ISO 8608 (neurodob.road.roughness)
    segments:
      - {length_m: 60, curvature_start_1pm: 0.0, curvature_end_1pm: 0.0, crown_slope: 0.02}
      - {length_m: 40, curvature_start_1pm: 0.0, curvature_end_1pm: 0.01, bank_start_rad: 0.0,
         bank_end_rad: 0.06, grade_start: 0.0, grade_end: 0.04}
      - {length_m: 80, curvature_start_1pm: 0.01, curvature_end_1pm: 0.01, bank_start_rad: 0.06,
         grade_start: 0.04, friction: 0.4, friction_left: 0.2}

Third dimension (all optional, 0 or off by default, so flat roads stay exactly as they were):

* ``bank_start_rad`` / ``bank_end_rad`` (end defaults to start): superelevation, linear in s on the
  segment; positive banks *into a left curve* (the left edge lower). ``|bank| <= 0.6`` rad.
* ``grade_start`` / ``grade_end`` (end defaults to start): dimensionless dz/ds, linear in s (a
  segment with a grade change is a parabolic vertical curve); positive uphill. ``|grade| <= 0.35``.
* ``crown_slope``: cross slope of each half of the roadway, falling away from the crown line
  (``|crown_slope| <= 0.1``; negative: an inverted crown). The crown line lies ``crown_line_m`` to
  the left of the lane centre the car follows (road-wide; default half a lane width: the car drives
  the right lane of a two-lane road whose crown is its left lane line, so it sits on a constant
  cross slope falling to the right).
* ``friction_left`` / ``friction_right``: split mu, the friction left and right of the lane centre
  on that segment (default: the segment's ``friction``, else the road's).
* ``roughness`` (road-wide): :class:`~neurodob.road.roughness.RoadRoughness`.

Geometry is integrated exactly per segment: closed form for straights and arcs, Fresnel integrals
(``scipy.special.fresnel``) for clothoids, onto a dense grid with spacing <= 0.1 m whose nodes
include every segment boundary. Between grid nodes the heading is the exact quadratic
``psi_i + kappa_i u + dkappa_i u^2 / 2`` and positions come from a Simpson rule on it (error far
below a micrometre), so :meth:`Road.position` is exact to numerical precision at any ``s``.

3-D geometry (exact, no further approximation). The arc length ``s`` is the *station*: arc length
of the centreline's horizontal projection (highway stationing), so the plan view of a road does
not change when it gains grade or bank. The elevation is the integral of the grade,
``z(s) = z_i + g_i u + dg u^2 / 2`` per grid interval. At station s, with the plan heading psi,
grade g, bank phi and ``N = sqrt(1 + g^2)``:

* tangent ``t = (cos psi, sin psi, g) / N``; horizontal left normal ``n = (-sin psi, cos psi, 0)``;
  ``b = t x n = (-g cos psi, -g sin psi, 1) / N`` (up, perpendicular to t);
* the road's lateral axis (left) ``lat = n cos phi - b sin phi`` and normal ``nrm = b cos phi + n sin phi``
  (``t, lat, nrm`` right-handed and orthonormal; the road plane is spanned by ``t`` and ``lat``);
* the surface point at lateral offset l is ``P(s, l) = c(s) + l lat + (h_crown(l) + h_rough(s, l)) nrm``
  with ``h_crown(l) = crown (|l_c| - |l - l_c|)`` (l_c the crown line; 0 on the lane centre) and the
  roughness height ``h_rough``. :meth:`Road.position` returns it.

Sign convention (the Frenet errors): ``e_y > 0`` when the car is to the LEFT of the centreline
(along the left normal ``(-sin psi_road, cos psi_road)``). On a left-turning circle of radius R
(centre on the left) a car at radius r from the centre has ``e_y = R - r``: outside the circle
(r > R) it is to the right of the centreline and ``e_y = -(r - R) < 0``. On 3-D roads the errors
are lane-relative: ``e_y`` is measured in the road plane (the lateral coordinate of the foot of the
point on the lane surface), ``e_psi`` against the road heading in that plane
(:meth:`FrenetTracker.update_3d`).
"""
from __future__ import annotations

import bisect
import dataclasses
import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
import numpy as np

from neurodob.config import DATA_DIR, Checked, bounded, check_range, load_config_file, resolve_named_file
from neurodob.io import atomic_write
from neurodob.errors import ConfigError
from neurodob.road.roughness import RoadRoughness, RoughnessField
from neurodob.seeding import seed_sequence

__all__ = [
    "ROAD_DIR", "RoadSegment", "RoadSpec", "RoadRoughness", "Road", "FrenetTracker", "RoadGeneratorParams",
    "load_road", "load_road_spec", "builtin_road_names", "generate_road", "generate_road_spec",
    "straight_road", "circle_road", "road_spec_to_yaml", "save_road_spec", "wrap_angle", "MAX_ROAD_SEGMENTS",
    "ROAD_BUDGET", "road_grid_nodes", "road_table_bytes", "check_road_budget", "road_head",
]

ROAD_DIR = DATA_DIR / "roads"
DS_MAX_M = 0.1                      # dense grid spacing bound [m]
MAX_ABS_CURVATURE_1PM = 1.0         # loader limit on |kappa| (radius >= 1 m) [1/m]
MAX_ROAD_LENGTH_M = 200_000.0       # loader limit on the total length [m]
MAX_ROAD_SEGMENTS = 20_000          # loader limit on the number of segments (20 000 take ~5 s to read and build)
ROAD_BUDGET = (1024, "NEURODOB_MAX_ROAD_MB")   # the road's tables (grid, packed arrays, roughness) [MiB]
# bytes per grid node of the road's tables, measured (tests/test_budgets.py): the Road's arrays while they are
# built and after, the packed arrays of the compiled code, the tracker's lists and the copies a controller
# or a speed profile takes
_BYTES_PER_NODE = 450
# bytes per roughness grid node at the peak of its generation (the FFT's spectrum and output, the field and
# its packed copy)
_BYTES_PER_ROUGHNESS_NODE = 64
MAX_ABS_BANK_RAD = 0.6              # loader limit on |bank| (34 deg: steeper than banked test tracks' 33) [rad]
MAX_ABS_GRADE = 0.35                # loader limit on |grade| (35 %: the steepest public streets)
MAX_ABS_CROWN = 0.1                 # loader limit on |crown_slope| (10 %; paved roads use 1.5-2.5 %)
_FRESNEL_U_MAX = 30.0               # beyond this the Fresnel form loses digits to cancellation
_LIST_NODES_MAX = 200_001           # the tracker keeps Python lists of the grid up to this many nodes (20 km)
_END_TOL_M = 1e-6                   # the tracker reports `done` within this of the end [m]
_FRESNEL_SCALE_MAX_M = 1.0e4        # sqrt(pi/|dkappa|) bound for the same reason [m]


def wrap_angle(a: float) -> float:
    """Wrap an angle [rad] into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# ----------------------------------------------------------------------------------------------
# Road files
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RoadSegment(Checked):
    """One segment: curvature linear in arc length from ``curvature_start_1pm`` to ``curvature_end_1pm``.

    ``friction`` (road-tyre coefficient mu, optional) overrides the road's friction on this segment;
    ``friction_left`` / ``friction_right`` override it left / right of the lane centre (split mu).
    ``bank_start_rad`` -> ``bank_end_rad`` [rad] (positive: left edge lower) and ``grade_start`` ->
    ``grade_end`` (dz/ds, positive uphill) vary linearly along the segment (an omitted end equals the
    start); ``crown_slope`` is the cross slope of each roadway half away from the crown line.
    """

    length_m: float = bounded(lo=0.0, hi=10000.0, lo_open=True)
    curvature_start_1pm: float = bounded(lo=-MAX_ABS_CURVATURE_1PM, hi=MAX_ABS_CURVATURE_1PM)
    curvature_end_1pm: float = bounded(lo=-MAX_ABS_CURVATURE_1PM, hi=MAX_ABS_CURVATURE_1PM)
    friction: float | None = bounded(None, 0.05, 1.5)
    bank_start_rad: float = bounded(0.0, -MAX_ABS_BANK_RAD, MAX_ABS_BANK_RAD)
    bank_end_rad: float | None = bounded(None, -MAX_ABS_BANK_RAD, MAX_ABS_BANK_RAD)
    grade_start: float = bounded(0.0, -MAX_ABS_GRADE, MAX_ABS_GRADE)
    grade_end: float | None = bounded(None, -MAX_ABS_GRADE, MAX_ABS_GRADE)
    crown_slope: float = bounded(0.0, -MAX_ABS_CROWN, MAX_ABS_CROWN)
    friction_left: float | None = bounded(None, 0.05, 1.5)
    friction_right: float | None = bounded(None, 0.05, 1.5)

    def _check(self):
        # an omitted end equals the start (a constant profile); the start is already range-checked
        if self.bank_end_rad is None:
            object.__setattr__(self, "bank_end_rad", self.bank_start_rad)
        if self.grade_end is None:
            object.__setattr__(self, "grade_end", self.grade_start)

    @property
    def curvature_rate_1pm2(self) -> float:
        """d kappa / d s on this segment [1/m^2]."""
        return (self.curvature_end_1pm - self.curvature_start_1pm) / self.length_m

    @property
    def is_flat(self) -> bool:
        """No bank, grade or crown on this segment."""
        return (self.bank_start_rad == 0.0 and self.bank_end_rad == 0.0 and self.grade_start == 0.0
                and self.grade_end == 0.0 and self.crown_slope == 0.0)


@dataclass(frozen=True)
class RoadSpec(Checked):
    """A road file's content: ``name``, ``segments``, ``lane_width_m`` [m], ``friction`` (mu),
    ``roughness`` (ISO 8608, optional) and ``crown_line_m`` [m] (lateral position of the crown line
    from the lane centre, left positive; default half a lane width)."""

    segments: tuple[RoadSegment, ...]
    name: str = "road"
    lane_width_m: float = bounded(3.5, 1.5, 10.0)
    friction: float = bounded(0.9, 0.05, 1.5)
    roughness: RoadRoughness | None = None
    crown_line_m: float | None = bounded(None, -20.0, 20.0)

    def __post_init__(self):
        if not isinstance(self.segments, tuple):
            object.__setattr__(self, "segments", tuple(self.segments))
        super().__post_init__()

    def _check(self):
        if len(self.segments) == 0:
            raise ConfigError("empty; a road needs at least one segment", field="segments")
        if len(self.segments) > MAX_ROAD_SEGMENTS:
            raise ConfigError(f"{len(self.segments)} segments is out of range; allowed at most {MAX_ROAD_SEGMENTS}",
                              field="segments")
        total = sum(seg.length_m for seg in self.segments)
        if total > MAX_ROAD_LENGTH_M:
            raise ConfigError(f"total length {total:g} m is out of range; allowed (0, {MAX_ROAD_LENGTH_M:g}]",
                              field="segments")

    def with_friction(self, friction: float, name: str | None = None) -> "RoadSpec":
        """The same road on a uniform surface ``friction`` (mu): per-segment overrides (split mu included) are dropped."""
        import dataclasses

        return dataclasses.replace(self, name=name or f"{self.name}_mu{friction:g}", friction=friction,
                                   segments=tuple(dataclasses.replace(s, friction=None, friction_left=None,
                                                                      friction_right=None)
                                                  for s in self.segments))

    @property
    def length_m(self) -> float:
        """Total length [m]."""
        return float(sum(seg.length_m for seg in self.segments))

    @property
    def crown_line(self) -> float:
        """Lateral position of the crown line from the lane centre [m] (left positive)."""
        return 0.5 * self.lane_width_m if self.crown_line_m is None else float(self.crown_line_m)

    @property
    def is_flat(self) -> bool:
        """No bank, grade, crown or roughness anywhere: the road is the plane z = 0."""
        return self.roughness is None and all(seg.is_flat for seg in self.segments)

    @property
    def has_split_friction(self) -> bool:
        """Some segment has a different friction left and right of the lane centre."""
        return any(seg.friction_left is not None or seg.friction_right is not None for seg in self.segments)


def load_road_spec(path: str | os.PathLike) -> RoadSpec:
    """Read a road YAML file (strict: unknown keys, missing keys, bad values name file and field)."""
    p = Path(path)

    def prepare(d):
        segs = d.get("segments")
        if isinstance(segs, list) and len(segs) > MAX_ROAD_SEGMENTS:   # counted before each one is built
            raise ConfigError(f"{len(segs)} segments is out of range; allowed at most {MAX_ROAD_SEGMENTS}",
                              field="segments")
        return {"name": p.stem, **d}

    return load_config_file(RoadSpec, p, "road", prepare=prepare, empty_hint="; needs a 'segments' list")


def road_grid_nodes(spec: RoadSpec, ds_max_m: float = DS_MAX_M) -> int:
    """The number of nodes of the road's dense grid (:class:`Road`), counted without building it."""
    return 1 + sum(max(1, math.ceil(float(seg.length_m) / ds_max_m - 1e-9)) for seg in spec.segments)


def road_table_bytes(spec: RoadSpec, ds_max_m: float = DS_MAX_M) -> int:
    """An upper estimate of the memory [bytes] of the road's tables: the dense grid (with the packed arrays
    of the compiled code and the tracker's) and the roughness field at the peak of its generation."""
    total = road_grid_nodes(spec, ds_max_m) * _BYTES_PER_NODE
    if spec.roughness is not None:
        total += RoughnessField.grid_nodes(spec.roughness, spec.length_m) * _BYTES_PER_ROUGHNESS_NODE
    return int(total)


def check_road_budget(spec: RoadSpec, ds_max_m: float = DS_MAX_M) -> None:
    """Refuse (one :class:`ConfigError` line) a road whose tables would exceed the road budget
    (``NEURODOB_MAX_ROAD_MB``, default 1024 MiB), before anything is built."""
    from neurodob.config import MiB, budget_bytes, budget_hint

    need, limit = road_table_bytes(spec, ds_max_m), budget_bytes(ROAD_BUDGET)
    if need <= limit:
        return
    what = f"{road_grid_nodes(spec, ds_max_m)} grid nodes over {spec.length_m:g} m"
    if spec.roughness is not None:
        what += f" and {RoughnessField.grid_nodes(spec.roughness, spec.length_m)} roughness nodes"
    raise ConfigError(f"the road's tables ({what}) would take about {need / MiB:.0f} MiB; "
                      f"{budget_hint(ROAD_BUDGET)}", field="segments")


def road_spec_to_yaml(spec: RoadSpec, header: str = "") -> str:
    """The road file text for ``spec`` (one flow-style line per segment, readable by :func:`load_road_spec`).

    Fields at their defaults are left out, so a flat road's file is what it always was."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    lines += [f"name: {spec.name}", f"lane_width_m: {spec.lane_width_m:g}", f"friction: {spec.friction:g}"]
    if spec.crown_line_m is not None:
        lines.append(f"crown_line_m: {spec.crown_line_m:.10g}")
    if spec.roughness is not None:
        import dataclasses

        r = spec.roughness
        items = [f"{f.name}: {getattr(r, f.name)!s}" if f.name == "iso_class" else f"{f.name}: {getattr(r, f.name):.10g}"
                 for f in dataclasses.fields(r) if getattr(r, f.name) != f.default]
        lines.append(f"roughness: {{{', '.join(items)}}}")
    lines.append("segments:")
    for seg in spec.segments:
        item = (f"length_m: {seg.length_m:.10g}, curvature_start_1pm: {seg.curvature_start_1pm:.10g}, "
                f"curvature_end_1pm: {seg.curvature_end_1pm:.10g}")
        if seg.friction is not None:
            item += f", friction: {seg.friction:g}"
        if seg.bank_start_rad != 0.0 or seg.bank_end_rad != 0.0:
            item += f", bank_start_rad: {seg.bank_start_rad:.10g}, bank_end_rad: {seg.bank_end_rad:.10g}"
        if seg.grade_start != 0.0 or seg.grade_end != 0.0:
            item += f", grade_start: {seg.grade_start:.10g}, grade_end: {seg.grade_end:.10g}"
        if seg.crown_slope != 0.0:
            item += f", crown_slope: {seg.crown_slope:.10g}"
        for key in ("friction_left", "friction_right"):
            if getattr(seg, key) is not None:
                item += f", {key}: {getattr(seg, key):g}"
        lines.append(f"  - {{{item}}}")
    return "\n".join(lines) + "\n"


def save_road_spec(spec: RoadSpec, path: str | os.PathLike, header: str = "") -> Path:
    """Write ``spec`` as a road YAML file, atomically."""
    text = road_spec_to_yaml(spec, header).encode("utf-8")
    return atomic_write(path, lambda fh: fh.write(text))


# ----------------------------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------------------------
def _segment_positions(x0: float, y0: float, psi0: float, k0: float, c: float,
                       u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact centreline positions at arc lengths ``u`` [m] from a segment start.

    ``psi(u) = psi0 + k0 u + c u^2 / 2``. Closed form for arcs and straights (``c == 0``), Fresnel
    integrals for clothoids, and a composite Gauss-Legendre rule (exact to rounding here) for the
    nearly-arc clothoids where the Fresnel form would cancel digits.
    """
    if c == 0.0:
        chord = u * np.sinc(k0 * u / (2.0 * np.pi))          # 2 sin(k0 u / 2) / k0, stable at k0 -> 0
        ang = psi0 + 0.5 * k0 * u
        return x0 + chord * np.cos(ang), y0 + chord * np.sin(ang)
    ac = abs(c)
    sigma = 1.0 if c > 0 else -1.0
    scale = math.sqrt(math.pi / ac)
    u_lo = k0 / c / scale
    u_hi = (k0 + c * float(u[-1])) / c / scale
    if max(abs(u_lo), abs(u_hi)) <= _FRESNEL_U_MAX and scale <= _FRESNEL_SCALE_MAX_M:
        from scipy.special import fresnel
        phi0 = psi0 - k0 * k0 / (2.0 * c)
        w = (u + k0 / c) / scale
        s_w, c_w = fresnel(w)
        s_0, c_0 = fresnel(u_lo)
        dc, ds = c_w - c_0, s_w - s_0
        cp, sp = math.cos(phi0), math.sin(phi0)
        x = x0 + scale * (cp * dc - sigma * sp * ds)
        y = y0 + scale * (sp * dc + sigma * cp * ds)
        return x, y
    # Gauss-Legendre, 6 nodes per interval between consecutive u.
    nodes, weights = np.polynomial.legendre.leggauss(6)
    a, b = u[:-1, None], u[1:, None]
    t = 0.5 * (a + b) + 0.5 * (b - a) * nodes[None, :]
    psi = psi0 + k0 * t + 0.5 * c * t * t
    half = 0.5 * (b - a)[:, 0]
    dx = half * (np.cos(psi) @ weights)
    dy = half * (np.sin(psi) @ weights)
    x = x0 + np.concatenate(([0.0], np.cumsum(dx)))   # u[0] == 0: the grid starts at the segment start
    y = y0 + np.concatenate(([0.0], np.cumsum(dy)))
    return x, y


class Road:
    """A road's centreline on a dense grid, with exact evaluation at any arc length.

    Attributes
    ----------
    name, spec, length_m [m], lane_width_m [m]
    s_m, x_m, y_m, psi_rad, curvature_1pm : dense grid (spacing <= 0.1 m, includes segment boundaries);
        ``psi_rad`` is continuous (not wrapped); at a curvature jump ``curvature_1pm`` holds the value
        of the segment that starts there (right-continuous).
    dcurvature_1pm2 : curvature rate on each grid interval (``len(s_m) - 1`` values).
    z_m, grade, bank_rad : elevation [m], grade [-] and bank [rad] at the grid nodes (right-continuous
        at jumps, like ``curvature_1pm``); dgrade_1pm, dbank_radpm, crown_slope : their rates and the crown
        slope on each grid interval. All zero on a flat road.
    segment_start_m : arc length where each segment starts [m].
    is_flat : no bank, grade, crown or roughness (the road is the plane z = 0).
    roughness : the :class:`~neurodob.road.roughness.RoughnessField`, or None.
    crown_line_m : lateral position of the crown line from the lane centre [m].
    """

    def __init__(self, spec: RoadSpec, ds_max_m: float = DS_MAX_M):
        check_range("ds_max_m", ds_max_m, 1e-3, 1.0)
        check_road_budget(spec, ds_max_m)
        self.spec = spec
        self.name = spec.name
        self.lane_width_m = float(spec.lane_width_m)
        s_parts, x_parts, y_parts, p_parts, k_parts, dk_parts = [], [], [], [], [], []
        z_parts, g_parts, b_parts, dg_parts, db_parts, c_parts, seg_parts = [], [], [], [], [], [], []
        starts, frictions, f_left, f_right = [], [], [], []
        s0 = x0 = y0 = psi0 = z0 = 0.0
        for j, seg in enumerate(spec.segments):
            L = float(seg.length_m)
            k0 = float(seg.curvature_start_1pm)
            c = (float(seg.curvature_end_1pm) - k0) / L
            n = max(1, math.ceil(L / ds_max_m - 1e-9))
            u = np.linspace(0.0, L, n + 1)
            x, y = _segment_positions(x0, y0, psi0, k0, c, u)
            psi = psi0 + k0 * u + 0.5 * c * u * u
            kap = k0 + c * u
            g0, dg = float(seg.grade_start), (float(seg.grade_end) - float(seg.grade_start)) / L
            b0, db = float(seg.bank_start_rad), (float(seg.bank_end_rad) - float(seg.bank_start_rad)) / L
            z = z0 + g0 * u + 0.5 * dg * u * u
            starts.append(s0)
            mu = spec.friction if seg.friction is None else seg.friction
            frictions.append(mu)
            f_left.append(mu if seg.friction_left is None else seg.friction_left)
            f_right.append(mu if seg.friction_right is None else seg.friction_right)
            s_parts.append(s0 + u[:-1]); x_parts.append(x[:-1]); y_parts.append(y[:-1])
            p_parts.append(psi[:-1]); k_parts.append(kap[:-1]); dk_parts.append(np.full(n, c))
            z_parts.append(z[:-1]); g_parts.append(g0 + dg * u[:-1]); b_parts.append(b0 + db * u[:-1])
            dg_parts.append(np.full(n, dg)); db_parts.append(np.full(n, db))
            c_parts.append(np.full(n, float(seg.crown_slope))); seg_parts.append(np.full(n, j, np.int64))
            s0, x0, y0, psi0, z0 = s0 + L, float(x[-1]), float(y[-1]), float(psi[-1]), float(z[-1])
            k_end = float(seg.curvature_end_1pm)
            g_end, b_end = float(seg.grade_end), float(seg.bank_end_rad)
        s_parts.append([s0]); x_parts.append([x0]); y_parts.append([y0])
        p_parts.append([psi0]); k_parts.append([k_end])
        z_parts.append([z0]); g_parts.append([g_end]); b_parts.append([b_end])
        self.s_m = np.concatenate(s_parts)
        self.x_m = np.concatenate(x_parts)
        self.y_m = np.concatenate(y_parts)
        self.psi_rad = np.concatenate(p_parts)
        self.curvature_1pm = np.concatenate(k_parts)
        self.dcurvature_1pm2 = np.concatenate(dk_parts)
        self.z_m = np.concatenate(z_parts)
        self.grade = np.concatenate(g_parts)
        self.bank_rad = np.concatenate(b_parts)
        self.dgrade_1pm = np.concatenate(dg_parts)
        self.dbank_radpm = np.concatenate(db_parts)
        self.crown_slope = np.concatenate(c_parts)
        self.interval_segment = np.concatenate(seg_parts)
        self.segment_start_m = np.asarray(starts, dtype=float)
        self._segment_friction = np.asarray(frictions, dtype=float)
        self.segment_friction_left = np.asarray(f_left, dtype=float)
        self.segment_friction_right = np.asarray(f_right, dtype=float)
        self.length_m = float(s0)
        self.curvature_end_1pm = k_end
        self.is_flat = spec.is_flat
        self.has_split_friction = spec.has_split_friction
        self.crown_line_m = spec.crown_line
        self.roughness = RoughnessField(spec.roughness, self.length_m) if spec.roughness is not None else None
        for arr in (self.s_m, self.x_m, self.y_m, self.psi_rad, self.curvature_1pm, self.dcurvature_1pm2,
                    self.z_m, self.grade, self.bank_rad, self.dgrade_1pm, self.dbank_radpm, self.crown_slope,
                    self.interval_segment, self.segment_start_m, self._segment_friction,
                    self.segment_friction_left, self.segment_friction_right):
            arr.flags.writeable = False

    def __repr__(self) -> str:
        return f"Road({self.name!r}, length_m={self.length_m:.1f}, segments={len(self.spec.segments)})"

    @property
    def n_segments(self) -> int:
        """Number of segments in the road's spec."""
        return len(self.spec.segments)

    @property
    def max_abs_curvature_1pm(self) -> float:
        """Largest |kappa| on the road [1/m]."""
        return float(max(max(abs(g.curvature_start_1pm), abs(g.curvature_end_1pm)) for g in self.spec.segments))

    # -- evaluation at any s -------------------------------------------------------------------
    def _locate(self, s):
        s_arr = np.clip(np.asarray(s, dtype=float), 0.0, self.length_m)
        i = np.clip(np.searchsorted(self.s_m, s_arr, side="right") - 1, 0, len(self.s_m) - 2)
        return s_arr, i, s_arr - self.s_m[i]

    @staticmethod
    def _out(v, scalar: bool):
        return float(v) if scalar else v

    def heading_at(self, s):
        """Centreline heading psi_road(s) [rad] (continuous, not wrapped); ``s`` clipped to [0, length]."""
        s_arr, i, u = self._locate(s)
        psi = self.psi_rad[i] + self.curvature_1pm[i] * u + 0.5 * self.dcurvature_1pm2[i] * u * u
        return self._out(psi, s_arr.ndim == 0)

    def curvature_at(self, s):
        """Curvature kappa(s) of the plan view [1/m], left positive; ``s`` clipped to [0, length]."""
        s_arr, i, u = self._locate(s)
        k = self.curvature_1pm[i] + self.dcurvature_1pm2[i] * u
        if s_arr.ndim == 0:
            return float(self.curvature_end_1pm if s_arr >= self.length_m else k)
        return np.where(s_arr >= self.length_m, self.curvature_end_1pm, k)

    def elevation_at(self, s):
        """Centreline elevation z(s) [m] (the integral of the grade; 0 at the start)."""
        s_arr, i, u = self._locate(s)
        return self._out(self.z_m[i] + (self.grade[i] + 0.5 * self.dgrade_1pm[i] * u) * u, s_arr.ndim == 0)

    def grade_at(self, s):
        """Grade dz/ds at ``s`` [-], positive uphill (right-continuous at a grade break)."""
        s_arr, i, u = self._locate(s)
        g = self.grade[i] + self.dgrade_1pm[i] * u
        return self._out(np.where(s_arr >= self.length_m, self.grade[-1], g), s_arr.ndim == 0)

    def bank_at(self, s):
        """Bank (superelevation) angle at ``s`` [rad], positive with the left edge lower."""
        s_arr, i, u = self._locate(s)
        b = self.bank_rad[i] + self.dbank_radpm[i] * u
        return self._out(np.where(s_arr >= self.length_m, self.bank_rad[-1], b), s_arr.ndim == 0)

    def crown_at(self, s):
        """Crown slope at ``s`` [-] (the segment's ``crown_slope``)."""
        s_arr, i, _ = self._locate(s)
        return self._out(self.crown_slope[i], s_arr.ndim == 0)

    def path_curvature_at(self, s):
        """Curvature of the centreline within the road plane per unit of 3-D length [1/m] (its geodesic
        curvature: ``kappa cos(bank) / N^2 - grade' sin(bank) / N^3``, ``N = sqrt(1 + grade^2)``); the
        plan curvature on a flat road."""
        k = np.asarray(self.curvature_at(s), dtype=float)
        if self.is_flat:
            return self._out(k, k.ndim == 0)
        s_arr, i, _ = self._locate(s)
        g, phi = np.asarray(self.grade_at(s)), np.asarray(self.bank_at(s))
        n2 = 1.0 + g * g
        kg = k * np.cos(phi) / n2 - self.dgrade_1pm[i] * np.sin(phi) / (n2 * np.sqrt(n2))
        return self._out(kg, s_arr.ndim == 0)

    def frame_at(self, s):
        """The road frame at ``s``: ``(t, lat, nrm)``, unit vectors (shape (..., 3)) along the centreline
        (3-D tangent), to its left in the road plane, and normal to the road plane (up)."""
        s_arr, i, u = self._locate(s)
        p1 = self.psi_rad[i] + self.curvature_1pm[i] * u + 0.5 * self.dcurvature_1pm2[i] * u * u
        g = np.asarray(self.grade_at(s_arr), dtype=float)
        phi = np.asarray(self.bank_at(s_arr), dtype=float)
        return _frame(np.cos(p1), np.sin(p1), g, phi)

    def surface_height(self, s, lateral_m, roughness: bool = True):
        """Height of the surface above the road plane along its normal [m]: crown plus roughness."""
        s_arr, i, _ = self._locate(s)
        lat = np.asarray(lateral_m, dtype=float)
        lc = self.crown_line_m
        h = self.crown_slope[i] * (abs(lc) - np.abs(lat - lc))
        if roughness and self.roughness is not None:
            h = h + self.roughness.height(s_arr, lat)
        return self._out(h, s_arr.ndim == 0 and lat.ndim == 0)

    def position(self, s, lateral_m=0.0, roughness: bool = True):
        """Surface point ``(x, y, z)`` [m] at arc length ``s`` [m] and lateral offset ``lateral_m`` (left
        positive): the centreline point plus the offset along the banked lateral axis plus crown and
        (``roughness``) roughness along the road normal (module docstring). On a flat road ``z = 0``.

        Scalars in, floats out; arrays in, arrays out. ``s`` is clipped to [0, length].
        """
        s_arr, i, u = self._locate(s)
        p0 = self.psi_rad[i]
        k = self.curvature_1pm[i]
        c = self.dcurvature_1pm2[i]
        h = 0.5 * u
        pm = p0 + k * h + 0.5 * c * h * h
        p1 = p0 + k * u + 0.5 * c * u * u
        x = self.x_m[i] + u / 6.0 * (np.cos(p0) + 4.0 * np.cos(pm) + np.cos(p1))
        y = self.y_m[i] + u / 6.0 * (np.sin(p0) + 4.0 * np.sin(pm) + np.sin(p1))
        lat = np.asarray(lateral_m, dtype=float)
        scalar = s_arr.ndim == 0 and lat.ndim == 0
        if self.is_flat:
            x = x - lat * np.sin(p1)
            y = y + lat * np.cos(p1)
            z = np.zeros(np.broadcast(x, y).shape)
            return (float(x), float(y), 0.0) if scalar else (x, y, z)
        zc = self.z_m[i] + (self.grade[i] + 0.5 * self.dgrade_1pm[i] * u) * u
        t, lv, nv = self.frame_at(s_arr)
        hn = self.surface_height(s_arr, lat, roughness)
        x = x + lat * lv[..., 0] + hn * nv[..., 0]
        y = y + lat * lv[..., 1] + hn * nv[..., 1]
        z = zc + lat * lv[..., 2] + hn * nv[..., 2]
        return (float(x), float(y), float(z)) if scalar else (x, y, z)

    def friction_at(self, s, lateral_m=None):
        """Road friction coefficient mu at arc length ``s``: the segment's value (its override or the
        road's); with ``lateral_m`` [m], the split-mu value of that side of the lane centre (left: >= 0)."""
        s_arr = np.clip(np.asarray(s, dtype=float), 0.0, self.length_m)
        j = np.clip(np.searchsorted(self.segment_start_m, s_arr, side="right") - 1, 0, self.n_segments - 1)
        if lateral_m is None:
            return self._out(self._segment_friction[j], s_arr.ndim == 0)
        lat = np.asarray(lateral_m, dtype=float)
        mu = np.where(lat >= 0.0, self.segment_friction_left[j], self.segment_friction_right[j])
        return self._out(mu, s_arr.ndim == 0 and lat.ndim == 0)

    @functools.cached_property
    def packed(self):
        """The road's arrays for the compiled code (:class:`neurodob.road.surface.PackedRoad`), built once."""
        from neurodob.road.surface import pack_road   # numba: imported when a road is first tracked

        return pack_road(self)

    def sample_curvature(self, ds_m: float = DS_MAX_M) -> np.ndarray:
        """Curvature [1/m] sampled uniformly in arc length (spacing ``ds_m``), for statistics."""
        n = max(2, int(round(self.length_m / ds_m)) + 1)
        return self.curvature_at(np.linspace(0.0, self.length_m, n))


def _frame(cp, sp, g, phi):
    """Road frame ``(t, lat, nrm)`` (arrays (..., 3)) from cos/sin of the plan heading, grade and bank."""
    cp, sp, g, phi = np.broadcast_arrays(cp, sp, g, phi)
    inv_n = 1.0 / np.sqrt(1.0 + g * g)
    cb, sb = np.cos(phi), np.sin(phi)
    zero = np.zeros_like(cp)
    t = np.stack([cp * inv_n, sp * inv_n, g * inv_n], axis=-1)
    n = np.stack([-sp, cp, zero], axis=-1)
    b = np.stack([-g * cp * inv_n, -g * sp * inv_n, inv_n], axis=-1)
    return t, n * cb[..., None] - b * sb[..., None], b * cb[..., None] + n * sb[..., None]


# ----------------------------------------------------------------------------------------------
# Frenet tracker
# ----------------------------------------------------------------------------------------------
class FrenetTracker:
    """Lane-relative errors of a car along a road, updated once per control step.

    The projection searches locally around the last arc length (walking the grid forward or back,
    at most ``window_m`` per update), so it moves continuously along the road and never jumps to a
    distant part of a road that passes near itself. The foot point is refined with one Newton step
    on the exact centreline, so ``e_y`` is exact (not the distance to the nearest grid node).

    Errors (Rajamani): ``e_y`` [m] lateral offset, left of the centreline positive;
    ``e_psi = wrap(psi - psi_road(s))`` [rad]; ``e_y_dot = v_y + v_x e_psi`` [m/s];
    ``e_psi_dot = r - v_x kappa(s)`` [rad/s]. ``done`` becomes True once ``s`` reaches the end of the road (within 1 um).
    The projection is compiled (numba): about a microsecond per update.

    On a 3-D road use :meth:`update_3d` (the plant does): the foot point is found on the 3-D
    centreline and the errors are measured in the lane's own plane.
    """

    def __init__(self, road: Road, window_m: float = 20.0):
        check_range("window_m", window_m, 0.1, 1000.0)
        self.road = road
        self.window_m = float(window_m)
        self._k0 = float(road.curvature_1pm[0])
        self._last = len(road.s_m) - 2
        # curvature look-ups: Python lists and bisect on a road of up to 20 km (0.3 us faster a call than the
        # compiled search), the compiled search on the grid beyond (the lists cost 96 bytes a node)
        self._S = road.s_m.tolist() if len(road.s_m) <= _LIST_NODES_MAX else None
        if self._S is not None:
            self._K = road.curvature_1pm.tolist()
            self._DK = road.dcurvature_1pm2.tolist()
        # the same grid as float64 arrays for the compiled projection (surface.project_2d): one row per node / interval
        from neurodob.road import surface

        self._project, self._centre_at, self._frenet_3d = surface.project_2d, surface._centre_at, surface.frenet_3d
        self._node_at, self._curvature_2d = surface.node_at, surface.curvature_2d
        packed = road.packed
        self._G, self._E = packed.G, packed.E
        self._max_steps = int(self.window_m / float(np.max(self._E[:, 3]))) + 2   # grid intervals walked per update at most
        self._length = road.length_m
        self._packed = None if road.is_flat else packed
        self._out3 = np.zeros(9)
        self.reset()

    def reset(self, s0_m: float = 0.0) -> None:
        """Start tracking near arc length ``s0_m`` [m]."""
        s0 = min(max(float(s0_m), 0.0), self._length)
        if self._S is not None:
            self._i = min(max(bisect.bisect_right(self._S, s0) - 1, 0), self._last)
        else:
            self._i = int(self._node_at(self._G, s0, self._last))
        self.s_m = s0
        self.curvature_1pm = self.road.curvature_at(s0)
        self.e_y_m = 0.0
        self.e_psi_rad = 0.0
        self.done = s0 >= self._length - _END_TOL_M

    def _local(self, i: int, u: float):
        """Exact centreline point, heading and curvature at ``u`` [m] past grid node ``i``."""
        return self._centre_at(self._G, i, u)

    def update(self, x: float, y: float, psi: float, v_x: float, v_y: float, r: float):
        """Project the car (CG at ``x, y`` [m], yaw ``psi`` [rad], body velocities ``v_x, v_y`` [m/s],
        yaw rate ``r`` [rad/s]) onto the road.

        Returns ``(s, e_y, e_y_dot, e_psi, e_psi_dot, curvature)`` in [m, m, m/s, rad, rad/s, 1/m].
        """
        i, s, e_y, e_psi, kap = self._project(self._G, self._E, self._i, x, y, psi, self._last, self._max_steps,
                                              self._length)
        self._i = i
        self.s_m = s
        self.e_y_m = e_y
        self.e_psi_rad = e_psi
        self.curvature_1pm = kap
        self.done = s >= self._length - _END_TOL_M
        return s, e_y, v_y + v_x * e_psi, e_psi, r - v_x * kap, kap

    def update_3d(self, pos, forward, vel, omega):
        """Project a car on a 3-D road: CG ``pos`` (x, y, z) [m], the body's forward axis ``forward``
        (unit, world), its linear velocity ``vel`` [m/s] and angular velocity ``omega`` [rad/s] (world).

        The foot point is where the 3-D centreline's tangent is normal to ``pos - c(s)``; ``e_y`` is
        the lateral coordinate of the foot of ``pos`` on the lane surface (the road plane tilted by the
        crown of the half the car is on; roughness is not part of the lane plane); ``e_psi`` the angle
        of ``forward`` from the road tangent within that plane; ``v_x``, ``v_y`` the velocity along
        the car's heading in the plane and across it; ``r`` the angular velocity about the plane's
        normal; ``curvature`` the centreline's curvature within the road plane per unit 3-D length
        (:meth:`Road.path_curvature_at`). On a flat road all of these equal :meth:`update`'s.

        Returns ``(s, e_y, e_y_dot, e_psi, e_psi_dot, curvature, v_x, v_y, r)``.
        """
        P = self.road.packed
        out = self._out3
        self._i = self._frenet_3d(P.G, P.E, P.T, P.RP, self._i, pos[0], pos[1], pos[2], forward[0], forward[1],
                            forward[2], vel[0], vel[1], vel[2], omega[0], omega[1], omega[2], self._last,
                            self._max_steps, out)
        s, e_y, e_y_dot, e_psi, e_psi_dot, kap, v_x, v_y, r = out.tolist()
        self.s_m = s
        self.e_y_m = e_y
        self.e_psi_rad = e_psi
        self.curvature_1pm = kap
        self.done = s >= self._length - _END_TOL_M
        return s, e_y, e_y_dot, e_psi, e_psi_dot, kap, v_x, v_y, r

    def curvature_ahead(self, d_m: float) -> float:
        """Curvature [1/m] at ``d_m`` [m] ahead of the last projected arc length (end value past the end);
        on a 3-D road the in-plane curvature (:meth:`Road.path_curvature_at`)."""
        if self._packed is not None:
            return float(self.road.path_curvature_at(min(max(self.s_m + d_m, 0.0), self._length)))
        s = self.s_m + d_m
        if s >= self._length:
            return self.road.curvature_end_1pm
        if s <= 0.0:
            return self._k0
        if self._S is None:
            return self._curvature_2d(self._G, s, self._last)
        j = bisect.bisect_right(self._S, s) - 1
        if j > self._last:
            j = self._last
        return self._K[j] + self._DK[j] * (s - self._S[j])


# ----------------------------------------------------------------------------------------------
# Generator
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RoadGeneratorParams(Checked):
    """A curvature distribution for families of random roads.

    The road alternates constant-curvature elements (arcs, or straights with probability
    ``straight_share``) joined by clothoid transitions whose curvature rate is drawn in
    [``min_curvature_rate_fraction``, 1] x ``max_curvature_rate_1pm2``. Arc curvature magnitudes are
    ``min + (max - min) * U ** curvature_exponent`` with U uniform in [0, 1] (exponent 1: uniform in
    [``min_curvature_1pm``, ``max_curvature_1pm``]; larger: mostly gentle, a few sharp); the turn direction is biased against
    the accumulated heading (``heading_bias``) so roads wander instead of spiralling. The last
    element is cut so the road is exactly ``length_m`` long.
    """

    length_m: float = bounded(1400.0, 1.0, MAX_ROAD_LENGTH_M)
    max_curvature_1pm: float = bounded(0.02, 0.0, MAX_ABS_CURVATURE_1PM)
    min_curvature_1pm: float = bounded(0.002, 0.0, "max_curvature_1pm")
    max_curvature_rate_1pm2: float = bounded(0.002, 0.0, 1.0, lo_open=True)
    min_curvature_rate_fraction: float = bounded(0.3, 0.0, 1.0, lo_open=True)
    arc_length_m: tuple[float, float] = bounded((20.0, 120.0), 0.0, 10000.0, lo_open=True)
    straight_length_m: tuple[float, float] = bounded((20.0, 150.0), 0.0, 10000.0, lo_open=True)
    curvature_exponent: float = bounded(1.0, 0.1, 10.0)
    straight_share: float = bounded(0.3, 0.0, 1.0)
    heading_bias: float = bounded(0.5, 0.0, 1.0)
    start_straight_m: float = bounded(20.0, 0.0, 10000.0)
    lane_width_m: float = bounded(3.5, 1.5, 10.0)
    friction: float = bounded(0.9, 0.05, 1.5)
    name: str = "generated"

    def _check(self):
        for key in ("arc_length_m", "straight_length_m"):
            lo, hi = getattr(self, key)
            check_range(f"{key}[1]", hi, lo, 10000.0)


def generate_road_spec(params: RoadGeneratorParams, seed: int | np.random.SeedSequence) -> RoadSpec:
    """A random :class:`RoadSpec` drawn from ``params``; the same seed gives the same road."""
    ss = seed_sequence(seed)
    rng = np.random.default_rng(ss)
    segs: list[tuple[float, float, float]] = []   # (length, k_start, k_end)
    if params.start_straight_m > 0:
        segs.append((params.start_straight_m, 0.0, 0.0))
    total = sum(L for L, _, _ in segs)
    curvature, heading = 0.0, 0.0
    while total < params.length_m:
        if rng.random() < params.straight_share or params.max_curvature_1pm == 0.0:
            target = 0.0
            run = rng.uniform(*params.straight_length_m)
        else:
            mag = params.min_curvature_1pm + (params.max_curvature_1pm - params.min_curvature_1pm) * (
                rng.random() ** params.curvature_exponent)
            p_left = 0.5 - 0.5 * params.heading_bias * math.tanh(heading / (0.5 * math.pi))
            target = mag if rng.random() < p_left else -mag
            run = rng.uniform(*params.arc_length_m)
        if target != curvature:
            rate = params.max_curvature_rate_1pm2 * rng.uniform(params.min_curvature_rate_fraction, 1.0)
            Lt = abs(target - curvature) / rate
            segs.append((Lt, curvature, target))
            heading += 0.5 * (curvature + target) * Lt
            total += Lt
            curvature = target
        segs.append((run, curvature, curvature))
        heading += curvature * run
        total += run
    # Cut the road at exactly length_m (curvature stays linear on the cut segment).
    out, acc = [], 0.0
    for L, k0, k1 in segs:
        if acc + L >= params.length_m:
            Lc = params.length_m - acc
            if Lc > 1e-9:
                out.append(RoadSegment(Lc, k0, k0 + (k1 - k0) * Lc / L))
            break
        out.append(RoadSegment(L, k0, k1))
        acc += L
    return RoadSpec(segments=tuple(out), name=params.name, lane_width_m=params.lane_width_m,
                    friction=params.friction)


def run_reach_m(duration_s: float | None) -> float | None:
    """How far along a road [m] a run of ``duration_s`` [s] can need it (None: the whole road): 1.5 x the
    plant's top speed (60 m/s) x the duration, plus 1000 m for the preview, the speed profile's look-ahead and
    what a video shows ahead. For :func:`load_road`'s ``reach_m``."""
    return None if duration_s is None else 1.5 * 60.0 * float(duration_s) + 1000.0


def road_head(road: "Road | RoadSpec", length_m: float) -> RoadSpec:
    """The first whole segments of ``road`` that reach ``length_m`` [m] (all of them if the road is shorter):
    what a run that cannot get further needs (a 1 s run at <= 60 m/s, its preview and speed profile: a few
    hundred metres). Whole segments, so the grid and every position on the head are the full road's to
    the bit; the name is kept. A road with roughness is returned whole: its random field is drawn over the
    road's whole length, so a shorter road would have another surface. A caller that knows how far its run
    can go builds ``Road(road_head(spec, reach_m))`` instead of the whole road (a 1 s run on a 200 km road)."""
    spec = road.spec if isinstance(road, Road) else road
    check_range("length_m", length_m, 0.0, 1e9, lo_open=True)
    if spec.roughness is not None:
        return spec
    segs, total = [], 0.0
    for seg in spec.segments:
        segs.append(seg)
        total += float(seg.length_m)
        if total >= length_m:
            break
    return spec if len(segs) == len(spec.segments) else dataclasses.replace(spec, segments=tuple(segs))


def generate_road(params: RoadGeneratorParams, seed: int | np.random.SeedSequence) -> Road:
    """A random :class:`Road` drawn from ``params``; the same seed gives the same road."""
    return Road(generate_road_spec(params, seed))


def mirror_road(road: "Road | RoadSpec", name: str | None = None) -> Road:
    """The left-right mirror image of ``road``: every curvature and bank negated, split friction and the
    crown line swapped sides (grades and roughness kept). A symmetric driver drives it as the mirror
    image of its drive of ``road`` (``e_y`` negated)."""
    spec = road.spec if isinstance(road, Road) else road
    segs = tuple(dataclasses.replace(seg, curvature_start_1pm=-seg.curvature_start_1pm,
                                     curvature_end_1pm=-seg.curvature_end_1pm, bank_start_rad=-seg.bank_start_rad,
                                     bank_end_rad=-seg.bank_end_rad, friction_left=seg.friction_right,
                                     friction_right=seg.friction_left) for seg in spec.segments)
    return Road(dataclasses.replace(spec, segments=segs, name=name or f"{spec.name}_mirror",
                                    crown_line_m=None if spec.crown_line_m is None else -spec.crown_line_m))


def road_family(road: "Road | RoadSpec", name: str | None = None) -> RoadGeneratorParams:
    """The generator parameters of ``road``'s family: random roads like it, for validation.

    Measured on the road's own segments: its length, its largest and smallest arc curvature [1/m],
    its largest curvature rate [1/m^2] (and the smallest as a fraction of it), the length ranges of
    its arcs and straights [m], and the share of straights among its constant-curvature elements;
    lane width and friction are the road's. Flat roads only (bank, grade, crown are left out).
    """
    spec = road.spec if isinstance(road, Road) else road
    arcs, straights, rates = [], [], []
    for seg in spec.segments:
        k0, k1 = abs(seg.curvature_start_1pm), abs(seg.curvature_end_1pm)
        if seg.curvature_start_1pm != seg.curvature_end_1pm:
            rates.append(abs(seg.curvature_end_1pm - seg.curvature_start_1pm) / seg.length_m)
        elif k0 == 0.0:
            straights.append(seg.length_m)
        else:
            arcs.append((seg.length_m, k0))
    kmax = max((k for _, k in arcs), default=0.0)
    kmin = min((k for _, k in arcs), default=0.0)
    rmax = max(rates, default=0.002)
    rmin = min(rates, default=rmax)

    def span(lengths, default):
        if not lengths:
            return default
        lo, hi = min(lengths), max(lengths)
        return (max(lo, 1.0), max(hi, lo + 1.0))

    n_el = len(arcs) + len(straights)
    return RoadGeneratorParams(
        length_m=min(spec.length_m, MAX_ROAD_LENGTH_M), max_curvature_1pm=kmax, min_curvature_1pm=kmin,
        max_curvature_rate_1pm2=min(rmax, 1.0), min_curvature_rate_fraction=max(rmin / rmax, 1e-3),
        arc_length_m=span([L for L, _ in arcs], (20.0, 120.0)),
        straight_length_m=span([L for L in straights if L > 0], (20.0, 150.0)),
        straight_share=len(straights) / n_el if n_el else 0.3,
        start_straight_m=spec.segments[0].length_m if spec.segments and straights
        and spec.segments[0].curvature_start_1pm == spec.segments[0].curvature_end_1pm == 0.0 else 0.0,
        lane_width_m=spec.lane_width_m, friction=spec.friction,
        name=name or f"{spec.name}_family")


# ----------------------------------------------------------------------------------------------
# Built-ins and helpers
# ----------------------------------------------------------------------------------------------
def straight_road(length_m: float = 1000.0, name: str = "straight", lane_width_m: float = 3.5,
                  friction: float = 0.9) -> Road:
    """A straight road of ``length_m`` [m] along +x."""
    return Road(RoadSpec(segments=(RoadSegment(length_m, 0.0, 0.0),), name=name,
                         lane_width_m=lane_width_m, friction=friction))


def circle_road(radius_m: float, angle_rad: float = 2.0 * math.pi, name: str = "circle",
                lane_width_m: float = 3.5, friction: float = 0.9) -> Road:
    """A circular arc from (0, 0) heading +x: ``radius_m > 0`` turns left (centre at (0, R)),
    ``radius_m < 0`` turns right; it sweeps ``angle_rad`` [rad]."""
    if radius_m == 0:
        raise ConfigError("radius_m = 0 is out of range; allowed |radius_m| >= 1")
    check_range("angle_rad", angle_rad, 0.0, 1e3, lo_open=True)
    k = 1.0 / radius_m
    return Road(RoadSpec(segments=(RoadSegment(abs(radius_m) * angle_rad, k, k),), name=name,
                         lane_width_m=lane_width_m, friction=friction))


def builtin_road_names() -> list[str]:
    """Names of the built-in roads (the YAML files in ``neurodob/data/roads``)."""
    return sorted(p.stem for p in ROAD_DIR.glob("*.yaml"))


@functools.lru_cache(maxsize=32)
def _builtin_road(name: str) -> Road:
    return Road(load_road_spec(ROAD_DIR / f"{name}.yaml"))


def load_road(spec: "str | os.PathLike | RoadSpec | Road", reach_m: float | None = None) -> Road:
    """A :class:`Road` from a built-in name (``map1``, ``map2``, ``map3``, ``highway``, ``straight``),
    a path to a road YAML file, a :class:`RoadSpec` or a :class:`Road` (returned as is).

    Built-in roads are cached (their arrays are read-only). ``reach_m`` [m]: how far the run that needs
    the road can get (a caller that knows its duration); a road file or spec is then built only as far
    as :func:`road_head` says -- the same grid to the bit, a fraction of the memory on a long road.
    """
    if isinstance(spec, Road):
        return spec
    if isinstance(spec, RoadSpec):
        return Road(spec if reach_m is None else road_head(spec, reach_m))
    if not isinstance(spec, (str, os.PathLike)):
        raise ConfigError(f"road: expected a built-in name, a YAML path, a RoadSpec or a Road; got {type(spec).__name__}")
    text = os.fspath(spec)
    path = resolve_named_file(text, ROAD_DIR, "road")
    if path.parent.resolve() == ROAD_DIR.resolve() and path.stem in builtin_road_names():
        return _builtin_road(path.stem)
    road_spec = load_road_spec(path)
    if reach_m is not None:
        road_spec = road_head(road_spec, reach_m)
    try:
        return Road(road_spec)
    except ConfigError as exc:   # the budget: name the file
        raise exc.in_file(path) from None
