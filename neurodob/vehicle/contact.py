"""The car on a 3-D road surface: contact planes under the wheels and tyre forces in the contact plane.

Used by :class:`~neurodob.vehicle.plant.Plant` on roads with bank, grade, crown, roughness or split
friction (:func:`needs_surface`); flat roads of uniform friction keep the ground plane and
:func:`neurodob.vehicle.tyre.tyre_step`, unchanged to the last bit.

Per physics step, in compiled code (:class:`SurfaceSubstepLoop`, the C path; or around the Python
bindings, the fallback path, with the same results):

1. each wheel centre from ``qpos`` (chassis pose, hub offset, travel along the suspension axis: exact,
   no lag);
2. its contact plane laid tangent to the road surface under it
   (:func:`neurodob.road.surface.place_contact_planes`), and its friction mu from the side of the
   lane centre it is on (split mu);
3. ``mj_step1``;
4. the normal load: by default (``tyre.vertical_model: radial_spring``) the tyre's own radial
   spring-damper, ``F_z = F_z,static + k_z (R - g) - c_z (v . n)`` with ``g`` the wheel centre's height
   above its plane and ``R`` the loaded radius at the static load, zero once the tyre leaves the surface
   (``F_z,static + k_z (R - g) <= 0``), applied along ``n``; the wheels then collide with nothing and
   MuJoCo's constraint solver has no work. With ``mujoco_contact`` MuJoCo's soft sphere-plane contact
   gives it through the touch sensor (stiff, critically damped: a point follower that rattles on a
   rough road, kept to compare);
5. the tyre forces in the contact plane (:func:`contact_tyre_step`): the tyre frame is the wheel's
   heading projected into the plane (``t_x``) and ``t_y = n x t_x``; slip comes from the wheel
   centre's velocity in that plane; the force law is :func:`neurodob.vehicle.tyre.tyre_force`;
   ``F = f_x t_x + f_y t_y`` acts at the contact point (wheel centre minus R n), so on a bank the
   in-plane component of gravity is resisted by the tyres exactly as on a real car;
6. ``mj_step2``.

:func:`observe_3d` turns the chassis state into the lane-relative signals of
:meth:`neurodob.road.geometry.FrenetTracker.update_3d`.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
from numba import njit

from neurodob.road.surface import add_surface_to_spec, in_plane_axes, place_contact_planes
from neurodob.vehicle import tyre
from neurodob.vehicle.tyre import (CORNERS, I_BODY, I_LOAD, I_SITE, I_VEL, P_CZ, P_FZ_STATIC, P_INERTIA, P_KZ, P_MU,
                                   P_RADIUS, P_SPIN, SubstepLoop, tyre_force)

__all__ = ["needs_surface", "add_contact_surface", "RoadContact", "SurfaceSubstepLoop", "contact_tyre_step",
           "wheel_centres", "observe_3d"]


def needs_surface(road) -> bool:
    """Whether ``road`` needs the contact surface (anything but a flat road of uniform friction left/right)."""
    return road is not None and (not road.is_flat or road.has_split_friction)


def add_contact_surface(spec, road, mujoco_contact: bool = False) -> list[str]:
    """Add the contact planes of the car's four wheels to ``spec`` (see :func:`neurodob.road.surface.add_surface_to_spec`);
    ``mujoco_contact``: MuJoCo's contact gives the normal load, not the radial tyre spring."""
    return add_surface_to_spec(spec, road, [f"{k}_wheel" for k in CORNERS], mujoco_contact)


