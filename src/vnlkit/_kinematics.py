"""Forward kinematics of rolling joints: disk poses, tip pose, tendon holes and lengths.

Frames (stated once for the whole package, see ``docs/conventions.md``):

* **world**: origin at the centre of the base disk's bottom face, z along the
  manipulator axis, x at angle 0 (the angle origin of every theta and tau).
* **disk k**: origin at the disk's mid-length on its axis, fixed to the disk,
  axes parallel to the world's when every joint is straight.
* **tip**: origin at the centre of the distal disk's top face, fixed to that
  disk, equal to the world frame shifted by the straight length along z when
  straight.

All arrays are batch-first: ``joint_angles`` ``(..., n_joints)`` gives poses
``(..., n_disks, 4, 4)`` and ``(..., 4, 4)``.
"""

from __future__ import annotations

import numpy as np

from . import _faces
from ._errors import ShapeError, as_real_array

__all__ = [
    "joint_transforms",
    "disk_poses",
    "tip_pose",
    "hole_positions",
    "tendon_lengths",
    "tendon_length_changes",
    "straight_tendon_lengths",
    "vnl_length_change",
    "tip_jacobian",
]


def _angles(manipulator, joint_angles) -> np.ndarray:
    phi = as_real_array(joint_angles, "joint_angles")
    if phi.ndim == 0 or phi.shape[-1] != manipulator.n_joints:
        raise ShapeError(f"Expected `joint_angles` to have shape (..., {manipulator.n_joints}), got {phi.shape}")
    return phi


def _rolling(theta, r, phi):
    """Rotation ``(..., 3, 3)`` and translation ``(..., 3)`` of the rolling-joint transform.

    From the apex of the lower disk's top face to the apex of the upper disk's
    bottom face, both frames world-aligned when straight:

    ``Tz(-r) Q Tz(2r) Q Tz(-r)`` with ``Q`` the rotation by ``phi/2`` about
    ``u = (cos theta, sin theta, 0)``; so the rotation is by ``phi`` about ``u``
    and the translation ``r (2 Q e_z - Q^2 e_z - e_z)``.
    """
    c, s = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(phi), np.sin(phi)
    ch, sh = np.cos(phi / 2), np.sin(phi / 2)
    R = _faces._rot_axis(theta, phi)  # Rodrigues: R = cp I + sp [u]x + (1 - cp) u u^T with u = (c, s, 0)
    # Q e_z = (s sh, -c sh, ch); Q^2 e_z = (s sp, -c sp, cp)
    t = np.empty(R.shape[:-1])
    t[..., 0] = r * s * (2 * sh - sp)
    t[..., 1] = -r * c * (2 * sh - sp)
    t[..., 2] = r * (2 * ch - cp - 1.0)
    return R, t


def _joint_rt(manipulator, phi):
    """Rolling transform of every joint: rotation ``(..., n, 3, 3)`` and translation ``(..., n, 3)``.

    Two equal circles: the closed form :func:`_rolling`; other faces: rolling by
    equal arcs (:func:`vnlkit._faces.rolling_transforms`).
    """
    if manipulator.equal_circles:
        return _rolling(manipulator.joint_orientations, manipulator.curve_radii, phi)
    return _faces.rolling_transforms(manipulator, phi)


