"""Road visuals for MuJoCo: asphalt, lane markings and (3-D roads) a verge, as meshes on the road surface.

The meshes are visual only (``contype = conaffinity = 0``, geom group 2): what the tyres touch is
the scene's flat plane on a flat road and the contact surface of :mod:`neurodob.road.surface` on a
3-D one. They are static geoms of the world body with shell inertia (a flat mesh has no volume,
and the compiler rejects it otherwise). Every vertex lies on the road surface
(:meth:`~neurodob.road.geometry.Road.position`: elevation, bank, crown and roughness) lifted along
the road normal: the asphalt by ``asphalt_lift_m``, the lines ``line_lift_m`` above it, against
z-fighting with the ground and with each other. Across the road the asphalt has a vertex column at
each edge, at the lane lines and the crown line, and (rough roads) every ``lateral_spacing_m``, so
the mesh follows the cross section instead of cutting under the crown. On a 3-D road a grass verge
follows the same surface from the asphalt edges out to ``verge_m`` either side (the scene's ground
plane then lies below the lowest point of the road; see :func:`neurodob.road.surface.add_surface_to_spec`).

The meshes have at most :data:`MAX_VISUAL_VERTICES` vertices: past that (a flat road longer than 10 km,
a rough one longer than about 2 km) the cross sections are spaced further apart, evenly, so the visuals of a
200 km road cost what a 10 km road's do (MuJoCo's compile of its 400 000 sections took 1.4 GB and 8 s; the
built-in roads are below the bound and unchanged).
Long roads are split into chunks of at most ``max_sections`` cross sections per mesh; geoms are
named ``road_asphalt_<k>``, ``road_line_left_<k>``, ``road_line_right_<k>``, ``road_verge_left_<k>``,
``road_verge_right_<k>`` and (dashed centre line, optional) ``road_line_center_<k>``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["add_road_to_spec", "ASPHALT_RGBA", "LINE_RGBA", "VERGE_RGBA", "MAX_VISUAL_VERTICES"]

ASPHALT_RGBA = (0.22, 0.22, 0.24, 1.0)
LINE_RGBA = (0.95, 0.95, 0.92, 1.0)
VERGE_RGBA = (0.30, 0.42, 0.26, 1.0)
MAX_VISUAL_VERTICES = 120_000       # vertices of the road's meshes at most (a flat road: 10 km at 0.5 m)


def _stations(road, spacing_m: float, columns: int = 1) -> np.ndarray:
    """Arc lengths for the cross sections, evenly spaced at most ``spacing_m`` apart (chord error < 1 mm
    for |kappa| <= 0.03 1/m at 0.5 m), and no more than :data:`MAX_VISUAL_VERTICES` vertices in all for
    ``columns`` vertex columns per section: a longer road's visuals are coarser, so its meshes cost what a
    shorter road's cost."""
    n = max(2, int(np.ceil(road.length_m / spacing_m)) + 1)
    return np.linspace(0.0, road.length_m, min(n, max(2, MAX_VISUAL_VERTICES // max(1, int(columns)))))


def _columns(right_m: float, left_m: float, breaks=(), spacing_m: float | None = None) -> np.ndarray:
    """Lateral offsets of a band's vertex columns, right to left: both edges, the ``breaks`` inside,
    and a column every ``spacing_m`` if given."""
    cols = [right_m, left_m] + [b for b in breaks if right_m < b < left_m]
    if spacing_m:
        n = int(np.ceil((left_m - right_m) / spacing_m))
        cols += list(np.linspace(right_m, left_m, n + 1))
    cols = np.unique(np.round(cols, 9))
    return cols


def _band(road, s: np.ndarray, cols: np.ndarray, lift_m: float):
    """Vertices (len(s) x len(cols), on the surface lifted ``lift_m`` along the road normal) and triangles
    of the band through the lateral offsets ``cols`` (right to left)."""
    n, m = len(s), len(cols)
    ss = np.repeat(s, m)
    ll = np.tile(cols, n)
    x, y, z = road.position(ss, ll)
    if road.is_flat:
        verts = np.column_stack([x, y, np.full(n * m, lift_m)])
    else:
        _, _, nrm = road.frame_at(ss)
        verts = np.column_stack([x, y, z]) + lift_m * nrm
    i = np.arange(n - 1)[:, None] * m
    j = np.arange(m - 1)[None, :]
    r0, l0 = (i + j).ravel(), (i + j + 1).ravel()
    r1, l1 = r0 + m, l0 + m
    # counter-clockwise seen from above, so the normals point up (+z)
    faces = np.concatenate([np.stack([r0, r1, l0], 1), np.stack([l0, r1, l1], 1)])
    return verts, faces


def _add_mesh_geom(spec, name: str, verts: np.ndarray, faces: np.ndarray, rgba) -> str:
    import mujoco

    mesh = spec.add_mesh()
    mesh.name = f"{name}_mesh"
    mesh.uservert = verts.ravel().tolist()
    mesh.userface = faces.astype(np.int64).ravel().tolist()
    mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
    geom = spec.worldbody.add_geom()
    geom.name = name
    geom.type = mujoco.mjtGeom.mjGEOM_MESH
    geom.meshname = mesh.name
    geom.contype = 0
    geom.conaffinity = 0
    geom.group = 2
    geom.rgba = list(rgba)
    geom.mass = 0.0
    return name


def add_road_to_spec(spec, road, z_m: float = 0.0, *, shoulder_m: float = 0.5, line_width_m: float = 0.12,
                     center_line: bool = False, dash_m: tuple[float, float] = (3.0, 6.0),
                     spacing_m: float = 0.5, max_sections: int = 2000, asphalt_lift_m: float = 0.002,
                     line_lift_m: float = 0.003, verge_m: float = 15.0, lateral_spacing_m: float = 0.5) -> list[str]:
    """Add the road's asphalt, lane lines and (3-D roads) verge to ``spec`` (a ``mujoco.MjSpec``);
    returns the geom names.

    Parameters
    ----------
    spec : mujoco.MjSpec
    road : neurodob.road.geometry.Road (or anything :func:`neurodob.road.geometry.load_road` takes)
    z_m : height of the surface under the road on a flat road [m]
    shoulder_m : asphalt beyond each edge line [m]; the lane is ``road.lane_width_m`` wide
    line_width_m : width of the painted lines [m]
    center_line : add a dashed line on the centreline (the lane centre the car tracks)
    dash_m : (painted, gap) lengths of the dashes [m]
    spacing_m : cross-section spacing along the road [m]
    max_sections : cross sections per mesh chunk
    asphalt_lift_m, line_lift_m : asphalt above the surface, lines above the asphalt [m]
    verge_m : lateral extent of the verge from the lane centre (3-D roads) [m]
    lateral_spacing_m : column spacing across the asphalt and verge of a rough road [m]
    """
    from neurodob.road.geometry import load_road

    road = load_road(road)
    half = 0.5 * road.lane_width_m
    w = 0.5 * line_width_m
    lift_asphalt = z_m + asphalt_lift_m
    lift_line = lift_asphalt + line_lift_m
    edge = half + shoulder_m
    breaks = () if road.is_flat else (-half, half, road.crown_line_m)
    rough = road.roughness is not None
    bands = [
        ("road_asphalt", _columns(-edge, edge, breaks, lateral_spacing_m if rough else None), lift_asphalt, ASPHALT_RGBA),
        ("road_line_left", _columns(half - w, half + w, breaks), lift_line, LINE_RGBA),
        ("road_line_right", _columns(-half - w, -half + w, breaks), lift_line, LINE_RGBA),
    ]
    if not road.is_flat:
        vs = 3.0   # the verge's columns: roughness there is not worth the vertices
        bands += [("road_verge_left", _columns(edge, max(verge_m, edge + 1.0), (road.crown_line_m,), vs), z_m, VERGE_RGBA),
                  ("road_verge_right", _columns(-max(verge_m, edge + 1.0), -edge, (road.crown_line_m,), vs), z_m,
                   VERGE_RGBA)]
    s_all = _stations(road, spacing_m, sum(len(cols) for _, cols, _, _ in bands))
    names: list[str] = []
    # chunks share their boundary station so the strips join without gaps
    step = max(2, int(max_sections)) - 1
    for k, start in enumerate(range(0, len(s_all) - 1, step)):
        s = s_all[start:start + step + 1]
        for name, cols, lift, rgba in bands:
            verts, faces = _band(road, s, cols, lift)
            names.append(_add_mesh_geom(spec, f"{name}_{k}", verts, faces, rgba))
    if center_line:
        on, off = dash_m
        starts = np.arange(0.0, road.length_m, on + off)
        cols = _columns(-w, w, breaks)
        v_parts, face_parts, nv = [], [], 0
        chunk = 0
        for j, a in enumerate(starts):
            b = min(a + on, road.length_m)
            if b - a < 1e-3:
                continue
            s = np.linspace(a, b, max(2, int(np.ceil((b - a) / spacing_m)) + 1))
            verts, faces = _band(road, s, cols, lift_line)
            v_parts.append(verts)
            face_parts.append(faces + nv)
            nv += len(verts)
            if nv >= 2 * max_sections or j == len(starts) - 1:
                names.append(_add_mesh_geom(spec, f"road_line_center_{chunk}", np.concatenate(v_parts),
                                            np.concatenate(face_parts), LINE_RGBA))
                v_parts, face_parts, nv, chunk = [], [], 0, chunk + 1
        if v_parts:
            names.append(_add_mesh_geom(spec, f"road_line_center_{chunk}", np.concatenate(v_parts),
                                        np.concatenate(face_parts), LINE_RGBA))
    return names