@njit(cache=True, fastmath=False)
def contact_tyre_step(sensordata, site_xmat, xfrc, prm, idx, st, normals, gaps):
    """The four tyre forces in their contact planes (unit normals ``normals``, 4 x 3; wheel-centre
    heights above them ``gaps`` [m]); updates ``st``. The normal load is the radial spring's (when
    ``prm[P_KZ] > 0``, applied along the normal here) or the touch sensor's (MuJoCo's contact).

    The tyre frame: ``t_x`` the wheel's heading (the site's x axis) projected into the plane,
    ``t_y = n x t_x``; the slip velocity is the velocimeter's (at the slip point) in that frame; the
    force law is :func:`neurodob.vehicle.tyre.tyre_force`; the force acts at the contact point (the
    wheel centre minus R n), the aligning moment about n, the spin reaction about the wheel axis."""
    radius_m = prm[P_RADIUS]
    spin = prm[P_SPIN] != 0.0
    kz, cz = prm[P_KZ], prm[P_CZ]
    for i in range(4):
        s = idx[I_SITE + i]
        ex0, ex1, ex2 = site_xmat[s, 0], site_xmat[s, 3], site_xmat[s, 6]
        ey0, ey1, ey2 = site_xmat[s, 1], site_xmat[s, 4], site_xmat[s, 7]
        ez0, ez1, ez2 = site_xmat[s, 2], site_xmat[s, 5], site_xmat[s, 8]
        a = idx[I_VEL + i]
        u0, u1, u2 = sensordata[a], sensordata[a + 1], sensordata[a + 2]
        v0 = ex0 * u0 + ey0 * u1 + ez0 * u2          # velocity at the slip point in the world frame
        v1 = ex1 * u0 + ey1 * u1 + ez1 * u2
        v2 = ex2 * u0 + ey2 * u1 + ez2 * u2
        n0, n1, n2 = normals[i, 0], normals[i, 1], normals[i, 2]
        tx0, tx1, tx2, ty0, ty1, ty2 = in_plane_axes(ex0, ex1, ex2, n0, n1, n2)
        vx = v0 * tx0 + v1 * tx1 + v2 * tx2
        vy = v0 * ty0 + v1 * ty1 + v2 * ty2
        if kz > 0.0:
            spring = prm[P_FZ_STATIC + i] + kz * (radius_m - gaps[i])
            fz = spring - cz * (v0 * n0 + v1 * n1 + v2 * n2) if spring > 0.0 else 0.0
            if fz < 0.0:
                fz = 0.0
        else:
            fz = sensordata[idx[I_LOAD + i]]
        fx, fy, mz, omega_dot = tyre_force(prm, st, i, vx, vy, fz)
        f0 = fx * tx0 + fy * ty0
        f1 = fx * tx1 + fy * ty1
        f2 = fx * tx2 + fy * ty2
        if kz > 0.0:   # along n through the contact point: no moment about the wheel centre
            f0 += fz * n0
            f1 += fz * n1
            f2 += fz * n2
        bi = idx[I_BODY + i]
        xfrc[bi, 0] = f0
        xfrc[bi, 1] = f1
        xfrc[bi, 2] = f2
        # moment of moving the force from the wheel centre to the contact point, r x F with r = -R n,
        # plus the aligning moment about the normal
        xfrc[bi, 3] = -radius_m * (n1 * f2 - n2 * f1) + mz * n0
        xfrc[bi, 4] = -radius_m * (n2 * f0 - n0 * f2) + mz * n1
        xfrc[bi, 5] = -radius_m * (n0 * f1 - n1 * f0) + mz * n2
        if spin:  # the spin axis passes the drive/brake reaction, not the tyre's: the difference -I domega/dt
            m_spin = -prm[P_INERTIA] * omega_dot
            xfrc[bi, 3] += m_spin * ey0
            xfrc[bi, 4] += m_spin * ey1
            xfrc[bi, 5] += m_spin * ey2


