"""The road surface in compiled code: frames, foot points, contact planes, lane-relative errors in 3-D.

What the wheels touch on a 3-D road. MuJoCo collides a mesh by its convex hull, so a road cannot be
one mesh; a height field adds noise to the tyre loads (even a flat one, ~9 %) and costs memory over
the road's whole bounding box. Instead each wheel has its own *contact plane*: a plane geom on a
mocap body that, before every physics step, is laid tangent to the exact road surface
(:meth:`neurodob.road.geometry.Road.position`: elevation, bank, crown, roughness) at the point under
the wheel centre. The wheel centre's height above that plane (``gaps``) is the exact distance to
the surface wherever it is locally planar (the error elsewhere is second order in the contact offset,
the wheel radius times the local slope relative to the road plane): the plant's radial tyre spring
takes its deflection from it (:mod:`neurodob.vehicle.contact`), or MuJoCo's sphere-plane contact (the
cheapest collision it has) touches the plane at one point. The geometry costs about a microsecond of
compiled code per wheel.

The module has no import of :mod:`neurodob.road.geometry` (which imports it): it works on the arrays
of :func:`pack_road`. Layout (``G``, ``E`` as in :class:`~neurodob.road.geometry.FrenetTracker`):

node-major (one row per grid node or interval, so a look-up touches one or two cache lines):

* ``G`` columns per grid node: s, x, y, psi, curvature, dcurvature, cos psi, sin psi;
* ``E`` columns per grid interval: dx, dy, 1/h^2, h;
* ``T`` columns: per node z, grade, bank; per interval (last repeated) dgrade, dbank, crown, segment;
  per node cos and sin of the bank;
* ``R``: roughness heights (n_s x n_l) and ``RP`` = (ds, dl, l0, n_s, n_l, has roughness, crown line);
* ``MU`` (2 x n_segments): friction left and right of the lane centre.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["pack_road", "PackedRoad", "project_2d", "node_at", "curvature_2d", "surface_under", "frenet_3d", "place_contact_planes", "in_plane_axes",
           "add_surface_to_spec", "CONTACT_PREFIX", "GROUND_CLEARANCE_M"]

CONTACT_PREFIX = "road_contact_"   # mocap bodies and plane geoms of the contact planes
GROUND_CLEARANCE_M = 1.0           # on a 3-D road the scene's ground plane lies this far below its lowest point [m]


@njit(cache=True)
def _centre_at(G, i, u):
    """Exact centreline (x, y), heading, cos, sin and curvature at ``u`` [m] past grid node ``i``.

    ``G`` columns: s, x, y, psi, curvature, dcurvature, cos psi, sin psi (one row per node)."""
    p0 = G[i, 3]
    k = G[i, 4]
    c = G[i, 5]
    h = 0.5 * u
    pm = p0 + (k + 0.5 * c * h) * h
    p1 = p0 + (k + 0.5 * c * u) * u
    cm, sm = math.cos(pm), math.sin(pm)
    c1, s1 = math.cos(p1), math.sin(p1)
    f = u / 6.0
    return (G[i, 1] + f * (G[i, 6] + 4.0 * cm + c1), G[i, 2] + f * (G[i, 7] + 4.0 * sm + s1), p1, c1, s1, k + c * u)


@njit(cache=True)
def node_at(G, s, last):
    """The grid node ``j`` at or before station ``s`` (``bisect_right(G[:, 0], s) - 1``, clamped to
    ``[0, last]``): a binary search on the grid's stations, no per-road list."""
    lo, hi = 0, G.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if s < G[mid, 0]:
            hi = mid
        else:
            lo = mid + 1
    j = lo - 1
    if j < 0:
        j = 0
    elif j > last:
        j = last
    return j


@njit(cache=True)
def curvature_2d(G, s, last):
    """Plan curvature at station ``s`` inside the road (the tracker clamps the ends): linear on each interval."""
    j = node_at(G, s, last)
    return G[j, 4] + G[j, 5] * (s - G[j, 0])


