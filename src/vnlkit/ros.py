"""ROS: the manipulator as a URDF robot and as a ROS 2 description package.

Imported only when used (``vnlkit.ros``, ``vnlkit.joint_states``); the URDF
itself needs only numpy, the package's meshes need the ``cad`` extra
(trimesh, manifold3d; ``pip install 'vnlkit[ros]'`` installs them and yourdfpy).

**The URDF.**  Rolling joint k (angle ``phi_k``) between two circular faces,
radius ``R_L`` (the top of disk k-1) and ``R_U`` (the bottom of disk k), is two
revolute joints about its rolling axis ``u_k = (cos theta_k, sin theta_k, 0)``:
``j{k}a`` through the centre of the lower circle (``R_L`` below disk k-1's top
apex) turns the intermediate link ``roll{k}`` -- and with it the line of
centres -- by ``q_a = phi_k R_U / (R_L + R_U)``; ``j{k}b``, a ``mimic`` of
``j{k}a`` with multiplier ``R_L / R_U``, turns ``disk{k}`` by
``q_b = phi_k R_L / (R_L + R_U)`` about the parallel axis through the upper
circle's centre, ``R_L + R_U`` further along.  Rolling without slip is
exactly this (equal arcs ``R_L q_a = R_U q_b``); two equal circles of radius
``r`` give ``q_a = q_b = phi_k / 2`` and the transform
``Tz(-r) Q Tz(2r) Q Tz(-r)`` of :func:`vnlkit.joint_transforms`.  Faces that
are not circles (ellipses, profiles) have no such exact form and are refused
with a :class:`vnlkit.GeometryError` naming the joint.  Link frames, all
world-aligned when straight:

* ``disk0``: vnlkit's world frame (centre of the base's bottom face);
* ``disk{k}``, k >= 1: on the axis, ``R_U`` above the disk's bottom apex (the
  upper circle's centre of joint k), i.e. vnlkit's disk frame shifted by
  ``R_U - L_k / 2`` along its z;
* ``roll{k}``: at the lower circle's centre of joint k;
* ``tip``: vnlkit's tip frame (fixed to ``disk{n}``).

Joint limits are each hinge's share of the contact range (``+-range R_U / (R_L + R_U)``
for ``j{k}a``, ``+-range R_L / (R_L + R_U)`` for ``j{k}b``: half of it for equal circles);
``effort``/``velocity`` (required by URDF) are nominal: the joints have no
actuators, the tendons drive them.

**Masses.**  Every link has an inertial and the masses add up to
``manipulator.masses.sum()``.  A disk's inertial is that of the solid disk --
the cylinder cut by its two faces (any kinds), without the tendon holes -- of
uniform density scaled to the disk's mass: centre of mass and full inertia
tensor by quadrature of the exact faces (:func:`disk_inertials`; checked
against trimesh's mass properties of the ``vnlkit cad`` solid).  This is the
real solid's centre of mass; vnlkit's load model puts each disk's weight at
its mid-length, the same point for every disk whose two faces are alike.  The
kinematic links ``roll{k}`` and ``tip`` carry 1 microgram each (or a
thousandth of their disk's mass, if smaller), a sphere of radius 1 mm, taken
out of the disk they move with (``roll{k}``: disk k; ``tip``: disk n); the
disk's tensor is scaled to its remaining mass.  Simulators that give a link
without an inertial 1 kg (pybullet, urchin) then see the right total.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from ._errors import GeometryError, ShapeError
from ._io import load

__all__ = ["to_urdf", "export_urdf", "export_ros", "joint_states", "JointStates", "disk_inertials",
           "urdf_joint_names", "package_name_for"]

#: Mass (kg) of each kinematic link (``roll{k}``, ``tip``), at most a thousandth of its disk's.
TINY_MASS = 1e-9
#: Radius (m) of the sphere that gives a kinematic link its inertia.
TINY_RADIUS = 1e-3


def _f(x) -> str:
    return repr(float(x) + 0.0)  # no "-0.0"


def _v(*xs) -> str:
    return " ".join(_f(x) for x in xs)


def circle_radii(manipulator, what: str = "URDF export"):
    """Radii ``(R_L, R_U)`` of every joint's two circular faces, ``(n_joints,)`` each, m.

    Raises :class:`vnlkit.GeometryError` naming the first joint whose faces are
    not both circles (``what`` says who needs them, e.g. ``"MJCF export"``):
    only two circles roll exactly as two hinges through their centres.
    """
    lo, up = [], []
    for k, (a, b) in enumerate(manipulator.faces):
        if a.kind != "circle" or b.kind != "circle":
            raise GeometryError(f"joints[{k}] (joint {k + 1}, disks {k}/{k + 1}): {what} needs circular faces "
                                f"(two circles roll exactly as two hinges through their centres), got "
                                f"{a.kind} / {b.kind}")
        lo.append(a.radius)
        up.append(b.radius)
    return np.array(lo), np.array(up)


def hinge_shares(manipulator, what: str = "URDF export"):
    """Per joint, the fractions ``(w_a, w_b)`` of ``phi_k`` turned by the hinges through the lower and the
    upper circle's centre: ``R_U / (R_L + R_U)`` and ``R_L / (R_L + R_U)`` (``1/2`` each for equal circles)."""
    RL, RU = circle_radii(manipulator, what)
    return RU / (RL + RU), RL / (RL + RU)