@njit(cache=True, fastmath=False)
def wheel_centres(qpos, hub_pos, susp_axis, susp_qadr, out):
    """World positions (4 x 3) of the wheel centres from ``qpos``: the chassis free joint, the hub
    offsets ``hub_pos`` and the suspension slides along ``susp_axis`` (both in the chassis frame)."""
    px, py, pz = qpos[0], qpos[1], qpos[2]
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    r00 = 1.0 - 2.0 * (y * y + z * z)
    r01 = 2.0 * (x * y - w * z)
    r02 = 2.0 * (x * z + w * y)
    r10 = 2.0 * (x * y + w * z)
    r11 = 1.0 - 2.0 * (x * x + z * z)
    r12 = 2.0 * (y * z - w * x)
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    for k in range(4):
        q = qpos[susp_qadr[k]]
        hx = hub_pos[k, 0] + susp_axis[k, 0] * q
        hy = hub_pos[k, 1] + susp_axis[k, 1] * q
        hz = hub_pos[k, 2] + susp_axis[k, 2] * q
        out[k, 0] = px + r00 * hx + r01 * hy + r02 * hz
        out[k, 1] = py + r10 * hx + r11 * hy + r12 * hz
        out[k, 2] = pz + r20 * hx + r21 * hy + r22 * hz


@njit(cache=True, fastmath=False)
def _lay_planes(qpos, mocap_pos, mocap_quat, prm, G, E, T, R, RP, MU, hint, hub_pos, susp_axis, susp_qadr, plane_ids,
                centres, normals, last, nmax, scratch, gaps):
    """Wheel centres from ``qpos``, then each wheel's contact plane and mu."""
    wheel_centres(qpos, hub_pos, susp_axis, susp_qadr, centres)
    place_contact_planes(G, E, T, R, RP, MU, hint, centres, mocap_pos, mocap_quat, plane_ids, normals,
                         prm[P_MU:P_MU + 4], last, nmax, scratch, gaps)


if tyre._mj_step1 is not None:
    _step1, _step2 = tyre._mj_step1, tyre._mj_step2

    @njit(cache=False)  # calls C functions by address: numba cannot cache it
    def _c_surface_substeps(n, model_ptr, data_ptr, sensordata, site_xmat, xfrc, prm, idx, st, qpos, mocap_pos,
                            mocap_quat, G, E, T, R, RP, MU, hint, hub_pos, susp_axis, susp_qadr, plane_ids, centres,
                            normals, last, nmax, scratch, gaps):
        for _ in range(n):
            _lay_planes(qpos, mocap_pos, mocap_quat, prm, G, E, T, R, RP, MU, hint, hub_pos, susp_axis, susp_qadr,
                        plane_ids, centres, normals, last, nmax, scratch, gaps)
            _step1(model_ptr, data_ptr)
            contact_tyre_step(sensordata, site_xmat, xfrc, prm, idx, st, normals, gaps)
            _step2(model_ptr, data_ptr)
else:
    _c_surface_substeps = None


def _python_surface_substeps(n, model, data, sensordata, site_xmat, xfrc, prm, idx, st, qpos, mocap_pos, mocap_quat,
                             G, E, T, R, RP, MU, hint, hub_pos, susp_axis, susp_qadr, plane_ids, centres, normals,
                             last, nmax, scratch, gaps):
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    for _ in range(n):
        _lay_planes(qpos, mocap_pos, mocap_quat, prm, G, E, T, R, RP, MU, hint, hub_pos, susp_axis, susp_qadr,
                    plane_ids, centres, normals, last, nmax, scratch, gaps)
        step1(model, data)
        contact_tyre_step(sensordata, site_xmat, xfrc, prm, idx, st, normals, gaps)
        step2(model, data)


# ---------------------------------------------------------------------------------------- flat ground, radial tyre
@njit(cache=True, fastmath=False)
def flat_ground_tyre_step(qpos, hub_pos, susp_axis, susp_qadr, centres, normals, gaps, sensordata, site_xmat, xfrc,
                          prm, idx, st):
    """The radial tyre on the flat ground plane z = 0 (``tyre.flat_road_vertical: radial_spring``): each wheel
    centre's height is its gap, the plane's normal is +z, and :func:`contact_tyre_step` gives the forces (the
    wheels collide with nothing: MuJoCo has no contact to solve)."""
    wheel_centres(qpos, hub_pos, susp_axis, susp_qadr, centres)
    for k in range(4):
        gaps[k] = centres[k, 2]
    contact_tyre_step(sensordata, site_xmat, xfrc, prm, idx, st, normals, gaps)