@njit(cache=True)
def _walk(G, E, i, x, y, last, nmax):
    """Walk the grid from interval ``i`` to the one whose chord (x, y) projects into; returns (i, t)
    with ``t`` the (unclamped) chord parameter. At most ``nmax`` intervals per call."""
    t = ((x - G[i, 1]) * E[i, 0] + (y - G[i, 2]) * E[i, 1]) * E[i, 2]
    n = 0
    if t > 1.0:
        while t > 1.0 and i < last and n < nmax:
            i += 1
            n += 1
            t = ((x - G[i, 1]) * E[i, 0] + (y - G[i, 2]) * E[i, 1]) * E[i, 2]
    elif t < 0.0:
        while t < 0.0 and i > 0 and n < nmax:
            i -= 1
            n += 1
            t = ((x - G[i, 1]) * E[i, 0] + (y - G[i, 2]) * E[i, 1]) * E[i, 2]
    return i, t


@njit(cache=True, inline="always", error_model="numpy")
def _normalise(E, i, u, last):
    """Move (interval i, offset u) so that 0 <= u <= h_i (clamped at the road's ends)."""
    while u > E[i, 3] and i < last:
        u -= E[i, 3]
        i += 1
    while u < 0.0 and i > 0:
        i -= 1
        u += E[i, 3]
    if u < 0.0:
        u = 0.0
    elif u > E[i, 3]:
        u = E[i, 3]
    return i, u


@njit(cache=True, inline="always", error_model="numpy")
def _rot_small(c0, s0, d):
    """cos and sin of (a + d) from cos a, sin a and a small angle |d| <= 0.1 (Taylor to d^7: error < 1e-12)."""
    d2 = d * d
    cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 / 720.0))
    sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0)))
    return c0 * cd - s0 * sd, s0 * cd + c0 * sd


@njit(cache=True, inline="always", error_model="numpy")
def _frame(G, T, i, u):
    """Centreline point, road frame and profile at ``u`` past node ``i`` (the heading and bank turned
    from their node values by small angles, without trigonometric calls).

    Returns (cx, cy, cz, t0, t1, t2, l0, l1, l2, n0, n1, n2, grade, bank, curvature, c1, s1)."""
    k = G[i, 4]
    c = G[i, 5]
    h = 0.5 * u
    cm, sm = _rot_small(G[i, 6], G[i, 7], (k + 0.5 * c * h) * h)
    c1, s1 = _rot_small(G[i, 6], G[i, 7], (k + 0.5 * c * u) * u)
    f = u / 6.0
    cx = G[i, 1] + f * (G[i, 6] + 4.0 * cm + c1)
    cy = G[i, 2] + f * (G[i, 7] + 4.0 * sm + s1)
    kap = k + c * u
    g = T[i, 1] + T[i, 3] * u
    dphi = T[i, 4] * u
    phi = T[i, 2] + dphi
    cb, sb = _rot_small(T[i, 7], T[i, 8], dphi)
    cz = T[i, 0] + (T[i, 1] + 0.5 * T[i, 3] * u) * u
    inv_n = 1.0 / math.sqrt(1.0 + g * g)
    t0, t1, t2 = c1 * inv_n, s1 * inv_n, g * inv_n
    b0, b1, b2 = -g * c1 * inv_n, -g * s1 * inv_n, inv_n
    la0, la1, la2 = -s1 * cb - b0 * sb, c1 * cb - b1 * sb, -b2 * sb
    n0, n1, n2 = b0 * cb - s1 * sb, b1 * cb + c1 * sb, b2 * cb
    return cx, cy, cz, t0, t1, t2, la0, la1, la2, n0, n1, n2, g, phi, kap, c1, s1


