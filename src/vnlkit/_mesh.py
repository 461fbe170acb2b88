"""Display meshes of the disks (curved faces, side wall) and the tendons' polylines, in numpy.

Each disk's mesh is in its *apex frame*: origin at the apex of its bottom face, world-aligned
when straight (the frame of the MJCF bodies); ``kin._chain`` gives its world pose.  The
printable, hole-drilled solids are built with a CSG library instead (:mod:`vnlkit.cad`).
"""

from __future__ import annotations

import numpy as np

from . import _kinematics as kin

__all__ = ["disk_mesh", "disk_apex_poses", "tendon_paths"]


def _face_drop(m, joint_index, x, y, side):
    """Depth of one face of joint ``joint_index`` (1-based) below (``side`` 0, the lower face: the top of disk
    ``joint_index - 1``) or above (``side`` 1, the upper face: the bottom of disk ``joint_index``) its apex, at
    the points ``(x, y)`` of the disk's apex frame, m; 0 where there is no joint (the base's flat bottom, the
    distal disk's flat top).

    The face is extruded along the joint's rolling axis ``(cos theta, sin theta)``: its depth is
    ``h(y_l)`` of the lateral offset ``y_l = (-sin theta, cos theta) . (x, y)`` (``manipulator.faces``).
    """
    x = np.asarray(x, float)
    if not 1 <= joint_index <= m.n_joints:
        return np.zeros_like(x)
    th = m.joint_orientations[joint_index - 1]
    yl = -x * np.sin(th) + np.asarray(y, float) * np.cos(th)  # offset perpendicular to the rolling axis
    return np.asarray(m.faces[joint_index - 1][side].depth(yl), float)


def _disk_sides(m, i, x, y):
    """Heights of disk i's bottom and top faces at ``(x, y)`` in its apex frame: ``zb = h_U(joint i)``,
    ``zt = L_i - h_L(joint i+1)``, m."""
    return _face_drop(m, i, x, y, 1), m.disk_lengths[i] - _face_drop(m, i + 1, x, y, 0)


def disk_mesh(manipulator, i: int, around: int = 48, rings: int = 6):
    """A closed triangle mesh of disk ``i``: ``(vertices (V, 3) m, faces (F, 3) int)``, in its apex frame.

    Bottom face (joint i's upper face, flat on the base), top face (joint
    i+1's lower face, flat on the distal disk) -- any face kinds, from
    ``manipulator.faces`` -- and the side wall between their rims.
    """
    m = manipulator
    c = m.disk_radii[i]
    a = np.linspace(0, 2 * np.pi, around, endpoint=False)
    rho = np.linspace(0, c, rings + 1)[1:]
    x = np.concatenate([[0.0], (rho[:, None] * np.cos(a)).ravel()])
    y = np.concatenate([[0.0], (rho[:, None] * np.sin(a)).ravel()])
    zb, zt = _disk_sides(m, i, x, y)
    nv = x.size
    verts = np.concatenate([np.stack([x, y, zb], -1), np.stack([x, y, zt], -1)])

    def idx(ring, k):  # vertex index on one face: ring 0 is the centre
        return 0 if ring == 0 else 1 + (ring - 1) * around + (k % around)

    faces = []
    for face, flip in ((0, True), (nv, False)):
        for k in range(around):
            tri = [face + idx(0, 0), face + idx(1, k), face + idx(1, k + 1)]
            faces.append(tri[::-1] if flip else tri)
        for ring in range(1, rings):
            for k in range(around):
                q = [face + idx(ring, k), face + idx(ring + 1, k), face + idx(ring + 1, k + 1), face + idx(ring, k + 1)]
                t1, t2 = [q[0], q[1], q[2]], [q[0], q[2], q[3]]
                faces += [t1[::-1], t2[::-1]] if flip else [t1, t2]
    for k in range(around):  # side wall between the two rims
        b0, b1 = idx(rings, k), idx(rings, k + 1)
        faces += [[b0, b1, nv + b1], [b0, nv + b1, nv + b0]]
    return verts, np.asarray(faces, dtype=np.int64)


def disk_apex_poses(manipulator, joint_angles) -> np.ndarray:
    """World pose of every disk's apex frame, ``(..., n_disks, 4, 4)``."""
    phi = np.asarray(joint_angles, float)
    Rs, ps, _, _ = kin._chain(manipulator, phi, keep_all=True)
    return kin._homogeneous(Rs, ps)


def tendon_paths(manipulator, joint_angles) -> list[np.ndarray]:
    """Every tendon's path in world coordinates, one ``(..., 2 e + 2, 3)`` array per tendon, m.

    From its hole in the base's bottom face, through the exit and entry holes
    at every joint it crosses, to its knot on the top face of disk ``e``.
    """
    m = manipulator
    phi = np.asarray(joint_angles, float)
    P = kin.hole_positions(m, phi)
    A = disk_apex_poses(m, phi)
    out = []
    for j in range(m.n_tendons):
        e = int(m.tendon_end_disks[j])
        x, y = m.tendon_offsets[j] * np.cos(m.tendon_angles[j]), m.tendon_offsets[j] * np.sin(m.tendon_angles[j])
        start = np.broadcast_to(np.array([x, y, 0.0]), phi.shape[:-1] + (3,))
        z = m.disk_lengths[e] - _face_drop(m, e + 1, np.array(x), np.array(y), 0)
        knot = np.einsum("...ab,b->...a", A[..., e, :3, :3], np.array([x, y, float(z)])) + A[..., e, :3, 3]
        mid = P[..., j, :e, :, :].reshape(phi.shape[:-1] + (2 * e, 3))
        out.append(np.concatenate([start[..., None, :], mid, knot[..., None, :]], axis=-2))
    return out