# --------------------------------------------------------------------------------------------- mass properties

def _disk_quadrature(c, radial=96, around=384):
    """Points ``(x, y)`` and weights of a quadrature over a disk of radius c (Gauss radially, periodic around)."""
    g, w = np.polynomial.legendre.leggauss(radial)
    rho = c * (g + 1) / 2
    wr = w * c / 2 * rho
    a = np.arange(around) * (2 * np.pi / around)
    x = (rho[:, None] * np.cos(a)).ravel()
    y = (rho[:, None] * np.sin(a)).ravel()
    wt = np.repeat(wr, around) * (2 * np.pi / around)
    return x, y, wt


def disk_inertials(manipulator):
    """Centre of mass and inertia tensor of every disk as a uniform solid of its mass.

    The solid is the cylinder of radius ``c_i`` between the disk's two faces
    (flat at the base's bottom and the distal disk's top, otherwise the curved
    face of the joint), without the tendon holes, integrated column by column:
    Gauss-Legendre radially, the periodic rule around (exact to ~1e-12 for
    faces wider than the disk; where a face ends inside it in a shoulder, to
    ~1e-5).  Any face kinds (``manipulator.faces``).

    Returns
    -------
    volume : ndarray, shape (n_disks,)
        m^3 (equal to :func:`vnlkit.disk_volumes`).
    com : ndarray, shape (n_disks, 3)
        m, in the disk's *apex frame*: origin at the apex of its bottom face,
        world-aligned when straight.
    inertia : ndarray, shape (n_disks, 3, 3)
        kg m^2, about the centre of mass, axes of the apex frame, for the
        disk's mass ``manipulator.masses[i]``.
    """
    from ._mesh import _disk_sides

    m = load(manipulator)
    n = m.n_disks
    vol, com, inertia = np.empty(n), np.empty((n, 3)), np.empty((n, 3, 3))
    for i in range(n):
        x, y, w = _disk_quadrature(float(m.disk_radii[i]))
        zb, zt = _disk_sides(m, i, x, y)
        h0, h1, h2 = zt - zb, (zt**2 - zb**2) / 2, (zt**3 - zb**3) / 3
        V = float(w @ h0)
        S = np.array([w @ (x * h0), w @ (y * h0), w @ h1]) / V
        E = np.empty((3, 3))  # second moments about the apex, per unit volume
        E[0, 0], E[1, 1], E[2, 2] = w @ (x * x * h0), w @ (y * y * h0), w @ h2
        E[0, 1] = E[1, 0] = w @ (x * y * h0)
        E[0, 2] = E[2, 0] = w @ (x * h1)
        E[1, 2] = E[2, 1] = w @ (y * h1)
        Ec = E / V - np.outer(S, S)
        J = np.trace(Ec) * np.eye(3) - Ec
        # round-off of the symmetric rule (1e-16 relative) set to zero: a clean file, exact symmetries
        S[np.abs(S) < 1e-13 * m.disk_lengths[i]] = 0.0
        J[np.abs(J) < 1e-13 * np.trace(J)] = 0.0
        vol[i], com[i] = V, S
        inertia[i] = float(m.masses[i]) * J
    return vol, com, inertia