@njit(cache=True, inline="always", error_model="numpy")
def _locate(G, E, T, i, px, py, pz, last, nmax, n_newton):
    """Foot of the point p on the centreline: the station where (p - c(s)) . t(s) = 0.

    A windowed walk on the plan view from interval ``i`` (as the 2-D tracker), then ``n_newton``
    Newton steps on the exact 3-D centreline. The walk's chord projection is within ~kappa h^2 in
    plan; the first step adds the grade's share (|g dz| ~ 2 cm at a wheel centre) and leaves an error
    of order kappa_vertical (2 cm)^2 (~1 um; a second step leaves nothing). Returns (i, u)."""
    i, t = _walk(G, E, i, px, py, last, nmax)
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    u = t * E[i, 3]
    for _ in range(n_newton):
        cx, cy, cz, t0, t1, t2, la0, la1, la2, n0, n1, n2, g, phi, kap, c1, s1 = _frame(G, T, i, u)
        dx, dy, dz = px - cx, py - cy, pz - cz
        f = dx * t0 + dy * t1 + dz * t2
        nn = math.sqrt(1.0 + g * g)
        dg = T[i, 3]
        # d/ds [(p - c) . t] = -N + (p - c) . dt/ds, dt/ds = (-kappa sin, kappa cos, g') / N - t g g' / N^2
        dfds = -nn + ((-dx * s1 + dy * c1) * kap + dz * dg) / nn - f * g * dg / (nn * nn)
        if dfds > -0.1:   # near the centre of curvature the foot point is ill-defined: keep the walk's
            break
        u -= f / dfds
        i, u = _normalise(E, i, u, last)
    return i, u


@njit(cache=True, inline="always", error_model="numpy")
def _roughness(R, RP, s, lat):
    """Bilinear roughness height [m] and its derivatives d/ds, d/dl at (s, lat)."""
    if RP[5] == 0.0:
        return 0.0, 0.0, 0.0
    ds, dl, l0 = RP[0], RP[1], RP[2]
    ns, nl = int(RP[3]), int(RP[4])
    fs = s / ds
    fl = (lat - l0) / dl
    in_l = True
    if fs < 0.0:
        fs = 0.0
    elif fs > ns - 1.0:
        fs = ns - 1.0
    if fl < 0.0:
        fl = 0.0
        in_l = False
    elif fl > nl - 1.0:
        fl = nl - 1.0
        in_l = False
    i = min(int(fs), ns - 2)
    j = min(int(fl), nl - 2)
    a = fs - i
    b = fl - j
    h00, h01, h10, h11 = R[i, j], R[i + 1, j], R[i, j + 1], R[i + 1, j + 1]
    h = (1 - a) * (1 - b) * h00 + a * (1 - b) * h01 + (1 - a) * b * h10 + a * b * h11
    hs = ((1 - b) * (h01 - h00) + b * (h11 - h10)) / ds
    hl = ((1 - a) * (h10 - h00) + a * (h11 - h01)) / dl if in_l else 0.0
    return h, hs, hl


@njit(cache=True)
def project_2d(G, E, i, x, y, psi, last, nmax, length):
    """Windowed projection of (x, y) starting at grid interval ``i`` (see :meth:`neurodob.road.geometry.FrenetTracker.update`).

    ``E`` columns: dx, dy, 1/h^2, h (one row per interval). Returns (i, s, e_y, e_psi, curvature)."""
    i, t = _walk(G, E, i, x, y, last, nmax)
    h = E[i, 3]
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    u = t * h
    # One Newton step on the exact centreline: f(u) = (p - c(u)) . T(u) = 0.
    cx, cy, p1, c1, s1, kap = _centre_at(G, i, u)
    ex, ey = x - cx, y - cy
    e_lat = ey * c1 - ex * s1
    den = 1.0 - kap * e_lat
    if den > 0.1:  # skip near the centre of curvature, where the foot point is ill-defined
        u += (ex * c1 + ey * s1) / den
    s = G[i, 0] + u
    if s <= 0.0:
        i, u, s = 0, 0.0, 0.0
    elif s >= length:
        i, u, s = last, E[last, 3], length
    elif u > h and i < last:
        i += 1
        u -= h
        if u > E[i, 3]:
            u = E[i, 3]
        s = G[i, 0] + u
    elif u < 0.0 and i > 0:
        i -= 1
        u += E[i, 3]
        if u < 0.0:
            u = 0.0
        s = G[i, 0] + u
    cx, cy, p1, c1, s1, kap = _centre_at(G, i, u)
    e_y = (y - cy) * c1 - (x - cx) * s1
    e_psi = (psi - p1 + math.pi) % (2.0 * math.pi) - math.pi
    return i, s, e_y, e_psi, kap


