"""Independent physics: MuJoCo (MJCF) and ROS (URDF) models, and cross-validation against MuJoCo.

Optional extra ``sim`` (``pip install 'vnlkit[sim]'``); mujoco is imported only
inside the functions that need it.

The MJCF model makes every rolling joint exact: disk k carries two hinges about
joint k's rolling axis, one through the lower face's circle centre (radius
``R_L``, the top of disk k-1) and one through the upper face's (``R_U``, the
bottom of disk k), coupled by a joint equality in the ratio of the radii.
MuJoCo applies a body's joints in order, each about its own anchor in the
already-moved frame: the first turns the line of centres by
``phi R_U / (R_L + R_U)`` about the lower centre, the second the disk by the
rest, ``phi R_L / (R_L + R_U)``, about the upper centre -- rolling without slip
(equal arcs), and for equal circles ``Tz(-r) Q Tz(2r) Q Tz(-r)``.  Faces that
are not circles (ellipses, profiles) have no exact hinge form: :func:`to_mjcf`
refuses them with a :class:`vnlkit.GeometryError` naming the joint.
Each tendon is a spatial tendon through sites at its hole exits (its length
is then exactly vnlkit's), driven by one motor whose ``ctrl`` is the tension
in N (gear -1: a positive tension shortens the tendon).

Names and frames in the MJCF (SI units; the same in every export)
------------------------------------------------------------------
* Body ``disk{i}``, i = 0 .. n (``disk0`` fixed, a child of the world at its
  origin; ``disk{k}`` a child of ``disk{k-1}``).  **Its frame sits at the apex
  of the disk's bottom face, on the disk's axis, axes parallel to the world's
  when every joint is straight** -- vnlkit's disk frame (mid-length) shifted by
  ``-L_i/2`` along its own ``z``.  ``disk0``'s frame is vnlkit's world frame.
  Straight, ``disk{k}`` sits ``L_{k-1}`` above ``disk{k-1}``.  Each body's
  inertial frame (``xipos``) is vnlkit's disk frame.
* Hinges ``j{k}a`` (anchor ``R_L`` below ``disk{k}``'s frame: the lower face's
  circle centre) and ``j{k}b`` (``R_U`` above: the upper face's), axis
  ``(cos theta_k, sin theta_k, 0)``; ``phi_k = q(j{k}a) + q(j{k}b)``, with
  ``q(j{k}a) = phi_k R_U / (R_L + R_U)`` (each half for equal circles).
  Equality ``roll{k}``: ``q(j{k}b) = (R_L / R_U) q(j{k}a)``.
* Sites ``t{j}_d{i}_in`` / ``t{j}_d{i}_out``: tendon j's hole in the bottom /
  top face of disk i (at the faces' depths, ``manipulator.face_depths``); ``tip``: the tip frame (centre of the distal disk's top
  face, vnlkit's ``tip_pose``).
* Spatial tendons ``t{j}`` (the file's tendon order) and fixed tendons
  ``slip{k} = (2 R_L q(j{k}a) - 2 R_U q(j{k}b)) / (R_L + R_U)`` (the difference
  of the arcs rolled on the two faces over their mean radius, ``q(j{k}a) - q(j{k}b)``
  for equal circles: zero on the rolling motion; a damper).
* Motors ``T{j}`` on ``t{j}``: ``ctrl`` = tension, N, range ``[0, tension_limit]``.  With
  ``actuation="displacement"`` instead: elastic actuators ``D{j}`` (below), ``ctrl`` = displacement, m.
* Sensors: ``t{j}_length`` (``tendonpos``, m), ``T{j}_tension``
  (``actuatorfrc``, N), ``tip_pos`` (``framepos`` of ``tip``, m, world) and
  ``tip_quat`` (``framequat``, ``(w, x, y, z)``, world).
* Keyframe ``straight``: every ``qpos`` 0 (the straight pose).
* Geoms ``disk{i}_geom``: a cylinder, or with ``meshes``/``contacts`` a mesh
  ``disk{i}_mesh`` of the curved disk; with ``contacts`` the pairs
  ``disk{k-1}``/``disk{k}`` are excluded (``<exclude>``), so only non-adjacent
  disks collide.

Displacement actuation (``actuation="displacement"``)
-----------------------------------------------------
Tendon j becomes a tension-only spring of stiffness ``k_j`` whose rest length
moves with the actuator (docs/model.md, section 7): actuator ``D{j}`` on
``t{j}`` is a ``general`` actuator with ``gear -1`` (its length is ``-L_j``),
``gainprm = k_j`` and an affine bias ``biasprm = (-k_j r_j, -k_j, 0)``, so its
force is ``k_j (ctrl + L_j - r_j)`` with the rest length at zero displacement
``r_j = l_j(0) - T0_j / k_j`` (``l_j(0)`` the straight path length, exactly
vnlkit's), i.e. ``T0_j + k_j (delta_j + Delta l_j)``, and ``forcerange``
``[0, 1e9]`` N (``forcelimited``) clamps it at 0: a slack tendon pulls nothing.
This is the constitutive law exactly, with ``ctrl = delta_j`` (m, + = pulled
in).  (MuJoCo's tendon spring with a dead band, ``springlength="0 r"``, is the
same tension-only spring, but its rest length is a model constant, not a
control: the actuator form makes the displacement the control.)  Sensors
``T{j}_tension`` (``actuatorfrc`` of ``D{j}``) read the tensions.

Straight joints and coincident sites
------------------------------------
A tendon whose holes lie on joint k's contact line (lateral offset
``y_jk = 0``, e.g. two of paper-2's four tendons at every joint) has no sag
there, so its two sites across the joint coincide when the joint is straight
(for ``y != 0`` they sit ``2 r (1 - cos psi)`` apart).  The span's length is
then a cone in the slip coordinate ``q(j{k}a) - q(j{k}b)``: the tendon pulls on
slip with a force of order ``T r`` whose sign flips as slip crosses zero, the
soft equality lets a fraction of it through, and the time stepping pumps
energy in at every sign flip.  The model used to chatter there at ~1e-2 rad/s
forever.  No exact placement of the sites avoids the cone (any relative
motion but the rolling one separates two points that coincide on the contact
line), so the slip itself is held harder: the equality at MuJoCo's stiffest
impedance (``solimp`` 0.9999: 1e-4 leaks through, down from 1e-2) and time
constant (two steps), and a damper on each slip coordinate (``slip_damping``,
the contact's resistance to slip; integrated implicitly by ``implicitfast``;
it does no work on the rolling motion).  What is left is a limit cycle of
slip below 3e-9 rad at up to 2.2e-7 rad/s (every Table I case, 10 s from
straight: at most 2.2e-7 rad/s over the last second, angles within 3e-9 deg
of vnlkit's), which :data:`SETTLE_SPEED` = 1e-6 rad/s separates from a model
that has not come to rest: :func:`mujoco_equilibrium` reports ``settled``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from ._io import load
from .ros import circle_radii, hinge_shares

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
            slip_damping: float | None = None, timestep: float = 5e-4, tension_limit: float = 100.0,
            meshes: bool = False, contacts: bool = False, actuation: str = "tension", stiffnesses=None,
            pretensions=None) -> str:
    """The manipulator as an MJCF model (a string).

    Bodies ``disk0`` (fixed) .. ``diskN``, each with its frame at its bottom
    apex (world-aligned when straight; see the module docstring); hinges
    ``j{k}a``/``j{k}b`` with ``phi_k = q(j{k}a) + q(j{k}b)``, coupled by the
    equality ``roll{k}``; tendons ``t{j}`` with motors ``T{j}`` in the
    manipulator's tendon order; fixed tendons ``slip{k}`` (the slip
    coordinate, a damper); a site ``tip`` at the tip frame; sensors and the
    keyframe ``straight`` (all ``qpos`` 0) listed in the module docstring.
    Gravity is the manipulator's ``[loads]`` gravity (or ``loads.gravity``); a
    tip force or moment is not part of a model (apply it with ``xfrc_applied``).
    Every joint's two faces must be circles (of any radii); otherwise a
    :class:`vnlkit.GeometryError` names the first joint that is not.

    Parameters
    ----------
    damping, armature : float, optional
        Per hinge, N m s/rad and kg m^2.  By default ``0.3 s`` times the
        smallest joint stiffness at unit tensions, and 6e-5 kg m^2.
    slip_damping : float, optional
        N m s/rad on each slip coordinate ``q(j{k}a) - q(j{k}b)`` (the fixed
        tendon ``slip{k}``; the rolling contact forbids slip), by default
        ``3e4 * damping``.  With the defaults every Table I case, with or
        without gravity and a tip force, settles from the straight pose within
        10 s (see :func:`mujoco_equilibrium` and the module docstring).
    timestep : float
        s.
    tension_limit : float
        N, the motors' control range ``[0, tension_limit]``.
    meshes : bool
        Each disk's geom is a mesh of its shape (curved faces, side wall; MuJoCo
        takes the convex hull, which is the disk without its holes) instead of
        a cylinder.  Geoms are massless either way (the inertia is explicit).
    contacts : bool
        Implies ``meshes``; enables collisions between the disk meshes of
        non-adjacent disks only (adjacent pairs, which touch along the rolling
        contact line, are excluded with ``<exclude>``); frictionless
        (``condim="1"``).  vnlkit's statics has no such contacts: use it to
        see where a commanded shape would make disks collide.
    actuation : str
        ``"tension"`` (motors ``T{j}``, ``ctrl`` = tension, N) or
        ``"displacement"`` (elastic tension-only actuators ``D{j}``, ``ctrl`` =
        displacement, m, + = pulled in; see the module docstring).  The latter
        needs every tendon's stiffness.
    stiffnesses, pretensions : array_like, shape (n_tendons,), optional
        N/m and N for ``actuation="displacement"``, instead of the manipulator's.
    """
    m = load(manipulator)
    if actuation not in ("tension", "displacement"):
        raise ValueError(f"Expected `actuation` 'tension' or 'displacement', got {actuation!r}")
    elastic = None
    if actuation == "displacement":
        from ._actuation import _elastic

        elastic = _elastic(m, stiffnesses, pretensions)
    RL, RU = circle_radii(m, "MJCF export")
    if loads is None:
        loads = m.loads
    meshes = meshes or contacts
    g = (0.0, 0.0, 0.0) if loads is None else loads.gravity
    masses = m.masses
    L, c = m.disk_lengths, m.disk_radii
    fd = m.face_depths  # (n_tendons, n_joints, 2): lower and upper face depth at each hole
    # default damping: the slowest mode of a unit-tension chain relaxes in well under a second
    if armature is None:
        armature = 6e-5
    if damping is None:
        ones = np.ones(m.n_tendons)
        if m.equal_circles:
            k_unit = 0.5 * np.hypot(ones @ m.crossing_offsets, ones @ m.crossing_heights).min()
        else:  # the joints' stiffness at unit tensions, straight: sum_j g''_jk(0)
            from ._faces import span_terms

            k_unit = float(np.abs(ones @ span_terms(m, np.zeros(m.n_joints))[2]).min())
        damping = max(3e-5, 0.3 * k_unit)
    if slip_damping is None:
        slip_damping = 3e4 * damping
    ctrl = ("ctrl = tension in N" if elastic is None else
            "elastic tension-only tendons, ctrl = actuator displacement in m (+ = pulled in)")
    out = ['<mujoco model=' + quoteattr(m.name or "vnlkit") + '>',
           f'  <!-- written by vnlkit: SI units; rolling joints as coupled hinge pairs; {ctrl} -->',
           '  <compiler angle="radian" autolimits="true"/>',
           f'  <option timestep="{_f(timestep)}" gravity="{_v(*g)}" integrator="implicitfast">',
           '    <flag contact="disable"/>' if not contacts else '    <!-- contacts between non-adjacent disks -->',
           '  </option>',
           f'  <default><joint damping="{_f(damping)}" armature="{_f(armature)}"/>'
           '<geom contype="0" conaffinity="0" rgba="0.8 0.8 0.85 1"/>'
           # MuJoCo's stiffest impedance (0.9999, 1e-4 of the tendons' pull on the slip coordinate leaks
           # through) and its shortest time constant (2 steps)
           f'<equality solref="{_f(2 * timestep)} 1" solimp="0.9999 0.9999 0.001"/></default>']
    if meshes:
        from ._mesh import disk_mesh

        out.append('  <asset>')
        for i in range(m.n_disks):
            verts, _ = disk_mesh(m, i, around=48, rings=1)
            out.append(f'    <mesh name="disk{i}_mesh" vertex="{_v(*verts.ravel())}"/>')
        out.append('  </asset>')
    out.append('  <worldbody>')
    indent = "    "

    def disk_contents(i, ind):
        lines = []
        mass = max(float(masses[i]), 1e-9)
        ix, iy, iz = _disk_inertia(mass, L[i], c[i])
        lines.append(f'{ind}<inertial pos="0 0 {_f(L[i] / 2)}" mass="{_f(mass)}" diaginertia="{_v(ix, iy, iz)}"/>')
        if meshes:
            collide = ' contype="1" conaffinity="1" condim="1"' if contacts else ""
            lines.append(f'{ind}<geom name="disk{i}_geom" type="mesh" mesh="disk{i}_mesh" mass="0"{collide}/>')
        else:
            lines.append(f'{ind}<geom name="disk{i}_geom" type="cylinder" size="{_v(c[i], L[i] / 2)}" '
                         f'pos="0 0 {_f(L[i] / 2)}" mass="0"/>')
        for j in range(m.n_tendons):
            e = int(m.tendon_end_disks[j])
            if i > e:
                continue
            x, y = m.tendon_offsets[j] * math.cos(m.tendon_angles[j]), m.tendon_offsets[j] * math.sin(m.tendon_angles[j])
            if i >= 1:  # entry on the bottom face (joint i's upper face)
                zb = fd[j, i - 1, 1]
                lines.append(f'{ind}<site name="t{j}_d{i}_in" pos="{_v(x, y, zb)}" size="0.0003"/>')
            else:  # the base's flat bottom face
                lines.append(f'{ind}<site name="t{j}_d0_in" pos="{_v(x, y, 0.0)}" size="0.0003"/>')
            zt = L[i] - (fd[j, i, 0] if i < m.n_joints else 0.0)  # exit on the top face (joint i+1's lower)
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
        out.append(f'{ind}  <joint name="j{k}a" type="hinge" pos="0 0 {_f(-RL[k - 1])}" axis="{ax}"/>')
        out.append(f'{ind}  <joint name="j{k}b" type="hinge" pos="0 0 {_f(RU[k - 1])}" axis="{ax}"/>')
        out += disk_contents(k, ind + "  ")
        depth += 1
    for k in range(m.n_disks - 1, -1, -1):
        out.append(indent + "  " * k + "</body>")
    out.append("  </worldbody>")
    if contacts:
        out.append("  <contact>")
        for k in range(1, m.n_disks):
            out.append(f'    <exclude body1="disk{k - 1}" body2="disk{k}"/>')
        out.append("  </contact>")
    out.append("  <equality>")
    for k in range(1, m.n_disks):
        ratio = RL[k - 1] / RU[k - 1]  # q(j{k}b) = (R_L / R_U) q(j{k}a): equal arcs on the two faces
        out.append(f'    <joint name="roll{k}" joint1="j{k}b" joint2="j{k}a" polycoef="0 {_f(ratio)} 0 0 0"/>')
    out.append("  </equality>")
    out.append("  <tendon>")
    for j in range(m.n_tendons):
        e = int(m.tendon_end_disks[j])
        out.append(f'    <spatial name="t{j}" width="0.0002">')
        for i in range(e + 1):
            out.append(f'      <site site="t{j}_d{i}_in"/>')
            out.append(f'      <site site="t{j}_d{i}_out"/>')
        out.append("    </spatial>")
    for k in range(1, m.n_disks):
        rl, ru = RL[k - 1], RU[k - 1]  # (2 R_L q_a - 2 R_U q_b) / (R_L + R_U): 1, -1 for equal circles
        out.append(f'    <fixed name="slip{k}" damping="{_f(slip_damping)}">'
                   f'<joint joint="j{k}a" coef="{_f(2 * rl / (rl + ru))}"/>'
                   f'<joint joint="j{k}b" coef="{_f(-2 * ru / (rl + ru))}"/></fixed>')
    out.append("  </tendon>")
    out.append("  <actuator>")
    names = _actuator_names(m, actuation)
    if elastic is None:
        for j in range(m.n_tendons):
            out.append(f'    <motor name="T{j}" tendon="t{j}" gear="-1" ctrlrange="0 {_f(tension_limit)}"/>')
    else:
        from ._kinematics import tendon_lengths

        k, T0 = elastic
        rest = tendon_lengths(m, np.zeros(m.n_joints)) - T0 / k  # m, the rest length at zero displacement
        for j in range(m.n_tendons):
            # force k (ctrl + L - rest) = T0 + k (delta + dl), clamped at 0: a tension-only spring
            out.append(f'    <general name="D{j}" tendon="t{j}" gear="-1" gaintype="fixed" gainprm="{_f(k[j])}" '
                       f'biastype="affine" biasprm="{_v(-k[j] * rest[j], -k[j], 0.0)}" forcelimited="true" '
                       f'forcerange="0 {_f(SPRING_FORCE_LIMIT)}"/>')
    out.append("  </actuator>")
    out.append("  <sensor>")
    for j in range(m.n_tendons):
        out.append(f'    <tendonpos name="t{j}_length" tendon="t{j}"/>')
    for j in range(m.n_tendons):
        out.append(f'    <actuatorfrc name="T{j}_tension" actuator="{names[j]}"/>')
    out.append('    <framepos name="tip_pos" objtype="site" objname="tip"/>')
    out.append('    <framequat name="tip_quat" objtype="site" objname="tip"/>')
    out.append("  </sensor>")
    out.append("  <keyframe>")
    out.append(f'    <key name="straight" qpos="{" ".join(["0"] * (2 * m.n_joints))}"/>')
    out.append("  </keyframe>")
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


#: N, the upper end of the displacement actuators' ``forcerange`` (its lower end, 0, makes them tension-only).
SPRING_FORCE_LIMIT = 1e9


def _actuator_names(m, actuation):
    return [("T" if actuation == "tension" else "D") + str(j) for j in range(m.n_tendons)]


def export_mjcf(manipulator, path, loads=None, **options) -> None:
    """Write :func:`to_mjcf` to ``path``."""
    from ._atomic import write_text

    write_text(path, to_mjcf(manipulator, loads, **options))


#: Settling criterion of ``mujoco_equilibrium(method="simulate")``: the largest hinge speed over the
#: last :data:`SETTLE_WINDOW` seconds of the run, rad/s (the residual limit cycle of a straight joint
#: is ~2e-7 rad/s with the default damping, see the module docstring).
SETTLE_SPEED = 1e-6
#: s, the window at the end of a simulation over which :data:`SETTLE_SPEED` is checked.
SETTLE_WINDOW = 1.0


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
        Static: N m, the largest generalised-force imbalance at the end.
        Simulated: rad/s, the largest hinge speed ``max |qvel|`` over the last
        ``settle_window`` seconds.
    method : str
        ``"static"`` or ``"simulate"``.
    settled : bool
        Static: ``residual <= 1e-9`` N m.
        Simulated: ``residual <= settle_speed`` -- the model came to rest.
        (Whether the rest pose is vnlkit's equilibrium is
        :func:`validate_against_mujoco`'s question.)
    tensions : ndarray, shape (n_tendons,)
        N, the actuators' forces at the end (``actuator_force``): the
        tensions, 0 for a slack elastic tendon.
    """

    joint_angles: np.ndarray
    tip_pose: np.ndarray
    residual: float
    method: str
    settled: bool = True
    tensions: np.ndarray | None = None