def _link_masses(m):
    """Mass of every disk link, of every ``roll{k}`` link and of the tip link (their sum is the disks')."""
    masses = np.asarray(m.masses, float)
    n = m.n_joints
    roll = np.minimum(TINY_MASS, 1e-3 * masses[1:])  # roll{k} from disk k
    tip = min(TINY_MASS, 1e-3 * float(masses[n]))
    disk = masses.copy()
    disk[1:] -= roll
    disk[n] -= tip
    return disk, roll, tip


def _inertia_xml(mass, xyz, I, ind):
    return (f'{ind}<inertial><origin xyz="{_v(*xyz)}" rpy="0 0 0"/><mass value="{_f(mass)}"/>'
            f'<inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" iyy="{_f(I[1, 1])}" '
            f'iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/></inertial>')


def _tiny_inertial(mass, ind):
    i = 0.4 * mass * TINY_RADIUS**2  # a solid sphere
    return _inertia_xml(mass, (0.0, 0.0, 0.0), np.diag([i, i, i]), ind)


# --------------------------------------------------------------------------------------------- URDF

def urdf_joint_names(n_joints: int, mimic: bool = True) -> list[str]:
    """URDF joint names in :func:`joint_states` order: ``j1a, j1b, j2a, ...`` (``j1a, j2a, ...`` without mimic)."""
    return [f"j{k}{s}" for k in range(1, n_joints + 1) for s in (("a", "b") if mimic else ("a",))]


def _frame_offsets(m, RU):
    """Height of each disk link's frame above the disk's bottom apex (0 for the base, R_U of joint k for disk k)."""
    return np.concatenate([[0.0], RU])


def to_urdf(manipulator, mesh_prefix: str | None = None) -> str:
    """The manipulator as a URDF robot (a string); frames, joints and masses in the module notes.

    Parameters
    ----------
    mesh_prefix : str, optional
        Where the ``vnlkit cad`` disks are (``disk-{q}.stl`` in mm, in each
        disk's own frame, grouped by :func:`vnlkit.cad.distinct_disks`), e.g.
        ``"package://NAME/meshes/"``: each disk link then uses its file as
        visual and collision geometry, scaled by 0.001.  Without it, a
        cylinder of the disk's radius and length stands in for both.

    Raises
    ------
    GeometryError
        A joint whose faces are not both circles (named, with the face kinds):
        its rolling has no exact revolute-pair form.

    Examples
    --------
    >>> import xml.etree.ElementTree as ET
    >>> root = ET.fromstring(to_urdf("paper-1"))
    >>> len(root.findall("link")), len(root.findall("link/inertial")), len(root.findall("joint/mimic"))
    (20, 20, 9)
    """
    m = load(manipulator)
    RL, RU = circle_radii(m, "URDF export")
    L, c = m.disk_lengths, m.disk_radii
    n = m.n_joints
    off = _frame_offsets(m, RU)
    _, com, inertia = disk_inertials(m)
    disk_mass, roll_mass, tip_mass = _link_masses(m)
    mesh_of = {}
    if mesh_prefix is not None:
        from .cad import _reference_angle, distinct_disks

        for q, group in enumerate(distinct_disks(m)):
            for i in group:
                mesh_of[i] = (f"{mesh_prefix}disk-{q}.stl", _reference_angle(m, i))
    lines = ['<?xml version="1.0"?>', f'<robot name={quoteattr(m.name or "vnlkit")}>',
             "  <!-- written by vnlkit: SI units; rolling joint k = j{k}a + j{k}b (mimic), "
             "q(j{k}a) = phi_k R_U / (R_L + R_U), q(j{k}b) = phi_k R_L / (R_L + R_U) -->",
             '  <material name="disk"><color rgba="0.8 0.8 0.85 1"/></material>']
    for i in range(n + 1):
        full = float(m.masses[i])
        I = inertia[i] * (disk_mass[i] / full if full > 0 else 0.0)
        xyz = com[i] - [0.0, 0.0, off[i]]
        xyz[np.abs(xyz) < 1e-13 * L[i]] = 0.0
        if i in mesh_of:
            uri, ref = mesh_of[i]
            geom = (f'<origin xyz="0 0 {_f(-off[i])}" rpy="0 0 {_f(ref)}"/>'
                    f'<geometry><mesh filename={quoteattr(uri)} scale="0.001 0.001 0.001"/></geometry>')
        else:
            geom = (f'<origin xyz="0 0 {_f(L[i] / 2 - off[i])}" rpy="0 0 0"/>'
                    f'<geometry><cylinder radius="{_f(c[i])}" length="{_f(L[i])}"/></geometry>')
        lines += [f'  <link name="disk{i}">', _inertia_xml(disk_mass[i], xyz, I, "    "),
                  f'    <visual>{geom}<material name="disk"/></visual>',
                  f"    <collision>{geom}</collision>",
                  "  </link>"]
    bound = m.contact_range
    for k in range(1, n + 1):
        th = m.joint_orientations[k - 1]
        ax = _v(math.cos(th), math.sin(th), 0.0)
        rl, ru = RL[k - 1], RU[k - 1]

        def lim(share, rng=float(bound[k - 1])):
            q = rng * share
            return f'<limit lower="{_f(-q)}" upper="{_f(q)}" effort="100" velocity="10"/>'

        lines += [f'  <link name="roll{k}">', _tiny_inertial(roll_mass[k - 1], "    "), "  </link>",
                  f'  <joint name="j{k}a" type="revolute"><parent link="disk{k - 1}"/><child link="roll{k}"/>'
                  f'<origin xyz="0 0 {_f(L[k - 1] - off[k - 1] - rl)}" rpy="0 0 0"/><axis xyz="{ax}"/>'
                  f'{lim(ru / (rl + ru))}</joint>',
                  f'  <joint name="j{k}b" type="revolute"><parent link="roll{k}"/><child link="disk{k}"/>'
                  f'<origin xyz="0 0 {_f(rl + ru)}" rpy="0 0 0"/><axis xyz="{ax}"/>{lim(rl / (rl + ru))}'
                  f'<mimic joint="j{k}a" multiplier="{_f(rl / ru)}" offset="0"/></joint>']
    lines += ['  <link name="tip">', _tiny_inertial(tip_mass, "    "), "  </link>",
              f'  <joint name="tip_fixed" type="fixed"><parent link="disk{n}"/><child link="tip"/>'
              f'<origin xyz="0 0 {_f(L[n] - off[n])}" rpy="0 0 0"/></joint>',
              "</robot>"]
    return "\n".join(lines) + "\n"