@njit(cache=True, error_model="numpy")
def surface_under(G, E, T, R, RP, MU, i, px, py, pz, last, nmax, out):
    """The surface under the point p (a wheel centre): foot station, tangent-plane point and normal.

    Writes ``out`` = (P_x, P_y, P_z, n_x, n_y, n_z, s, l, mu) -- P the surface point at the foot's
    (s, l) in the road frame, n the exact surface normal there (crown, twist of the bank and roughness
    slope included), mu the split-friction value of that side -- and returns the grid interval (the
    next call's start)."""
    i, u = _locate(G, E, T, i, px, py, pz, last, nmax, 1)
    cx, cy, cz, t0, t1, t2, la0, la1, la2, n0, n1, n2, g, phi, kap, c1, s1 = _frame(G, T, i, u)
    dx, dy, dz = px - cx, py - cy, pz - cz
    lat = dx * la0 + dy * la1 + dz * la2
    s = G[i, 0] + u
    crown = T[i, 5]
    lc = RP[6]
    hc = crown * (abs(lc) - abs(lat - lc))
    hcl = crown if lat < lc else -crown
    hr, hrs, hrl = _roughness(R, RP, s, lat)
    h = hc + hr
    hl = hcl + hrl
    # frame derivatives along s (per unit station)
    nn = math.sqrt(1.0 + g * g)
    dg = T[i, 3]
    dphi = T[i, 4]
    cb, sb = math.cos(phi), math.sin(phi)
    b0, b1, b2 = -g * c1 / nn, -g * s1 / nn, 1.0 / nn
    q = g * dg / (nn * nn)
    db0 = (-dg * c1 + g * kap * s1) / nn - b0 * q
    db1 = (-dg * s1 - g * kap * c1) / nn - b1 * q
    db2 = -b2 * q
    dn0, dn1 = -kap * c1, -kap * s1          # d n / ds, n = (-sin, cos, 0)
    dla0 = -dphi * n0 + dn0 * cb - db0 * sb
    dla1 = -dphi * n1 + dn1 * cb - db1 * sb
    dla2 = -dphi * n2 - db2 * sb
    dnr0 = dphi * la0 + db0 * cb + dn0 * sb
    dnr1 = dphi * la1 + db1 * cb + dn1 * sb
    dnr2 = dphi * la2 + db2 * cb
    # dP/ds and dP/dl of P = c + l lat + h nrm
    a0 = nn * t0 + lat * dla0 + hrs * n0 + h * dnr0
    a1 = nn * t1 + lat * dla1 + hrs * n1 + h * dnr1
    a2 = nn * t2 + lat * dla2 + hrs * n2 + h * dnr2
    e0, e1, e2 = la0 + hl * n0, la1 + hl * n1, la2 + hl * n2
    m0, m1, m2 = a1 * e2 - a2 * e1, a2 * e0 - a0 * e2, a0 * e1 - a1 * e0
    inv = 1.0 / math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    out[0] = cx + lat * la0 + h * n0
    out[1] = cy + lat * la1 + h * n1
    out[2] = cz + lat * la2 + h * n2
    out[3] = m0 * inv
    out[4] = m1 * inv
    out[5] = m2 * inv
    out[6] = s
    out[7] = lat
    seg = int(T[i, 6])
    out[8] = MU[0, seg] if lat >= 0.0 else MU[1, seg]
    return i