def _model(m, loads, options=None):
    import mujoco

    model = mujoco.MjModel.from_xml_string(to_mjcf(m, loads, **(options or {})))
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


def mujoco_equilibrium(manipulator, tensions=None, loads=None, *, method: str = "static", start=None,
                       sim_time: float = 10.0, tol: float = 1e-12, settle_speed: float = SETTLE_SPEED,
                       settle_window: float = SETTLE_WINDOW, mjcf_options: dict | None = None,
                       displacements=None) -> MujocoEquilibrium:
    """Solve the equilibrium with MuJoCo's own kinematics, tendons, actuators and gravity.

    ``method="static"``: Newton (``scipy.optimize.root``, finite-difference
    Jacobian) on MuJoCo's generalised forces projected on the rolling
    coordinates (each joint's two hinges moved together), computed by
    ``mj_forward`` at zero velocity: actuator forces, minus the bias (gravity),
    plus the tip wrench through ``mj_applyFT``.  ``method="simulate"``: step the
    damped model from the straight pose (or ``start``, rad) for ``sim_time``
    seconds with the controls set and the loads applied; it has *settled* when
    ``max |qvel|`` over the last ``settle_window`` seconds is at most
    ``settle_speed`` (rad/s).  ``mjcf_options`` go to :func:`to_mjcf`
    (``damping``, ``timestep``, ...).

    ``displacements`` (m, ``(n_tendons,)``) instead of ``tensions``: the model
    with ``actuation="displacement"`` (elastic tension-only tendons, the
    manipulator's stiffnesses and pretensions, or ``mjcf_options``'
    ``stiffnesses``/``pretensions``), ``ctrl`` = the displacements.
    """
    from scipy import optimize

    m = load(manipulator)
    if loads is None:
        loads = m.loads
    if (tensions is None) == (displacements is None):
        raise ValueError("give `tensions` or `displacements` (one of them)")
    if displacements is not None:
        mjcf_options = {**(mjcf_options or {}), "actuation": "displacement"}
        ctrl = np.asarray(displacements, float)
    else:
        ctrl = np.asarray(tensions, float)
    mujoco, model, data = _model(m, loads, mjcf_options)
    n = m.n_joints
    wa, wb = hinge_shares(m, "MJCF export")  # q(j{k}a) = wa phi_k, q(j{k}b) = wb phi_k
    da, db = _hinge_addresses(mujoco, model, n, model.jnt_dofadr)
    qa, qb = _hinge_addresses(mujoco, model, n, model.jnt_qposadr)
    data.ctrl[:] = ctrl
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
        def residual(half, scale, drive=1.0):  # half = phi / 2; the generalised force on it, (dq/d half) . f
            model.opt.gravity[:] = scale * gravity
            data.ctrl[:] = drive * ctrl
            data.qpos[:] = 0
            data.qpos[qa] = 2 * wa * half
            data.qpos[qb] = 2 * wb * half
            data.qvel[:] = 0
            mujoco.mj_forward(model, data)
            f = data.qfrc_actuator - data.qfrc_bias
            ext = np.zeros(model.nv)
            external(ext, scale)
            f = f + ext
            return 2 * wa * f[da] + 2 * wb * f[db]

        # from the straight pose by default (nothing of vnlkit's solution is used), without the loads
        # first, then ramping them up: the branch the manipulator follows as the loads grow
        half = np.zeros(n) if start is None else np.asarray(start, float) / 2
        loaded = bool(np.any(gravity) or np.any(F) or np.any(M) or points)
        if displacements is None:
            # the loads ramped 0 -> 1, a step that hybr does not converge halved (from where the last one
            # ended), so the root never jumps to another branch; scipy's hybr alone from 0.125-wide steps
            # lost paper-3's branch under a lateral point force (scipy 1.17)
            lam, step = (0.0, 0.125) if loaded else (1.0, 1.0)
            # difference steps of 1e-6 rad (eps 1e-12), not hybr's default sqrt(eps): MuJoCo 4.1's tendon
            # length through coincident sites at a straight joint is not smooth at the 1e-8 scale, and the
            # default step's Jacobian there stalled hybr at the first loaded step
            hybr = {"xtol": 1e-14, "eps": 1e-12}
            sol = optimize.root(residual, half, args=(lam,), method="hybr", tol=tol, options=hybr)
            half = sol.x
            while lam < 1.0 and step >= 1.0 / 4096:
                nxt = min(1.0, lam + step)
                sol = optimize.root(residual, half, args=(nxt,), method="hybr", tol=tol, options=hybr)
                if np.abs(sol.fun).max() <= 1e-12 and np.abs(sol.x - half).max() <= 0.1:
                    half, lam, step = sol.x, nxt, min(2 * step, 0.25)
                else:
                    step /= 2
        else:
            # elastic tendons: from the pretension state (zero displacement), the displacements and the loads
            # ramped together, each step's root the next one's start -- the branch followed from straight, as
            # vnlkit's continuation does, in 16 steps.  A tendon going slack kinks the forces (hybr's
            # finite-difference Jacobian can stall across it): if the end is not converged, Levenberg-Marquardt
            # polishes it.
            def settle(x, lam, how="hybr"):
                sol = optimize.root(residual, x, args=(lam if loaded else 1.0, lam), method=how, tol=tol,
                                    options={"xtol": 1e-14})
                return sol.x, np.abs(sol.fun).max() <= 1e-12

            for lam in np.linspace(0.0, 1.0, 17):
                half = settle(half, lam)[0]
            if not settle(half, 1.0)[1]:
                half = settle(half, 1.0, "lm")[0]
        res = float(np.abs(residual(half, 1.0)).max())
        return MujocoEquilibrium(2 * half, _tip(mujoco, model, data), res, "static", res <= 1e-9,
                                 data.actuator_force.copy())
    if method == "simulate":
        if not sim_time > 0 or not settle_window > 0:
            raise ValueError(f"Expected `sim_time` and `settle_window` > 0 s, got {sim_time!r}, {settle_window!r}")
        data.qpos[:] = 0
        if start is not None:
            data.qpos[qa] = wa * np.asarray(start, float)
            data.qpos[qb] = wb * np.asarray(start, float)
        mujoco.mj_forward(model, data)
        steps = max(1, int(round(sim_time / model.opt.timestep)))
        watch = steps - min(steps, max(1, int(round(settle_window / model.opt.timestep))))
        speed = 0.0
        for step in range(steps):
            data.xfrc_applied[:] = 0
            if np.any(F) or np.any(M) or points:
                qf = np.zeros(model.nv)
                external(qf)
                data.qfrc_applied[:] = qf
            mujoco.mj_step(model, data)
            if step >= watch:
                speed = max(speed, float(np.abs(data.qvel).max()))
        mujoco.mj_forward(model, data)
        phi = data.qpos[qa] + data.qpos[qb]
        return MujocoEquilibrium(phi, _tip(mujoco, model, data), speed, "simulate", speed <= settle_speed,
                                 data.actuator_force.copy())
    raise ValueError(f"Expected `method` 'static' or 'simulate', got {method!r}")


