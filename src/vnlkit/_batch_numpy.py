"""The closed form's batch in numpy, in chunks of rows: the path without numba (``kernel="numpy"``).

The same computation as the compiled :func:`vnlkit._kernels.closed_form_batch` -- status, joint angles and
tip pose of every tension row -- with numpy operations over chunks of rows that stay in cache (a few
thousand rows: every temporary is a few hundred kB), so that a batch needs little more memory than its
outputs and runs at about a microsecond a row:

* the per-joint sums ``num = T @ Y``, ``den = T @ H`` (``Y`` the crossing offsets, ``H`` the heights);
* ``t = tan(phi/2) = -num/den``, ``cos(phi/2) = 1/sqrt(1 + t^2)``, ``sin(phi/2) = t cos(phi/2)``,
  ``phi = 2 atan(t)``;
* the chain as unit quaternions: joint k turns the frame below it by ``(cos(phi/2), sin(phi/2) u_k)``,
  ``u_k = (cos theta_k, sin theta_k, 0)``, and moves the apex by the lower frame's
  ``(s W, -c W, Z)``, ``W = r (2 sin(phi/2) - sin phi) + L sin phi``,
  ``Z = r (2 cos(phi/2) - cos phi - 1) + L cos phi`` (``vnlkit._kinematics._rolling``).

Status codes follow :func:`vnlkit._tensions.check_tensions` (a row whose joint sums underflow to zero is
slack, as in the compiled kernel).  The reference for the tests is :func:`vnlkit.tip_pose` on the
closed-form angles.
"""

from __future__ import annotations

import numpy as np

from ._tensions import TENSION_MAX, TENSION_MIN, Status

__all__ = ["closed_form_batch", "CHUNK_ROWS"]

#: rows per chunk: temporaries of (CHUNK_ROWS, n_joints) float64 stay in a core's cache
CHUNK_ROWS = 2048


def _constants(m):
    cache = m.__dict__.setdefault("_kernel_cache", {})
    if "numpy_batch" not in cache:
        th = m.joint_orientations
        cache["numpy_batch"] = (np.ascontiguousarray(m.crossing_offsets), np.ascontiguousarray(m.crossing_heights),
                                np.cos(th), np.sin(th), m.curve_radii.copy(), np.asarray(m.disk_lengths, float),
                                m.crossing.T.copy())
    return cache["numpy_batch"]


def status_codes(manipulator, T2):
    """``(B,)`` int8 status of tension rows ``(B, m)`` from their values (not the joint sums): non-finite,
    negative, out of range, in that order of precedence (``check_tensions``); slack joints are found from
    the sums in :func:`closed_form_batch`."""
    status = np.zeros(T2.shape[0], dtype=np.int8)
    with np.errstate(invalid="ignore"):
        bad_range = (((T2 > 0) & (T2 < TENSION_MIN)) | (T2 > TENSION_MAX)).any(axis=-1)
        status[bad_range] = Status.TENSION_OUT_OF_RANGE
        status[(T2 < 0).any(axis=-1)] = Status.NEGATIVE_TENSION
    status[~np.isfinite(T2).all(axis=-1)] = Status.NONFINITE_TENSION
    return status


def closed_form_batch(manipulator, T2, *, pose: bool = True, chunk: int = CHUNK_ROWS):
    """``(phi (B, n), tip pose (B, 4, 4) or None, status (B,) int8, number of bad rows)`` for tensions
    ``(B, m)`` float64: :func:`vnlkit._kernels.closed_form_batch`'s contract, in numpy.

    Flagged rows hold NaN in ``phi`` and the pose.  ``pose=False`` skips the tip pose.
    """
    Y, H, ct, st, r, L, X = _constants(manipulator)
    B = T2.shape[0]
    n = Y.shape[1]
    phi = np.empty((B, n))
    out = np.empty((B, 4, 4)) if pose else None
    status = np.empty(B, dtype=np.int8)
    for a in range(0, B, chunk):
        b = min(a + chunk, B)
        _chunk(T2[a:b], Y, H, ct, st, r, L, phi[a:b], None if out is None else out[a:b], status[a:b])
    bad = int(np.count_nonzero(status))
    return phi, out, status, bad