def export_urdf(manipulator, path, mesh_prefix: str | None = None) -> None:
    """Write :func:`to_urdf` to ``path`` (atomically: a temporary file renamed into place)."""
    from ._atomic import write_text

    write_text(path, to_urdf(manipulator, mesh_prefix))


# --------------------------------------------------------------------------------------------- joint states

@dataclass(frozen=True)
class JointStates:
    """URDF joint names and positions, ready for a ``sensor_msgs/JointState`` message.

    Attributes
    ----------
    names : list of str
        ``j1a, j1b, j2a, j2b, ...`` (the ``mimic`` joints ``j{k}b`` left out
        with ``mimic=False``).
    positions : ndarray, shape (..., n_urdf_joints)
        rad, ``phi_k / 2`` for both hinges of joint k; the batch axes of the
        input; NaN where the input is NaN (a rejected batch row).
    """

    names: list
    positions: np.ndarray

    def as_dict(self, index=()) -> dict:
        """``{name: position}`` of one row (``index`` into the batch axes)."""
        row = self.positions[index]
        return {n: float(q) for n, q in zip(self.names, row)}


def joint_states(result, mimic: bool = True, manipulator=None) -> JointStates:
    """The URDF joint positions of an equilibrium (or of joint angles), for a ``JointState`` message.

    Parameters
    ----------
    result : Equilibrium or array_like, shape (..., n_joints)
        A :func:`vnlkit.solve` result (its ``joint_angles`` and its
        manipulator), or joint angles in rad.
    mimic : bool
        Include the ``mimic`` joints ``j{k}b`` (default).  ``robot_state_publisher``
        fills them in from ``j{k}a`` itself; simulators that ignore ``mimic``
        (pybullet) need them.
    manipulator : Manipulator or str, optional
        Whose URDF (:func:`to_urdf`): it says how each joint's angle is
        shared between its two hinges.  By default a result's own manipulator;
        for bare joint angles, two equal circles at every joint (``phi_k / 2``
        each).  Faces that are not circles raise :class:`vnlkit.GeometryError`.

    Returns
    -------
    JointStates
        ``names`` (URDF joint names) and ``positions`` ``(..., n_urdf_joints)``
        rad: ``q(j{k}a) = phi_k R_U / (R_L + R_U)``,
        ``q(j{k}b) = phi_k R_L / (R_L + R_U)`` (:func:`to_urdf`; ``phi_k / 2``
        each for equal circles).

    Examples
    --------
    >>> import vnlkit
    >>> js = vnlkit.joint_states(vnlkit.solve("paper-1", [2.0, 1.0]))
    >>> js.names[:3], js.positions.shape
    (['j1a', 'j1b', 'j2a'], (18,))
    >>> round(float(np.degrees(js.positions[0] + js.positions[1])), 2)
    -26.93

    With rclpy: ``msg = JointState(name=js.names, position=js.positions.tolist())``.
    """
    phi = getattr(result, "joint_angles", result)
    phi = np.asarray(phi, dtype=float)
    if phi.ndim == 0 or phi.shape[-1] < 1:
        raise ShapeError(f"Expected joint angles of shape (..., n_joints), got {phi.shape}")
    if manipulator is None:
        manipulator = getattr(result, "manipulator", None)
    if manipulator is None:
        wa = wb = np.full(phi.shape[-1], 0.5)
    else:
        m = load(manipulator)
        if m.n_joints != phi.shape[-1]:
            raise ShapeError(f"Expected joint angles of shape (..., {m.n_joints}), got {phi.shape}")
        wa, wb = hinge_shares(m, "joint_states")
    qa, qb = phi * wa, phi * wb
    pos = np.stack([qa, qb], axis=-1).reshape(phi.shape[:-1] + (2 * phi.shape[-1],)) if mimic else qa.copy()
    return JointStates(urdf_joint_names(phi.shape[-1], mimic), pos)