class FlatGround:
    """The wheels' geometry and buffers for :func:`flat_ground_tyre_step` (a flat road or open ground with the
    radial tyre): hub offsets, suspension axes and addresses, the wheel centres, the normals (+z), the gaps."""

    def __init__(self, model: mujoco.MjModel):
        hubs = [model.body(f"{k}_hub").id for k in CORNERS]
        if not all(np.allclose(model.body_quat[b], (1.0, 0.0, 0.0, 0.0)) for b in hubs):
            raise ValueError("flat ground: the hubs must be aligned with the chassis")
        joints = [model.joint(f"{k}_suspension").id for k in CORNERS]
        self.hub_pos = np.array([model.body_pos[b] for b in hubs], dtype=np.float64)
        self.susp_axis = np.array([model.jnt_axis[j] for j in joints], dtype=np.float64)
        self.susp_qadr = np.array([model.jnt_qposadr[j] for j in joints], np.int64)
        self.centres = np.zeros((4, 3))
        self.normals = np.zeros((4, 3))
        self.normals[:, 2] = 1.0
        self.gaps = np.zeros(4)

    def arrays(self) -> tuple:
        return self.hub_pos, self.susp_axis, self.susp_qadr, self.centres, self.normals, self.gaps

    def copy(self) -> "FlatGround":
        new = object.__new__(FlatGround)
        new.__dict__.update(self.__dict__)
        new.centres, new.gaps = self.centres.copy(), self.gaps.copy()
        return new


@njit(cache=True)
def _c_flat_substeps(n, step1, step2, model_ptr, data_ptr, qpos, hub_pos, susp_axis, susp_qadr, centres, normals, gaps,
                     sensordata, site_xmat, xfrc, prm, idx, st):
    for _ in range(n):
        tyre.call_md(step1, model_ptr, data_ptr)
        flat_ground_tyre_step(qpos, hub_pos, susp_axis, susp_qadr, centres, normals, gaps, sensordata, site_xmat, xfrc,
                              prm, idx, st)
        tyre.call_md(step2, model_ptr, data_ptr)


def _python_flat_substeps(n, model, data, qpos, hub_pos, susp_axis, susp_qadr, centres, normals, gaps, sensordata,
                          site_xmat, xfrc, prm, idx, st):
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    for _ in range(n):
        step1(model, data)
        flat_ground_tyre_step(qpos, hub_pos, susp_axis, susp_qadr, centres, normals, gaps, sensordata, site_xmat, xfrc,
                              prm, idx, st)
        step2(model, data)


class FlatRadialSubstepLoop(SubstepLoop):
    """:class:`~neurodob.vehicle.tyre.SubstepLoop` on flat ground with the radial tyre (:func:`flat_ground_tyre_step`).
    The C path calls libmujoco by address from cached compiled code; both paths give the same results."""

    def __init__(self, model, data, tyres, ground: FlatGround, path: str | None = None):
        self.ground = ground
        super().__init__(model, data, tyres, path)

    def _loops(self):
        addr = tyre.step_addresses()
        if addr is None:
            return None, _python_flat_substeps

        def c_loop(n, model_ptr, data_ptr, *arrays, _a=addr):
            _c_flat_substeps(n, _a[0], _a[1], model_ptr, data_ptr, *arrays)
        return c_loop, _python_flat_substeps

    def _arrays(self, model, data, tyres) -> tuple:
        return (data.qpos,) + self.ground.arrays() + super()._arrays(model, data, tyres)