def _chunk(T, Y, H, ct, st, r, L, phi, pose, status):
    status[:] = status_codes(None, T)
    ok = status == 0
    Tc = T if ok.all() else np.where(ok[:, None], T, 1.0)  # flagged rows: any tensions that give numbers
    num = Tc @ Y
    den = Tc @ H
    slack = ~(den > 0).all(axis=1)
    if slack.any():  # every tension crossing a joint is zero, or the sums underflow
        status[ok & slack] = Status.SLACK_JOINT
        ok = status == 0
        den[~(den > 0)] = 1.0
    t = np.divide(num, den, out=num)
    np.negative(t, out=t)
    np.arctan(t, out=phi)
    phi *= 2.0
    ch = np.multiply(t, t)
    ch += 1.0
    np.sqrt(ch, out=ch)
    np.reciprocal(ch, out=ch)  # cos(phi/2)
    sh = np.multiply(t, ch, out=t)  # sin(phi/2)
    if pose is not None:
        _tip(ch, sh, ct, st, r, L, pose)
    if not ok.all():
        phi[~ok] = np.nan
        if pose is not None:
            pose[~ok] = np.nan


def _tip(ch, sh, ct, st, r, L, pose):
    """The tip pose of a chunk from the half-angle cosines and sines ``(rows, n)``."""
    ch = np.ascontiguousarray(ch.T)  # joint-major: every joint's row is contiguous
    sh = np.ascontiguousarray(sh.T)
    n, rows = ch.shape
    ct, st, r, Lk = ct[:, None], st[:, None], r[:, None], L[1:, None]
    sp = 2.0 * sh * ch
    cp = ch * ch
    cp -= sh * sh
    W = 2.0 * sh
    W -= sp
    W *= r
    W += Lk * sp
    v0 = st * W
    v1 = -ct * W
    v2 = 2.0 * ch
    v2 -= cp
    v2 -= 1.0
    v2 *= r
    v2 += Lk * cp
    bx = sh * ct
    by = sh * st
    # prefix quaternions: Q[k] is the frame below joint k (Q[0] the identity)
    Q = np.empty((4, n + 1, rows))
    Q[:, 0] = ((1.0,), (0.0,), (0.0,), (0.0,))
    qw, qx, qy, qz = Q
    for k in range(n):
        w, x, y, z = qw[k], qx[k], qy[k], qz[k]
        c, bxk, byk = ch[k], bx[k], by[k]
        qw[k + 1] = w * c - x * bxk - y * byk
        qx[k + 1] = w * bxk + x * c - z * byk
        qy[k + 1] = w * byk + y * c + z * bxk
        qz[k + 1] = x * byk - y * bxk + z * c
    w, x, y, z = qw[:n], qx[:n], qy[:n], qz[:n]
    # every joint's displacement in the world: v + w t + q x t, t = 2 q x v (all joints at once), summed
    t0 = y * v2
    t0 -= z * v1
    t0 *= 2.0
    t1 = z * v0
    t1 -= x * v2
    t1 *= 2.0
    t2 = x * v1
    t2 -= y * v0
    t2 *= 2.0
    v0 += w * t0
    v0 += y * t2
    v0 -= z * t1
    v1 += w * t1
    v1 += z * t0
    v1 -= x * t2
    v2 += w * t2
    v2 += x * t1
    v2 -= y * t0
    pose[:, 0, 3] = v0.sum(axis=0)
    pose[:, 1, 3] = v1.sum(axis=0)
    pose[:, 2, 3] = v2.sum(axis=0) + L[0]
    w, x, y, z = qw[n], qx[n], qy[n], qz[n]
    pose[:, 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    pose[:, 0, 1] = 2.0 * (x * y - z * w)
    pose[:, 0, 2] = 2.0 * (x * z + y * w)
    pose[:, 1, 0] = 2.0 * (x * y + z * w)
    pose[:, 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    pose[:, 1, 2] = 2.0 * (y * z - x * w)
    pose[:, 2, 0] = 2.0 * (x * z - y * w)
    pose[:, 2, 1] = 2.0 * (y * z + x * w)
    pose[:, 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    pose[:, 3, :3] = 0.0
    pose[:, 3, 3] = 1.0