# --------------------------------------------------------------------------------------------- the ROS 2 package

_PACKAGE_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


def package_name_for(manipulator) -> str:
    """The default package name: the manipulator's name in ROS form plus ``_description``."""
    m = load(manipulator)
    base = re.sub(r"[^a-z0-9_]+", "_", (m.name or "vnlkit").lower()).strip("_") or "vnlkit"
    if not base[0].isalpha():
        base = "vnl_" + base
    return re.sub(r"_+", "_", base) + "_description"


def _package_xml(name, m, maintainer, email, license_):
    deps = ["robot_state_publisher", "joint_state_publisher_gui", "rviz2",
            "launch", "launch_ros", "ament_index_python"]
    return "\n".join([
        '<?xml version="1.0"?>',
        '<?xml-model href="http://download.ros.org/schema/package_format3.xsd" '
        'schematypens="http://www.w3.org/2001/XMLSchema"?>',
        '<package format="3">',
        f"  <name>{name}</name>",
        "  <version>0.0.0</version>",
        f"  <description>URDF, meshes and an RViz 2 display of the rolling-joint manipulator "
        f"{escape(m.name or 'vnlkit')} ({m.n_joints} joints), written by vnlkit.</description>",
        f"  <maintainer email={quoteattr(email)}>{escape(maintainer)}</maintainer>",
        f"  <license>{escape(license_)}</license>",
        "",
        "  <buildtool_depend>ament_cmake</buildtool_depend>",
        "",
        *[f"  <exec_depend>{d}</exec_depend>" for d in deps],
        "",
        "  <export>",
        "    <build_type>ament_cmake</build_type>",
        "  </export>",
        "</package>",
        ""])


def _cmakelists(name):
    return "\n".join([
        "cmake_minimum_required(VERSION 3.8)",
        f"project({name} NONE)",
        "",
        "find_package(ament_cmake REQUIRED)",
        "",
        "install(DIRECTORY urdf meshes launch rviz",
        "  DESTINATION share/${PROJECT_NAME})",
        "",
        "ament_package()",
        ""])