def joint_transforms(manipulator, joint_angles) -> np.ndarray:
    """Homogeneous transform across every joint, ``(..., n_joints, 4, 4)``.

    Entry ``k-1`` maps coordinates at the apex of disk ``k``'s bottom face to
    coordinates at the apex of disk ``k-1``'s top face (both frames fixed to
    their disks and world-aligned when straight).

    Examples
    --------
    >>> import vnlkit
    >>> m = vnlkit.load("paper-1")
    >>> A = joint_transforms(m, np.zeros(9))
    >>> bool(np.allclose(A, np.eye(4)))
    True
    """
    phi = _angles(manipulator, joint_angles)
    R, t = _joint_rt(manipulator, phi)
    out = np.zeros(phi.shape + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


def _chain(manipulator, phi, keep_all: bool):
    """World rotation/translation of every disk's bottom apex (or only of the tip)."""
    R_j, t_j = _joint_rt(manipulator, phi)
    L = manipulator.disk_lengths
    batch = phi.shape[:-1]
    R = np.broadcast_to(np.eye(3), batch + (3, 3)).copy()
    p = np.zeros(batch + (3,))
    p[..., 2] = L[0]  # apex of the base disk's top face
    if keep_all:
        Rs = np.empty(batch + (manipulator.n_disks, 3, 3))
        ps = np.empty(batch + (manipulator.n_disks, 3))
        Rs[..., 0, :, :] = R
        ps[..., 0, :] = 0.0
    for k in range(1, manipulator.n_disks):
        # bottom apex of disk k:  world_T_bottom_k = world_T_top_{k-1} @ A_k
        p = p + np.einsum("...ij,...j->...i", R, t_j[..., k - 1, :])
        R = R @ R_j[..., k - 1, :, :]
        if keep_all:
            Rs[..., k, :, :] = R
            ps[..., k, :] = p
        # top apex of disk k
        p = p + R[..., :, 2] * L[k]
    if keep_all:
        return Rs, ps, R, p
    return R, p


def _homogeneous(R, p):
    out = np.zeros(R.shape[:-2] + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = p
    out[..., 3, 3] = 1.0
    return out


def disk_poses(manipulator, joint_angles) -> np.ndarray:
    """``world_T_disk`` of every disk, ``(..., n_disks, 4, 4)``, m.

    Each disk frame sits at the disk's mid-length on its axis and is
    world-aligned when straight.  Disk 0 (the base) is fixed.

    Examples
    --------
    >>> import vnlkit
    >>> m = vnlkit.load("paper-1")
    >>> T = disk_poses(m, np.zeros(9))
    >>> [round(float(z) * 1e3, 6) for z in T[:3, 2, 3]]
    [6.0, 18.0, 30.0]
    """
    phi = _angles(manipulator, joint_angles)
    Rs, ps, _, _ = _chain(manipulator, phi, keep_all=True)
    ps = ps + Rs[..., :, :, 2] * (manipulator.disk_lengths[:, None] / 2)
    return _homogeneous(Rs, ps)


def tip_pose(manipulator, joint_angles) -> np.ndarray:
    """``world_T_tip``, ``(..., 4, 4)``, m: the frame at the centre of the distal disk's top face.

    Examples
    --------
    >>> import vnlkit
    >>> m = vnlkit.load("paper-4")
    >>> round(float(tip_pose(m, np.zeros(8))[2, 3]), 9)
    0.108
    """
    phi = _angles(manipulator, joint_angles)
    R, p = _chain(manipulator, phi, keep_all=False)
    return _homogeneous(R, p)


def hole_positions(manipulator, joint_angles) -> np.ndarray:
    """World positions of every tendon's hole exits at every joint, ``(..., n_tendons, n_joints, 2, 3)``, m.

    ``[..., j, k-1, 0, :]`` is tendon j's exit on the top face of disk ``k-1``,
    ``[..., j, k-1, 1, :]`` its entry on the bottom face of disk ``k``.  The
    straight gap segment between the two is the tendon's free span at joint k.
    Entries for joints tendon j does not cross are NaN (``manipulator.crossing``
    is the mask).
    """
    phi = _angles(manipulator, joint_angles)
    Rs, ps, _, _ = _chain(manipulator, phi, keep_all=True)  # bottom apexes
    L = manipulator.disk_lengths
    tau, d = manipulator.tendon_angles, manipulator.tendon_offsets
    depth = manipulator.face_depths  # (m, n, 2): lower and upper face depth at each hole
    # local coordinates, in the frame at the apex of disk k-1's top / disk k's bottom
    lower = np.stack(np.broadcast_arrays(
        (d * np.cos(tau))[:, None], (d * np.sin(tau))[:, None], -depth[..., 0]), axis=-1)  # (m, n, 3)
    upper = np.stack(np.broadcast_arrays(
        (d * np.cos(tau))[:, None], (d * np.sin(tau))[:, None], depth[..., 1]), axis=-1)
    # top apex of disk k-1 in world
    R_low = Rs[..., :-1, :, :]
    p_low = ps[..., :-1, :] + R_low[..., :, 2] * L[:-1, None]
    R_up, p_up = Rs[..., 1:, :, :], ps[..., 1:, :]
    w_low = np.einsum("...kab,jkb->...jka", R_low, lower) + p_low[..., None, :, :]
    w_up = np.einsum("...kab,jkb->...jka", R_up, upper) + p_up[..., None, :, :]
    out = np.stack([w_low, w_up], axis=-2)
    out[..., ~manipulator.crossing, :, :] = np.nan
    return out


def straight_tendon_lengths(manipulator) -> np.ndarray:
    """Every tendon's length when straight, ``(n_tendons,)``, m.

    The lengths of disks ``0 .. end_disk``, less the drop of the end disk's
    curved top face at the hole where the knot sits (a distal disk's top is flat).
    """
    m = manipulator
    out = np.empty(m.n_tendons)
    for j, e in enumerate(m.tendon_end_disks):
        out[j] = m.disk_lengths[: e + 1].sum()
        if e < m.n_joints:
            out[j] -= m.face_depths[j, e, 0]  # the knot sits on the top face of disk e (joint e+1's lower)
    return out


def tendon_lengths(manipulator, joint_angles) -> np.ndarray:
    """Length of every tendon from the base's bottom face to its knot, ``(..., n_tendons)``, m.

    Inside each disk a tendon runs parallel to the axis from face to face (a
    flat bottom on the base, a flat top on the distal disk, curved faces at
    the joints); between disks it spans the straight gap.  When straight the
    length is :func:`straight_tendon_lengths`.
    """
    phi = _angles(manipulator, joint_angles)
    return straight_tendon_lengths(manipulator) + tendon_length_changes(manipulator, phi)


def tendon_length_changes(manipulator, joint_angles) -> np.ndarray:
    r"""Change of every tendon's length from the straight pose, ``(..., n_tendons)``, m.

    Negative when the tendon is pulled in (the actuator's displacement is
    minus this).  Per joint crossed:

    .. math:: \Delta l_{jk} = 2 r_k \left(\cos\psi_{jk} - \cos(\psi_{jk} + \phi_k/2)\right)

    for two equal circles; for other faces the change of the span between the
    hole exits, ``g_jk(phi_k) - g_jk(0)`` (see :func:`vnlkit.span_terms`).

    Examples
    --------
    >>> import vnlkit
    >>> m = vnlkit.load("paper-1")
    >>> dl = tendon_length_changes(m, np.full(9, np.radians(-10.0)))
    >>> bool(dl[0] < 0 < dl[1])   # tendon 0 (+y side) shortens, tendon 1 lengthens
    True
    """
    phi = _angles(manipulator, joint_angles)
    if not manipulator.equal_circles:
        g, _, _ = _faces.span_terms(manipulator, phi)
        g0 = np.where(manipulator.crossing, manipulator.face_depths.sum(axis=-1), 0.0)
        return (g - g0).sum(axis=-1)
    r = manipulator.curve_radii
    psi = manipulator.span_angles
    d = 2 * r * (np.cos(psi) - np.cos(psi + phi[..., None, :] / 2))
    return np.where(manipulator.crossing, d, 0.0).sum(axis=-1)


def vnl_length_change(curve_radius, lateral_offset, n_joints, bending_angle):
    r"""Tendon length change of a VNL segment with equal joint angles (the kinematic model of [14]).

    Kim, Cheng, Kim and Iagnemma's model for a segment of ``n`` identical
    joints sharing the bending angle ``Theta`` equally (each joint at
    ``Theta / n``):

    .. math:: \Delta l = 2 n r \left(\cos\psi - \cos(\psi + \Theta/(2n))\right), \quad \sin\psi = y / r

    Parameters
    ----------
    curve_radius : float or array_like
        ``r``, m.
    lateral_offset : float or array_like
        ``y = d sin(tau - theta)``, m.
    n_joints : int
        Joints in the segment.
    bending_angle : float or array_like
        ``Theta``, the segment's total bending angle, rad.

    Examples
    --------
    >>> round(float(vnl_length_change(0.006, 0.0035, 9, np.radians(-90))) * 1e3, 4)
    -5.157
    """
    r = np.asarray(curve_radius, dtype=float)
    psi = np.arcsin(np.asarray(lateral_offset, dtype=float) / r)
    th = np.asarray(bending_angle, dtype=float) / n_joints
    return 2 * n_joints * r * (np.cos(psi) - np.cos(psi + th / 2))


def _contact_frames(manipulator, phi):
    """World geometry of every joint's rolling: axis, contact point and its rate.

    Returns ``Rs, ps`` (bottom apexes, from :func:`_chain`), ``R_tip, p_tip``,
    and per joint k (column k-1) the rolling axis ``u`` ``(..., n, 3)``, the
    contact line's centre ``c`` ``(..., n, 3)`` and ``dc/dphi_k`` ``(..., n, 3)``.
    """
    Rs, ps, R_tip, p_tip = _chain(manipulator, phi, keep_all=True)
    r = manipulator.curve_radii
    th = manipulator.joint_orientations
    L = manipulator.disk_lengths
    u_local = np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], axis=-1)  # (n, 3)
    if manipulator.equal_circles:
        # the contact line's centre sits r sin(phi/2) to the side, r (1 - cos(phi/2)) below the lower apex
        sh, ch = np.sin(phi / 2), np.cos(phi / 2)
        st, ct = np.sin(th), np.cos(th)
        c_local = np.stack(np.broadcast_arrays(r * st * sh, -r * ct * sh, r * (ch - 1.0)), axis=-1)
        dc_local = np.stack(np.broadcast_arrays(r * st * ch / 2, -r * ct * ch / 2, -r * sh / 2), axis=-1)
    else:
        c_local, dc_local = _faces.contact_geometry(manipulator, phi)
    R_low = Rs[..., :-1, :, :]
    p_low = ps[..., :-1, :] + R_low[..., :, 2] * L[:-1, None]
    u = np.einsum("...kab,kb->...ka", R_low, u_local)
    c = np.einsum("...kab,...kb->...ka", R_low, c_local) + p_low
    dc = np.einsum("...kab,...kb->...ka", R_low, dc_local)
    return Rs, ps, R_tip, p_tip, u, c, dc


def tip_jacobian(manipulator, joint_angles) -> np.ndarray:
    """Geometric Jacobian of the tip, ``(..., 6, n_joints)``, world frame.

    Rows 0-2: velocity of the tip origin, m/rad; rows 3-5: angular velocity,
    rad/rad.  Rolling without slip turns everything above joint k about the
    joint's contact line (its instantaneous axis), so column k is
    ``[u_k x (p_tip - c_k); u_k]``.
    """
    phi = _angles(manipulator, joint_angles)
    _, _, _, p_tip, u, c, _ = _contact_frames(manipulator, phi)
    J = np.empty(phi.shape[:-1] + (6, manipulator.n_joints))
    J[..., 3:, :] = np.swapaxes(u, -1, -2)
    J[..., :3, :] = np.swapaxes(np.cross(u, p_tip[..., None, :] - c), -1, -2)
    return J