def validate_against_mujoco(manipulator, tensions=None, loads=None, *, method: str = "static", displacements=None,
                            stiffnesses=None, pretensions=None, **options):
    """``(max |joint-angle difference| rad, tip-position difference m, vnlkit result, MuJoCo result)``.

    ``options`` go to :func:`mujoco_equilibrium` (``sim_time``, ``mjcf_options``, ...);
    ``theirs.settled`` says whether MuJoCo came to rest.  With ``displacements``
    (m) instead of ``tensions``: :func:`vnlkit.solve_displacements` against the
    MJCF's elastic tension-only actuators (``stiffnesses`` N/m, ``pretensions``
    N instead of the manipulator's); ``ours.tensions`` and ``theirs.tensions``
    are both solved, and a slack tendon is 0 N in both.  A joint vnlkit leaves
    undefined (every crossing tendon slack) is not compared: such a row is
    ``ours.status == SLACK_JOINT`` and the differences are taken over the joints
    that are defined (NaN if none, and for the tip).
    """
    from ._solve import solve

    m = load(manipulator)
    if displacements is not None:
        from ._actuation import solve_displacements

        ours = solve_displacements(m, displacements, loads=loads, stiffnesses=stiffnesses, pretensions=pretensions)
        mjcf = {**(options.pop("mjcf_options", None) or {}), "stiffnesses": ours.stiffnesses,
                "pretensions": ours.pretensions}
        theirs = mujoco_equilibrium(m, None, loads if loads is not None else m.loads, method=method,
                                    displacements=displacements, mjcf_options=mjcf, **options)
        defined = np.isfinite(ours.joint_angles)
        dphi = float(np.abs(ours.joint_angles - theirs.joint_angles)[defined].max()) if defined.any() else math.nan
        dtip = float(np.linalg.norm(ours.tip_pose[:3, 3] - theirs.tip_pose[:3, 3]))
        return dphi, dtip, ours, theirs
    ours = solve(m, tensions, loads=loads)
    theirs = mujoco_equilibrium(m, tensions, loads if loads is not None else m.loads, method=method, **options)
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