def _launch(name):
    return f'''"""Display {name}: robot_state_publisher, joint_state_publisher_gui and RViz 2 (written by vnlkit).

    ros2 launch {name} display.launch.py            # sliders for j1a .. jNa (j{{k}}b mimics j{{k}}a)
    ros2 launch {name} display.launch.py gui:=false # no sliders: publish /joint_states yourself
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "{name}"


def generate_launch_description():
    share = get_package_share_directory(PACKAGE)
    with open(os.path.join(share, "urdf", PACKAGE + ".urdf"), encoding="utf-8") as f:
        robot_description = f.read()
    gui = LaunchConfiguration("gui")
    return LaunchDescription([
        DeclareLaunchArgument("gui", default_value="true",
                              description="joint_state_publisher_gui sliders (false: no joint state publisher)"),
        Node(package="robot_state_publisher", executable="robot_state_publisher", output="screen",
             parameters=[{{"robot_description": robot_description}}]),
        Node(package="joint_state_publisher_gui", executable="joint_state_publisher_gui", condition=IfCondition(gui)),
        Node(package="rviz2", executable="rviz2", output="screen",
             arguments=["-d", os.path.join(share, "rviz", "display.rviz")]),
    ])
'''


def _rviz(m):
    """An RViz 2 configuration: grid, RobotModel from /robot_description, TF; fixed frame disk0; orbit view."""
    size = float(m.straight_length)
    cell = 10 ** math.floor(math.log10(size / 4))  # a power of ten, a few cells along the manipulator
    return f"""Panels:
  - Class: rviz_common/Displays
    Help Height: 78
    Name: Displays
    Property Tree Widget:
      Expanded:
        - /Global Options1
        - /RobotModel1
        - /TF1
      Splitter Ratio: 0.5
    Tree Height: 560
  - Class: rviz_common/Views
    Expanded:
      - /Current View1
    Name: Views
    Splitter Ratio: 0.5
Visualization Manager:
  Class: ""
  Displays:
    - Alpha: 0.5
      Cell Size: {_f(cell)}
      Class: rviz_default_plugins/Grid
      Color: 160; 160; 164
      Enabled: true
      Line Style:
        Line Width: 0.03
        Value: Lines
      Name: Grid
      Normal Cell Count: 0
      Offset:
        X: 0
        Y: 0
        Z: 0
      Plane: XY
      Plane Cell Count: 20
      Reference Frame: <Fixed Frame>
      Value: true
    - Alpha: 1
      Class: rviz_default_plugins/RobotModel
      Collision Enabled: false
      Description File: ""
      Description Source: Topic
      Description Topic:
        Depth: 5
        Durability Policy: Transient Local
        History Policy: Keep Last
        Reliability Policy: Reliable
        Value: /robot_description
      Enabled: true
      Mass Properties:
        Inertia: false
        Mass: false
      Name: RobotModel
      TF Prefix: ""
      Update Interval: 0
      Value: true
      Visual Enabled: true
    - Class: rviz_default_plugins/TF
      Enabled: true
      Frame Timeout: 15
      Marker Scale: {_f(size / 2)}
      Name: TF
      Show Arrows: false
      Show Axes: true
      Show Names: false
      Update Interval: 0
      Value: true
  Enabled: true
  Global Options:
    Background Color: 48; 48; 48
    Fixed Frame: disk0
    Frame Rate: 30
  Name: root
  Tools:
    - Class: rviz_default_plugins/Interact
      Hide Inactive Objects: true
    - Class: rviz_default_plugins/MoveCamera
    - Class: rviz_default_plugins/Select
    - Class: rviz_default_plugins/FocusCamera
    - Class: rviz_default_plugins/Measure
      Line color: 128; 128; 0
  Transformation:
    Current:
      Class: rviz_default_plugins/TF
  Value: true
  Views:
    Current:
      Class: rviz_default_plugins/Orbit
      Distance: {_f(2.5 * size)}
      Enable Stereo Rendering:
        Stereo Eye Separation: 0.06
        Stereo Focal Distance: 1
        Swap Stereo Eyes: false
        Value: false
      Focal Point:
        X: 0
        Y: 0
        Z: {_f(size / 2)}
      Focal Shape Fixed Size: true
      Focal Shape Size: 0.05
      Invert Z Axis: false
      Name: Current View
      Near Clip Distance: {_f(size / 1000)}
      Pitch: 0.4
      Target Frame: <Fixed Frame>
      Value: Orbit (rviz)
      Yaw: 0.8
    Saved: ~
Window Geometry:
  Height: 900
  Width: 1400
"""