class SurfaceSubstepLoop(SubstepLoop):
    """:class:`~neurodob.vehicle.tyre.SubstepLoop` on a 3-D road: each physics step first lays the
    contact planes, and the tyre forces act in them (the module docstring). Same two paths."""

    def __init__(self, model, data, tyres, contact: "RoadContact", path: str | None = None):
        self.contact = contact
        super().__init__(model, data, tyres, path)

    def _loops(self):
        return _c_surface_substeps, _python_surface_substeps

    def _arrays(self, model, data, tyres) -> tuple:
        c = self.contact
        P = c.packed
        return super()._arrays(model, data, tyres) + (
            data.qpos, data.mocap_pos, data.mocap_quat, P.G, P.E, P.T, P.R, P.RP, P.MU, c.hint, c.hub_pos,
            c.susp_axis, c.susp_qadr, c.plane_ids, c.centres, c.normals, P.last, P.nmax, c.scratch, c.gaps)


class RoadContact:
    """The plant's side of a 3-D road: the packed road, the wheels' geometry and the buffers the
    compiled loop works in. ``normals`` (4 x 3): the contact-plane normals of the last physics step
    (FL, FR, RL, RR); ``gaps`` (4,): the wheel centres' heights above them [m]; ``hint``: each wheel's
    grid interval (where the next search starts)."""

    def __init__(self, model: mujoco.MjModel, road):
        self.road = road
        self.packed = road.packed
        hubs = [model.body(f"{k}_hub").id for k in CORNERS]
        if not all(np.allclose(model.body_quat[b], (1.0, 0.0, 0.0, 0.0)) for b in hubs):
            raise ValueError("contact surface: the hubs must be aligned with the chassis")
        joints = [model.joint(f"{k}_suspension").id for k in CORNERS]
        self.hub_pos = np.array([model.body_pos[b] for b in hubs], dtype=np.float64)
        self.radius_m = float(model.geom_size[model.geom(f"{CORNERS[0]}_wheel").id][0])   # sphere wheels
        self.susp_axis = np.array([model.jnt_axis[j] for j in joints], dtype=np.float64)
        self.susp_qadr = np.array([model.jnt_qposadr[j] for j in joints], np.int64)
        self.plane_ids = np.array([model.body_mocapid[model.body(f"road_contact_{k}_wheel").id] for k in CORNERS],
                                  np.int64)
        self.hint = np.zeros(4, np.int64)
        self.centres = np.zeros((4, 3))
        self.normals = np.zeros((4, 3))
        self.normals[:, 2] = 1.0
        self.scratch = np.zeros(9)
        self.gaps = np.zeros(4)

    def copy(self) -> "RoadContact":
        """Independent buffers (the hints and last normals), the road and geometry shared."""
        new = object.__new__(RoadContact)
        new.__dict__.update(self.__dict__)
        new.hint, new.centres, new.normals, new.scratch, new.gaps = (
            self.hint.copy(), self.centres.copy(), self.normals.copy(), self.scratch.copy(), self.gaps.copy())
        return new

    def reset(self, data: mujoco.MjData, prm) -> None:
        """Search every wheel's foot point afresh and lay the planes for ``data.qpos`` (call before
        ``mj_forward``); ``prm``: the tyre kernel's parameters (their mu is set per wheel)."""
        P = self.packed
        wheel_centres(data.qpos, self.hub_pos, self.susp_axis, self.susp_qadr, self.centres)
        for k in range(4):
            # the nearest centreline node in 3-D (in plan only, a road that passes over itself gave the level
            # above or below: a 1 km-radius loop climbing 1 % started the wheels on the upper level)
            x, y, z = self.centres[k, 0], self.centres[k, 1], self.centres[k, 2]
            d2 = (P.G[:, 1] - x) ** 2 + (P.G[:, 2] - y) ** 2 + (P.T[:, 0] - z) ** 2
            self.hint[k] = int(min(np.argmin(d2), P.last))
        _lay_planes(data.qpos, data.mocap_pos, data.mocap_quat, prm, P.G, P.E, P.T, P.R, P.RP, P.MU, self.hint,
                    self.hub_pos, self.susp_axis, self.susp_qadr, self.plane_ids, self.centres, self.normals, P.last,
                    P.nmax, self.scratch, self.gaps)

    def start_pose(self, s0_m: float, e_y0_m: float, e_psi0_rad: float, cg_height_m: float):
        """Free-joint ``(pos (3,), quat (4,), forward (3,))`` of a car standing on the lane surface at
        ``s0_m`` with offset ``e_y0_m`` and heading error ``e_psi0_rad`` (its CG ``cg_height_m`` above
        the surface along the lane's normal). On a rough road the car stands on the plane fitted
        (least squares) through the roughness under its four wheels: raised, pitched and rolled by it,
        so no wheel starts in the air or pressed into the road (the suspensions take the twist)."""
        road = self.road
        t, lat, nrm = (np.asarray(v, dtype=float) for v in road.frame_at(s0_m))
        crown = float(road.crown_at(s0_m))
        a = crown if e_y0_m < road.crown_line_m else -crown
        le = (lat + a * nrm) / math.hypot(1.0, a)
        ne = (nrm - a * lat) / math.hypot(1.0, a)
        p = np.asarray(road.position(s0_m, e_y0_m, roughness=False)) + cg_height_m * ne
        c, s = math.cos(e_psi0_rad), math.sin(e_psi0_rad)
        fwd = c * t + s * le
        left = -s * t + c * le
        rot = np.column_stack([fwd, left, ne])
        if road.roughness is not None:
            p, rot = self._settle_on_wheels(p, rot)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        return p, quat, fwd


    def _settle_on_wheels(self, p, rot, rounds: int = 3):
        """The pose ``(p, rot)`` moved along its normal and tilted until the plane fitted (least squares,
        ``a + g_x x + g_y y`` over the hubs' chassis-frame x, y) through the four wheel centres' heights
        above the surface less the wheel radius is zero: the tyre springs start at their static
        deflection, up to the twist the four points leave."""
        basis = np.column_stack([np.ones(4), self.hub_pos[:, 0], self.hub_pos[:, 1]])
        for _ in range(rounds):
            gaps = np.empty(4)
            for k in range(4):
                centre = p + rot @ self.hub_pos[k]
                foot = self.packed.surface_under(*centre)
                gaps[k] = np.dot(centre - foot[:3], foot[3:6])
            a, gx, gy = np.linalg.lstsq(basis, gaps - self.radius_m, rcond=None)[0]
            fwd, left, ne = rot[:, 0], rot[:, 1], rot[:, 2]
            p = p - a * ne
            fwd = fwd - gx * ne
            fwd = fwd / np.linalg.norm(fwd)
            left = left - gy * ne
            left = left - np.dot(left, fwd) * fwd
            left = left / np.linalg.norm(left)
            rot = np.column_stack([fwd, left, np.cross(fwd, left)])
        return p, rot


def observe_3d(tracker, q: list, v: list, chassis_xmat: list):
    """Lane-relative signals on a 3-D road from ``qpos``/``qvel`` (python lists) and the chassis
    rotation (row-major, 9 floats): ``(s, e_y, e_y_dot, e_psi, e_psi_dot, curvature, v_x, v_y, r)``
    (:meth:`~neurodob.road.geometry.FrenetTracker.update_3d`)."""
    m = chassis_xmat
    w0, w1, w2 = v[3], v[4], v[5]          # free-joint angular velocity: body frame
    omega = (m[0] * w0 + m[1] * w1 + m[2] * w2, m[3] * w0 + m[4] * w1 + m[5] * w2, m[6] * w0 + m[7] * w1 + m[8] * w2)
    return tracker.update_3d((q[0], q[1], q[2]), (m[0], m[3], m[6]), (v[0], v[1], v[2]), omega)