@njit(cache=True, error_model="numpy")
def place_contact_planes(G, E, T, R, RP, MU, hint, centres, mocap_pos, mocap_quat, plane_ids, normals, mu,
                         last, nmax, scratch, gaps):
    """Lay each wheel's contact plane tangent to the surface under its centre.

    ``centres`` (k x 3) wheel centres; ``plane_ids`` their mocap indices; ``hint`` (k,) grid intervals
    (updated); writes the planes' ``mocap_pos``/``mocap_quat`` (plane z axis = surface normal), the
    ``normals`` (k x 3), the friction ``mu`` (k,) of the side each wheel is on and ``gaps`` (k,): each
    centre's height above its plane along the normal [m] (the tyre's loaded radius less its deflection)."""
    for k in range(centres.shape[0]):
        hint[k] = surface_under(G, E, T, R, RP, MU, hint[k], centres[k, 0], centres[k, 1], centres[k, 2],
                                last, nmax, scratch)
        gaps[k] = ((centres[k, 0] - scratch[0]) * scratch[3] + (centres[k, 1] - scratch[1]) * scratch[4]
                   + (centres[k, 2] - scratch[2]) * scratch[5])
        b = plane_ids[k]
        mocap_pos[b, 0] = scratch[0]
        mocap_pos[b, 1] = scratch[1]
        mocap_pos[b, 2] = scratch[2]
        nx, ny, nz = scratch[3], scratch[4], scratch[5]
        normals[k, 0] = nx
        normals[k, 1] = ny
        normals[k, 2] = nz
        # the rotation taking +z to n about the axis z x n: q = (1 + nz, -ny, nx, 0) / |.|
        w = 1.0 + nz
        qn = 1.0 / math.sqrt(w * w + ny * ny + nx * nx)
        mocap_quat[b, 0] = w * qn
        mocap_quat[b, 1] = -ny * qn
        mocap_quat[b, 2] = nx * qn
        mocap_quat[b, 3] = 0.0
        mu[k] = scratch[8]


@njit(cache=True, inline="always", error_model="numpy")
def in_plane_axes(a0, a1, a2, n0, n1, n2):
    """The unit vector ``a`` projected into the plane of unit normal ``n``, and ``n x`` it: the in-plane
    forward and left axes of a body heading ``a`` (a car, a wheel) on that plane."""
    dn = a0 * n0 + a1 * n1 + a2 * n2
    x0, x1, x2 = a0 - dn * n0, a1 - dn * n1, a2 - dn * n2
    inv = 1.0 / math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 * inv, x1 * inv, x2 * inv
    return x0, x1, x2, n1 * x2 - n2 * x1, n2 * x0 - n0 * x2, n0 * x1 - n1 * x0