def _readme(name, m, n_links, hole_diameter):
    n = m.n_joints
    RL, RU = circle_radii(m, "ROS export")
    rows = "\n".join(f"| {k} | `j{k}a`, `j{k}b` (mimic x {RL[k - 1] / RU[k - 1]:.6g}) | "
                     f"{math.degrees(m.joint_orientations[k - 1]):.6g} | {RL[k - 1] * 1e3:.6g} / {RU[k - 1] * 1e3:.6g} | "
                     f"{math.degrees(m.contact_range[k - 1] * RU[k - 1] / (RL[k - 1] + RU[k - 1])):.6g} / "
                     f"{math.degrees(m.contact_range[k - 1] * RL[k - 1] / (RL[k - 1] + RU[k - 1])):.6g} |"
                     for k in range(1, n + 1))
    return f"""# {name}

The rolling-joint manipulator `{m.name or 'vnlkit'}` ({m.n_disks} disks, {n} joints, {m.n_tendons} tendons)
as a ROS 2 description package, written by vnlkit (`vnlkit export-ros`).

    colcon build --packages-select {name} && source install/setup.bash
    ros2 launch {name} display.launch.py            # RViz 2 with a slider per joint
    ros2 launch {name} display.launch.py gui:=false # publish /joint_states yourself

## Joint mapping

Rolling joint k of angle `phi_k` (vnlkit's `joint_angles[k-1]`, rad, right-handed about the rolling axis
`(cos theta_k, sin theta_k, 0)`) is two revolute joints about that axis, through the centres of its two
circular faces (radius `R_L` of the top of disk k-1, `R_L` below the contact; `R_U` of the bottom of disk k,
`R_U` above it):

    q(j{{k}}a) = phi_k R_U / (R_L + R_U),   q(j{{k}}b) = phi_k R_L / (R_L + R_U)
    (j{{k}}b is a mimic of j{{k}}a, multiplier R_L / R_U; two equal circles: phi_k / 2 each)

Together they are exactly the rolling motion (the faces roll without slipping: equal arcs). `vnlkit.joint_states(result)`
gives the names and positions for a `sensor_msgs/JointState`:

```python
import vnlkit
js = vnlkit.joint_states(vnlkit.solve(vnlkit.load(...), tensions))
msg = JointState(name=js.names, position=js.positions.tolist())   # j1a, j1b, j2a, ...
```

| joint k | URDF joints | theta_k (deg) | R_L / R_U (mm) | limits of j{{k}}a / j{{k}}b, ±(deg) |
|---|---|---|---|---|
{rows}

Each hinge's limit is its share of the contact range (the largest |phi_k| that keeps the contact on both
faces within the disks; `2 asin(min(1, c/r))` for equal circles). `effort` and `velocity` are nominal
(URDF requires them): the tendons, not joint motors, drive the manipulator.

## Frames (SI units, metres)

- `disk0`: vnlkit's world frame, at the centre of the base's bottom face, z along the axis. It is the root
  link; robot_state_publisher warns that KDL ignores a root link's inertia (the base is fixed anyway).
- `disk{{k}}`: on the disk's axis, `R_U` above the apex of its bottom face (the upper circle's centre of
  joint k); world-aligned when straight.
- `roll{{k}}`: between the two hinges of joint k. `tip`: vnlkit's tip frame, the centre of the distal
  disk's top face.

## Masses and meshes

Every link has an inertial; the masses add up to the manipulator's {m.masses.sum() * 1e3:.6g} g. The
{n_links - m.n_disks} kinematic links (`roll{{k}}`, `tip`) carry 1 microgram each (a 1 mm sphere; at most a
thousandth of their disk's mass), taken out of the disk they move with. Each disk's centre of mass and inertia tensor are those of the solid disk (without the
tendon holes) of uniform density at the disk's mass.

`meshes/disk-{{q}}.stl` are the `vnlkit cad` disks (millimetres, scaled by 0.001 in the URDF; tendon holes
of {hole_diameter * 1e3:g} mm), used as visual and collision geometry; `meshes/disks.json` says which disk
uses which file.
"""


