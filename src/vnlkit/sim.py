"""Independent physics: MuJoCo (MJCF) and ROS (URDF) models, and cross-validation against MuJoCo.

Optional extra ``sim`` (``pip install 'vnlkit[sim]'``); mujoco is imported only
inside the functions that need it.

The MJCF model makes every rolling joint exact: disk k carries two hinges about
joint k's rolling axis, one through the lower face's cylinder centre and one
through the upper face's, coupled 1:1 by a joint equality.  MuJoCo applies a
body's joints in order, each about its own anchor in the already-moved frame,
so the pair composes to ``Tz(-r) Q Tz(2r) Q Tz(-r)`` -- the rolling transform.
Each tendon is a spatial tendon through sites at its hole exits (its length
is then exactly vnlkit's), driven by one motor whose ``ctrl`` is the tension
in N (gear -1: a positive tension shortens the tendon).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from ._io import load
from ._kinematics import _sag

__all__ = ["to_mjcf", "export_mjcf", "to_urdf", "export_urdf", "mujoco_equilibrium", "MujocoEquilibrium",
           "validate_against_mujoco"]


def _f(x) -> str:
    return repr(float(x))


def _v(*xs) -> str:
    return " ".join(_f(x) for x in xs)


def _disk_inertia(mass, L, c):
    """Diagonal inertia of a solid cylinder about its centre (a close stand-in for the curved disk)."""
    ixx = mass * (3 * c * c + L * L) / 12
    return ixx, ixx, mass * c * c / 2


def to_mjcf(manipulator, loads=None, *, damping: float | None = None, armature: float | None = None,
            timestep: float = 2e-4, tension_limit: float = 100.0) -> str:
    """The manipulator as an MJCF model (a string).

    Bodies ``disk0`` (fixed) .. ``diskN``, each with its frame at its bottom
    apex (world-aligned when straight); hinges ``j{k}a``/``j{k}b`` with
    ``phi_k = q(j{k}a) + q(j{k}b)``; tendons ``t{j}`` with motors ``T{j}`` in the
    manipulator's tendon order; a site ``tip`` at the tip frame.  Gravity is the
    manipulator's ``[loads]`` gravity (or ``loads.gravity``); a tip force or
    moment is not part of a model (apply it with ``xfrc_applied``).

    Parameters
    ----------
    damping, armature : float, optional
        Per hinge, N m s/rad and kg m^2.  By default ``0.1 s`` times the
        smallest joint stiffness at unit tensions, and 2e-6 kg m^2: from the
        straight pose every Table I case comes to rest within 10 s of simulated
        time (joint angles within 3e-5 deg of the static equilibrium; with
        gravity within 0.04 deg -- slower only near a buckling load, where the
        stiffness itself vanishes).
    timestep : float
        s.
    tension_limit : float
        N, the motors' control range ``[0, tension_limit]``.
    """
    m = load(manipulator)
    if loads is None:
        loads = m.loads
    g = (0.0, 0.0, 0.0) if loads is None else loads.gravity
    masses = m.masses
    L, c, r = m.disk_lengths, m.disk_radii, m.curve_radii
    # default damping: the slowest mode of a unit-tension chain relaxes in well under a second
    if armature is None:
        armature = 2e-6
    if damping is None:
        ones = np.ones(m.n_tendons)
        k_unit = 0.5 * np.hypot(ones @ m.crossing_offsets, ones @ m.crossing_heights).min()
        damping = max(1e-5, 0.1 * k_unit)
    out = ['<mujoco model=' + quoteattr(m.name or "vnlkit") + '>',
           '  <!-- written by vnlkit: SI units; rolling joints as coupled hinge pairs; ctrl = tension in N -->',
           '  <compiler angle="radian" autolimits="true"/>',
           f'  <option timestep="{_f(timestep)}" gravity="{_v(*g)}" integrator="implicitfast">',
           '    <flag contact="disable"/>',
           '  </option>',
           f'  <default><joint damping="{_f(damping)}" armature="{_f(armature)}"/>'
           '<geom contype="0" conaffinity="0" rgba="0.8 0.8 0.85 1"/>'
           '<equality solref="0.0008 1" solimp="0.99 0.999 0.0001"/></default>',
           '  <worldbody>']
    indent = "    "

    def disk_contents(i, ind):
        lines = []
        mass = max(float(masses[i]), 1e-9)
        ix, iy, iz = _disk_inertia(mass, L[i], c[i])
        lines.append(f'{ind}<inertial pos="0 0 {_f(L[i] / 2)}" mass="{_f(mass)}" diaginertia="{_v(ix, iy, iz)}"/>')
        lines.append(f'{ind}<geom name="disk{i}_geom" type="cylinder" size="{_v(c[i], L[i] / 2)}" '
                     f'pos="0 0 {_f(L[i] / 2)}" mass="0"/>')
        for j in range(m.n_tendons):
            e = int(m.tendon_end_disks[j])
            if i > e:
                continue
            x, y = m.tendon_offsets[j] * math.cos(m.tendon_angles[j]), m.tendon_offsets[j] * math.sin(m.tendon_angles[j])
            if i >= 1:  # entry on the bottom face (joint i)
                zb = _sag(r[i - 1], m.lateral_offsets[j, i - 1])
                lines.append(f'{ind}<site name="t{j}_d{i}_in" pos="{_v(x, y, zb)}" size="0.0003"/>')
            else:  # the base's flat bottom face
                lines.append(f'{ind}<site name="t{j}_d0_in" pos="{_v(x, y, 0.0)}" size="0.0003"/>')
            zt = L[i] - (_sag(r[i], m.lateral_offsets[j, i]) if i < m.n_joints else 0.0)
            lines.append(f'{ind}<site name="t{j}_d{i}_out" pos="{_v(x, y, zt)}" size="0.0003"/>')
        if i == m.n_joints:
            lines.append(f'{ind}<site name="tip" pos="0 0 {_f(L[i])}" size="0.0005"/>')
        return lines

    out.append(f'{indent}<body name="disk0" pos="0 0 0">')
    out += disk_contents(0, indent + "  ")
    depth = 1
    for k in range(1, m.n_disks):
        ind = indent + "  " * depth
        th = m.joint_orientations[k - 1]
        ax = _v(math.cos(th), math.sin(th), 0.0)
        out.append(f'{ind}<body name="disk{k}" pos="0 0 {_f(L[k - 1])}">')
        out.append(f'{ind}  <joint name="j{k}a" type="hinge" pos="0 0 {_f(-r[k - 1])}" axis="{ax}"/>')
        out.append(f'{ind}  <joint name="j{k}b" type="hinge" pos="0 0 {_f(r[k - 1])}" axis="{ax}"/>')
        out += disk_contents(k, ind + "  ")
        depth += 1
    for k in range(m.n_disks - 1, -1, -1):
        out.append(indent + "  " * k + "</body>")
    out.append("  </worldbody>")
    out.append("  <equality>")
    for k in range(1, m.n_disks):
        out.append(f'    <joint name="roll{k}" joint1="j{k}b" joint2="j{k}a" polycoef="0 1 0 0 0"/>')
    out.append("  </equality>")
    out.append("  <tendon>")
    for j in range(m.n_tendons):
        e = int(m.tendon_end_disks[j])
        out.append(f'    <spatial name="t{j}" width="0.0002">')
        for i in range(e + 1):
            out.append(f'      <site site="t{j}_d{i}_in"/>')
            out.append(f'      <site site="t{j}_d{i}_out"/>')
        out.append("    </spatial>")
    out.append("  </tendon>")
    out.append("  <actuator>")
    for j in range(m.n_tendons):
        out.append(f'    <motor name="T{j}" tendon="t{j}" gear="-1" ctrlrange="0 {_f(tension_limit)}"/>')
    out.append("  </actuator>")
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


def export_mjcf(manipulator, path, loads=None, **options) -> None:
    """Write :func:`to_mjcf` to ``path``."""
    from ._atomic import write_text

    write_text(path, to_mjcf(manipulator, loads, **options))


@dataclass(frozen=True)
class MujocoEquilibrium:
    """A static equilibrium found in MuJoCo.

    Attributes
    ----------
    joint_angles : ndarray, shape (n_joints,)
        rad, ``q(j{k}a) + q(j{k}b)``.
    tip_pose : ndarray, shape (4, 4)
        m, of the ``tip`` site, in vnlkit's world frame.
    residual : float
        N m, the largest generalised-force imbalance (static) or joint speed
        (rad/s, simulated) at the end.
    method : str
        ``"static"`` or ``"simulate"``.
    """

    joint_angles: np.ndarray
    tip_pose: np.ndarray
    residual: float
    method: str


def _model(m, loads):
    import mujoco

    model = mujoco.MjModel.from_xml_string(to_mjcf(m, loads))
    return mujoco, model, mujoco.MjData(model)


def _hinge_addresses(mujoco, model, n, table):
    """Addresses in ``table`` (``model.jnt_dofadr`` or ``model.jnt_qposadr``) of hinges ``j{k}a`` and ``j{k}b``."""
    def addr(suffix):
        return np.array([table[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"j{k}{suffix}")]
                         for k in range(1, n + 1)])
    return addr("a"), addr("b")


def _tip(mujoco, model, data):
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    T = np.eye(4)
    T[:3, :3] = data.site_xmat[sid].reshape(3, 3)
    T[:3, 3] = data.site_xpos[sid]
    return T


def mujoco_equilibrium(manipulator, tensions, loads=None, *, method: str = "static", start=None,
                       sim_time: float = 10.0, tol: float = 1e-12) -> MujocoEquilibrium:
    """Solve the equilibrium with MuJoCo's own kinematics, tendons, actuators and gravity.

    ``method="static"``: Newton (``scipy.optimize.root``, finite-difference
    Jacobian) on MuJoCo's generalised forces projected on the rolling
    coordinates (each joint's two hinges moved together), computed by
    ``mj_forward`` at zero velocity: actuator forces, minus the bias (gravity),
    plus the tip wrench through ``mj_applyFT``.  ``method="simulate"``: step the
    damped model from the straight pose for ``sim_time`` seconds with the
    controls set and the tip wrench in ``xfrc_applied``.
    """
    from scipy import optimize

    m = load(manipulator)
    if loads is None:
        loads = m.loads
    mujoco, model, data = _model(m, loads)
    n = m.n_joints
    da, db = _hinge_addresses(mujoco, model, n, model.jnt_dofadr)
    qa, qb = _hinge_addresses(mujoco, model, n, model.jnt_qposadr)
    data.ctrl[:] = np.asarray(tensions, float)
    tip_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"disk{n}")
    F = np.zeros(3) if loads is None else np.asarray(loads.tip_force, float)
    M = np.zeros(3) if loads is None else np.asarray(loads.tip_moment, float)
    points = [] if loads is None else list(loads.point_forces)

    gravity = model.opt.gravity.copy()

    def external(qfrc, scale=1.0):
        if np.any(F) or np.any(M):
            mujoco.mj_applyFT(model, data, scale * F, scale * M, _tip(mujoco, model, data)[:3, 3], tip_body, qfrc)
        for p in points:
            if p.disk == 0:
                continue
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"disk{p.disk}")
            R = data.xmat[bid].reshape(3, 3)
            # vnlkit disk frame = body frame shifted to mid-length
            point = data.xpos[bid] + R @ (np.asarray(p.point) + [0, 0, m.disk_lengths[p.disk] / 2])
            mujoco.mj_applyFT(model, data, scale * np.asarray(p.force), np.zeros(3), point, bid, qfrc)

    if method == "static":
        def residual(half, scale):
            model.opt.gravity[:] = scale * gravity
            data.qpos[:] = 0
            data.qpos[qa] = half
            data.qpos[qb] = half
            data.qvel[:] = 0
            mujoco.mj_forward(model, data)
            f = data.qfrc_actuator - data.qfrc_bias
            ext = np.zeros(model.nv)
            external(ext, scale)
            f = f + ext
            return f[da] + f[db]

        # from the straight pose by default (nothing of vnlkit's solution is used), without the loads
        # first, then ramping them up: the branch the manipulator follows as the loads grow
        half = np.zeros(n) if start is None else np.asarray(start, float) / 2
        loaded = bool(np.any(gravity) or np.any(F) or np.any(M) or points)
        for scale in ((0.0, 0.125, 0.25, 0.5, 0.75, 1.0) if loaded else (1.0,)):
            sol = optimize.root(residual, half, args=(scale,), method="hybr", tol=tol, options={"xtol": 1e-14})
            half = sol.x
        res = float(np.abs(residual(half, 1.0)).max())
        return MujocoEquilibrium(2 * half, _tip(mujoco, model, data), res, "static")
    if method == "simulate":
        data.qpos[:] = 0
        if start is not None:
            data.qpos[qa] = np.asarray(start) / 2
            data.qpos[qb] = np.asarray(start) / 2
        mujoco.mj_forward(model, data)
        steps = int(round(sim_time / model.opt.timestep))
        for _ in range(steps):
            data.xfrc_applied[:] = 0
            if np.any(F) or np.any(M) or points:
                qf = np.zeros(model.nv)
                external(qf)
                data.qfrc_applied[:] = qf
            mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)
        phi = data.qpos[qa] + data.qpos[qb]
        return MujocoEquilibrium(phi, _tip(mujoco, model, data), float(np.abs(data.qvel).max()), "simulate")
    raise ValueError(f"Expected `method` 'static' or 'simulate', got {method!r}")


def validate_against_mujoco(manipulator, tensions, loads=None, *, method: str = "static"):
    """``(max |joint-angle difference| rad, tip-position difference m, vnlkit result, MuJoCo result)``."""
    from ._statics import solve

    m = load(manipulator)
    ours = solve(m, tensions, loads=loads)
    theirs = mujoco_equilibrium(m, tensions, loads if loads is not None else m.loads, method=method)
    dphi = float(np.abs(ours.joint_angles - theirs.joint_angles).max())
    dtip = float(np.linalg.norm(ours.tip_pose[:3, 3] - theirs.tip_pose[:3, 3]))
    return dphi, dtip, ours, theirs


def to_urdf(manipulator) -> str:
    """The manipulator as a URDF robot (cylinder geometry): :func:`vnlkit.ros.to_urdf`, which documents it."""
    from .ros import to_urdf as _to_urdf

    return _to_urdf(manipulator)


def export_urdf(manipulator, path) -> None:
    """Write :func:`to_urdf` to ``path``: :func:`vnlkit.ros.export_urdf`."""
    from .ros import export_urdf as _export_urdf

    _export_urdf(manipulator, path)