@njit(cache=True, error_model="numpy")
def frenet_3d(G, E, T, RP, i, px, py, pz, xb0, xb1, xb2, vx, vy, vz, wx, wy, wz, last, nmax, out):
    """Lane-relative errors of a car on a 3-D road (see :meth:`neurodob.road.geometry.FrenetTracker.update_3d`).

    p: reference point (the CG) [m]; xb: the body's forward axis (world); v, w: its linear [m/s] and
    angular [rad/s] velocity (world). Writes ``out`` = (s, e_y, e_y_dot, e_psi, e_psi_dot, curvature,
    v_x, v_y, r) and returns the grid interval."""
    i, u = _locate(G, E, T, i, px, py, pz, last, nmax, 2)
    cx, cy, cz, t0, t1, t2, la0, la1, la2, n0, n1, n2, g, phi, kap, c1, s1 = _frame(G, T, i, u)
    dx, dy, dz = px - cx, py - cy, pz - cz
    l0 = dx * la0 + dy * la1 + dz * la2
    h0 = dx * n0 + dy * n1 + dz * n2
    # the lane surface is the road plane tilted by the crown: foot of p on the crown's half it lies over
    crown = T[i, 5]
    lc = RP[6]
    a = crown
    b = crown * (abs(lc) - lc)
    ly = (l0 + a * (h0 - b)) / (1.0 + a * a)
    if ly > lc:
        a = -crown
        b = crown * (abs(lc) + lc)
        ly = (l0 + a * (h0 - b)) / (1.0 + a * a)
    inv = 1.0 / math.sqrt(1.0 + a * a)
    le0, le1, le2 = (la0 + a * n0) * inv, (la1 + a * n1) * inv, (la2 + a * n2) * inv
    ne0, ne1, ne2 = (n0 - a * la0) * inv, (n1 - a * la1) * inv, (n2 - a * la2) * inv
    e_psi = math.atan2(xb0 * le0 + xb1 * le1 + xb2 * le2, xb0 * t0 + xb1 * t1 + xb2 * t2)
    hx0, hx1, hx2, hy0, hy1, hy2 = in_plane_axes(xb0, xb1, xb2, ne0, ne1, ne2)
    v_x = vx * hx0 + vy * hx1 + vz * hx2
    v_y = vx * hy0 + vy * hy1 + vz * hy2
    r = wx * ne0 + wy * ne1 + wz * ne2
    n2_ = 1.0 + g * g
    kg = kap * math.cos(phi) / n2_ - T[i, 3] * math.sin(phi) / (n2_ * math.sqrt(n2_))
    out[0] = G[i, 0] + u
    out[1] = ly
    out[2] = v_y + v_x * e_psi
    out[3] = e_psi
    out[4] = r - v_x * kg
    out[5] = kg
    out[6] = v_x
    out[7] = v_y
    out[8] = r
    return i


class PackedRoad:
    """The arrays of one road for the compiled functions (see the module docstring for the layout)."""

    def __init__(self, road):
        self.road = road
        dx, dy = np.diff(road.x_m), np.diff(road.y_m)
        dk = np.append(road.dcurvature_1pm2, 0.0)
        self.G = np.ascontiguousarray(np.stack([road.s_m, road.x_m, road.y_m, road.psi_rad, road.curvature_1pm, dk,
                                                np.cos(road.psi_rad), np.sin(road.psi_rad)], axis=1), dtype=np.float64)
        self.E = np.ascontiguousarray(np.stack([dx, dy, 1.0 / np.maximum(dx * dx + dy * dy, 1e-30),
                                                np.diff(road.s_m)], axis=1), dtype=np.float64)

        def pad(a):
            return np.append(a, a[-1])

        self.T = np.ascontiguousarray(np.stack([road.z_m, road.grade, road.bank_rad, pad(road.dgrade_1pm),
                                                pad(road.dbank_radpm), pad(road.crown_slope),
                                                pad(road.interval_segment.astype(float)), np.cos(road.bank_rad),
                                                np.sin(road.bank_rad)], axis=1), dtype=np.float64)
        rough = road.roughness
        if rough is not None:
            self.R = np.ascontiguousarray(rough.height_m.T, dtype=np.float64)   # (n_s, n_l): neighbours close
            self.RP = np.array([rough.spacing_m, rough.lateral_spacing_m, rough.l0_m, rough.n_s, rough.n_l, 1.0,
                                road.crown_line_m])
        else:
            self.R = np.zeros((2, 2))
            self.RP = np.array([1.0, 1.0, 0.0, 2.0, 2.0, 0.0, road.crown_line_m])
        self.MU = np.ascontiguousarray(np.stack([road.segment_friction_left, road.segment_friction_right]),
                                       dtype=np.float64)
        self.last = len(road.s_m) - 2
        self.nmax = int(20.0 / float(np.max(self.E[:, 3]))) + 2

    def surface_under(self, x: float, y: float, z: float) -> np.ndarray:
        """(P_x, P_y, P_z, n_x, n_y, n_z, s, l, mu) under the point (x, y, z), searched from the nearest
        grid node in 3-D (a python-level call for checks and resets; in plan alone, a road that passes over
        itself, a graded loop, gave the other level's surface)."""
        out = np.zeros(9)
        d2 = (self.G[:, 1] - x) ** 2 + (self.G[:, 2] - y) ** 2 + (self.T[:, 0] - z) ** 2
        i0 = int(min(np.argmin(d2), self.last))
        surface_under(self.G, self.E, self.T, self.R, self.RP, self.MU, i0, float(x), float(y), float(z),
                      self.last, self.nmax, out)
        return out