def _check_target(target: Path, overwrite: bool):
    if target.exists() and not target.is_dir():
        raise FileExistsError(f"{target}: exists and is not a directory")
    if target.is_dir() and any(target.iterdir()) and not overwrite:
        raise FileExistsError(f"{target}: directory is not empty (overwrite=True, or --overwrite, replaces it)")


def export_ros(manipulator, directory, *, package_name: str | None = None, hole_diameter: float = 0.8e-3,
               overwrite: bool = False, maintainer: str = "vnlkit", email: str = "vnlkit@localhost",
               license: str = "MIT") -> dict:
    """Write a ROS 2 (ament_cmake) description package for the manipulator into ``directory``.

    ``package.xml`` (format 3), ``CMakeLists.txt`` (installs ``urdf/``,
    ``meshes/``, ``launch/``, ``rviz/``), ``urdf/NAME.urdf`` (:func:`to_urdf`
    with the meshes as ``package://NAME/meshes/``), ``meshes/`` (the
    ``vnlkit cad`` disks, mm, and ``disks.json``), ``launch/display.launch.py``
    (robot_state_publisher, joint_state_publisher_gui, RViz 2),
    ``rviz/display.rviz`` and a ``README.md`` with the joint mapping.

    The package is written into a temporary sibling directory and renamed into
    place when complete; an existing non-empty ``directory`` is refused unless
    ``overwrite`` (then it is replaced as a whole).  Needs the ``cad`` extra.
    Every joint's faces must be circles (:func:`to_urdf`; a
    :class:`vnlkit.GeometryError` names the first that is not).

    Parameters
    ----------
    package_name : str, optional
        ``[a-z][a-z0-9_]*``; default :func:`package_name_for`.
    hole_diameter : float
        m, the tendon holes of the meshes.
    maintainer, email, license : str
        For ``package.xml``.

    Returns
    -------
    dict
        ``package``, ``directory``, ``files`` (relative paths), ``links``,
        ``joints`` (revolute), ``mass_kg``.
    """
    from .cad import write_disks

    m = load(manipulator)
    circle_radii(m, "ROS export")  # before anything is written: only circular faces have an exact URDF
    name = package_name_for(m) if package_name is None else package_name
    if not _PACKAGE_NAME.match(name):
        raise ValueError(f"package name {name!r}: ROS 2 package names are lowercase letters, digits and "
                            f"underscores, starting with a letter")
    if not (math.isfinite(hole_diameter) and hole_diameter > 0):
        raise ValueError(f"hole diameter must be positive, got {hole_diameter * 1e3:g} mm")
    target = Path(directory)
    _check_target(target, overwrite)
    parent = target.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{target.name}.tmp-"))
    try:
        for sub in ("urdf", "meshes", "launch", "rviz"):
            (tmp / sub).mkdir()
        write_disks(m, tmp / "meshes", hole_diameter)
        urdf = to_urdf(m, f"package://{name}/meshes/")
        (tmp / "urdf" / f"{name}.urdf").write_text(urdf, encoding="utf-8")
        (tmp / "package.xml").write_text(_package_xml(name, m, maintainer, email, license), encoding="utf-8")
        (tmp / "CMakeLists.txt").write_text(_cmakelists(name), encoding="utf-8")
        (tmp / "launch" / "display.launch.py").write_text(_launch(name), encoding="utf-8")
        (tmp / "rviz" / "display.rviz").write_text(_rviz(m), encoding="utf-8")
        n_links = 2 * m.n_joints + 2
        (tmp / "README.md").write_text(_readme(name, m, n_links, hole_diameter), encoding="utf-8")
        files = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file())
        os.chmod(tmp, 0o777 & ~_umask())
        _check_target(target, overwrite)  # again: it may have appeared meanwhile
        if target.exists():
            old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{target.name}.old-"))
            os.replace(target, old / "package")
            try:
                os.replace(tmp, target)
            except BaseException:
                os.replace(old / "package", target)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {"package": name, "directory": str(target), "files": files, "links": n_links,
            "joints": 2 * m.n_joints, "mass_kg": float(m.masses.sum())}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