def pack_road(road) -> PackedRoad:
    """The :class:`PackedRoad` of a :class:`~neurodob.road.geometry.Road`."""
    return PackedRoad(road)


def _mix_solref(r1, r2, series: bool) -> list[float]:
    """``solref`` of two equal-priority geoms under ``option/solmix`` (MuJoCo >= 4.1, "Contact parameters")."""
    standard = r1[0] > 0 and r2[0] > 0
    if not series:
        if standard:
            return [0.5 * (a + b) for a, b in zip(r1, r2)]
        return [min(a, b) for a, b in zip(r1, r2)]

    def kb(r):  # acceleration-space stiffness and damping, before the d_w scaling
        if r[0] > 0:
            return 1.0 / (r[0] * r[1]) ** 2, 2.0 / r[0]
        return -r[0], -r[1]

    (k1, b1), (k2, b2) = kb(r1), kb(r2)
    if k1 == 0.0 or k2 == 0.0:
        k = 0.0
        if k1 == 0.0 and k2 == 0.0:
            b = 0.0 if b1 + b2 == 0.0 else 2.0 * b1 * b2 / (b1 + b2)
        else:
            b = b1 if k1 == 0.0 else b2
    else:
        z1, z2 = b1 / (2.0 * np.sqrt(k1)), b2 / (2.0 * np.sqrt(k2))
        k = 2.0 * k1 * k2 / (k1 + k2)
        zeta = (k2 * z1 + k1 * z2) / (k1 + k2)
        b = 2.0 * np.sqrt(k) * zeta
    if standard and k > 0.0 and b > 0.0:
        return [2.0 / b, b / (2.0 * np.sqrt(k))]
    return [-k, -b]


def _mix_solimp(i1, i2, series: bool) -> list[float]:
    """``solimp`` of two equal-priority geoms: the mean, or (series) the harmonic mean of d0 and dwidth."""
    out = [0.5 * (a + b) for a, b in zip(i1, i2)]
    if series:
        for j in (0, 1):
            d1, d2 = i1[j], i2[j]
            out[j] = 0.0 if d1 == 0.0 or d2 == 0.0 else 2.0 * d1 * d2 / (d1 + d2)
    return out


def mixed_contact(option, geom1, geom2) -> dict:
    """The contact parameters MuJoCo's collision mechanism gives two geoms (``mujoco.MjsGeom``).

    The rule of MuJoCo >= 4.1 (its "Contact parameters" section): the geom of higher ``priority``
    gives condim, friction, solref and solimp; at equal priority condim is the larger, friction is
    mixed element-wise by ``option.fricmix`` (max, geometric mean, min) and solref/solimp by
    ``option.solmix`` (``average``: the arithmetic mean of standard-format solref, the element-wise
    minimum where either is direct, the mean of solimp; ``series``: two compliances in series).
    Margin and gap are the sums. ``option`` is the spec's ``mujoco.MjOption``. A test checks this
    against the contact MuJoCo itself makes between a wheel and the ground plane.
    """
    import mujoco

    fr1, fr2 = list(geom1.friction), list(geom2.friction)
    out = {"margin": float(geom1.margin + geom2.margin), "gap": float(geom1.gap + geom2.gap)}
    if geom1.priority != geom2.priority:
        top = geom1 if geom1.priority > geom2.priority else geom2
        fr = list(top.friction)
        out.update(condim=int(top.condim), solref=list(top.solref), solimp=list(top.solimp))
    else:
        mode = int(option.fricmix)
        if mode == int(mujoco.mjtFricMix.mjFRICMIX_GEOMETRIC):
            fr = [float(np.sqrt(a * b)) for a, b in zip(fr1, fr2)]
        elif mode == int(mujoco.mjtFricMix.mjFRICMIX_MIN):
            fr = [min(a, b) for a, b in zip(fr1, fr2)]
        else:
            fr = [max(a, b) for a, b in zip(fr1, fr2)]
        series = int(option.solmix) == int(mujoco.mjtSolMix.mjSOLMIX_SERIES)
        out.update(condim=max(int(geom1.condim), int(geom2.condim)),
                   solref=_mix_solref(list(geom1.solref), list(geom2.solref), series),
                   solimp=_mix_solimp(list(geom1.solimp), list(geom2.solimp), series))
    # a geom has 3 friction coefficients (sliding, torsional, rolling); a pair has 5
    out["friction"] = [fr[0], fr[0], fr[1], fr[2], fr[2]]
    return out


def add_surface_to_spec(spec, road, wheel_geoms, mujoco_contact: bool = True) -> list[str]:
    """Make ``road``'s surface the one the wheels touch in ``spec`` (a ``mujoco.MjSpec``).

    Adds one mocap body with a plane geom per wheel (named ``road_contact_<wheel geom>``, collision
    group 3, invisible) and, with ``mujoco_contact``, one explicit contact pair per wheel and its plane;
    the wheels and planes take part in no other collision (explicit pairs skip MuJoCo's broad phase: the
    contacts cost less than the ground plane's). Without it the wheels collide with nothing and the
    caller applies the normal force itself (the plant's radial tyre spring, :mod:`neurodob.vehicle.contact`).
    The pairs take the contact parameters MuJoCo mixes for the wheel
    and the ground (:func:`mixed_contact`), so on a flat stretch the contact is the one the ground gave. The scene's ``ground`` plane becomes a visual one
    ``GROUND_CLEARANCE_M`` below the road's lowest point. Returns the plane geom names (in
    ``wheel_geoms`` order); the plant lays them with :func:`place_contact_planes` before every physics step.
    """
    import mujoco

    ground = spec.geom("ground")
    names = []
    for wname in wheel_geoms:
        body = spec.worldbody.add_body(name=f"{CONTACT_PREFIX}{wname}", mocap=True)
        plane = body.add_geom(name=f"{CONTACT_PREFIX}{wname}", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1])
        plane.contype = plane.conaffinity = 0
        plane.group = 3
        plane.rgba = [0.5, 0.5, 0.5, 0.0]
        wheel = spec.geom(wname)
        wheel.contype = wheel.conaffinity = 0
        names.append(plane.name)
        if not mujoco_contact:
            continue
        pair = spec.add_pair()
        pair.name = f"{CONTACT_PREFIX}{wname}"
        pair.geomname1 = plane.name
        pair.geomname2 = wname
        mixed = mixed_contact(spec.option, ground, wheel)
        pair.condim = mixed["condim"]
        pair.friction = mixed["friction"]
        pair.solref = mixed["solref"]
        pair.solimp = mixed["solimp"]
        pair.margin = mixed["margin"]
        pair.gap = mixed["gap"]
    s = np.linspace(0.0, road.length_m, max(2, int(road.length_m / 0.5) + 1))
    z_min = 0.0
    hw = 0.5 * road.lane_width_m + 15.0
    for lat in (-hw, 0.0, hw):
        z_min = min(z_min, float(np.min(road.position(s, lat, roughness=False)[2])))
    if road.roughness is not None:
        z_min -= float(np.max(np.abs(road.roughness.height_m)))
    ground.pos = [0.0, 0.0, z_min - GROUND_CLEARANCE_M]
    ground.conaffinity = 0
    ground.contype = 0
    return names
