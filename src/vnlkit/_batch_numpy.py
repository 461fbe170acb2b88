"""The closed form's batch in numpy, in chunks of rows: the path without numba (``kernel="numpy"``).

The same computation as the compiled :func:`vnlkit._kernels.closed_form_batch` -- status, joint angles and
tip pose of every tension row -- with numpy operations over chunks of rows that stay in cache (a few
thousand rows: every temporary is tens of kB), so that a batch needs little more memory than its
outputs:

* the per-joint sums ``[num, den] = T @ [Y, H]`` (``Y`` the crossing offsets, ``H`` the heights);
* ``t = tan(phi/2) = -num/den``, ``cos(phi/2) = 1/sqrt(1 + t^2)``, ``sin(phi/2) = t cos(phi/2)``,
  ``phi = 2 atan(t)``;
* joint k turns the frame below it by ``phi_k`` about ``u_k = (cos theta_k, sin theta_k, 0)`` and moves the
  apex by the lower frame's ``v_k = (s W, -c W, Z)``, ``W = r (2 sin(phi/2) - sin phi) + L sin phi``,
  ``Z = r (2 cos(phi/2) - cos phi - 1) + L cos phi`` (``vnlkit._kinematics._rolling``): the tip position
  ``v_1 + A_1 (v_2 + A_2 (... + A_{n-1} v_n))`` by Horner's rule from the tip, the orientation as the
  product of the joints' unit quaternions ``(cos(phi/2), sin(phi/2) u_k)``.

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
        YH = np.ascontiguousarray(np.concatenate([m.crossing_offsets, m.crossing_heights], axis=1))
        cache["numpy_batch"] = (YH, np.cos(th), np.sin(th), m.curve_radii.copy(), np.asarray(m.disk_lengths, float))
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
    YH, ct, st, r, L = _constants(manipulator)
    B = T2.shape[0]
    n = ct.shape[0]
    phi = np.empty((B, n))
    out = np.empty((B, 4, 4)) if pose else None
    status = np.empty(B, dtype=np.int8)
    for a in range(0, B, chunk):
        b = min(a + chunk, B)
        _chunk(T2[a:b], YH, ct, st, r, L, phi[a:b], None if out is None else out[a:b], status[a:b])
    bad = int(np.count_nonzero(status))
    return phi, out, status, bad


def _chunk(T, YH, ct, st, r, L, phi, pose, status):
    status[:] = status_codes(None, T)
    ok = status == 0
    Tc = T if ok.all() else np.where(ok[:, None], T, 1.0)  # flagged rows: any tensions that give numbers
    n = ct.shape[0]
    sums = Tc @ YH  # (one product: a chunk this small stays on one BLAS thread)
    num, den = sums[:, :n], sums[:, n:]
    slack = ~(den > 0).all(axis=1)
    if slack.any():  # every tension crossing a joint is zero, or the sums underflow
        status[ok & slack] = Status.SLACK_JOINT
        ok = status == 0
        den[~(den > 0)] = 1.0
    t = np.divide(num, den)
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
    """The tip pose of a chunk from the half-angle cosines and sines ``(rows, n)``: the position by Horner's
    rule from the tip (each step one rotation about a joint's fixed axis), the orientation as the product of
    the joints' quaternions, each a pair of complex numbers ``(w + x i) + (y + z i) j``."""
    ch = np.ascontiguousarray(ch.T)
    sh = np.ascontiguousarray(sh.T)
    n, rows = ch.shape
    sp = 2.0 * sh * ch
    cp = ch * ch
    cp -= sh * sh
    rr, Lk = r[:, None], L[1:, None]
    W = 2.0 * sh
    W -= sp
    W *= rr
    W += Lk * sp
    Z = 2.0 * ch
    Z -= cp
    Z -= 1.0
    Z *= rr
    Z += Lk * cp
    # p = v_1 + A_1 (v_2 + A_2 (... + A_{n-1} v_n)), v_k = (s W, -c W, Z) in the frame below joint k,
    # A_k v = cp v + sp (u x v) + (1 - cp)(u . v) u, u = (c, s, 0)
    c, s = ct[-1], st[-1]
    x = s * W[-1]
    y = -c * W[-1]
    z = Z[-1].copy()
    for k in range(n - 2, -1, -1):
        c, s = ct[k], st[k]
        # rotate (x, y, z) by joint k: in the axis' basis, a = u . v (kept), b = (-s, c, 0) . v, z
        a = c * x + s * y
        b = c * y - s * x
        ck, sk = cp[k], sp[k]
        b2 = ck * b - sk * z
        z = sk * b + ck * z
        # back to (x, y) plus joint k's own v_k = W_k (s, -c) + Z_k e_z: b-axis component -W
        b2 -= W[k]
        x = c * a - s * b2
        y = s * a + c * b2
        z += Z[k]
    pose[:, 0, 3] = x
    pose[:, 1, 3] = y
    pose[:, 2, 3] = z + L[0]
    qa = np.ones(rows, dtype=complex)
    qb = np.zeros(rows, dtype=complex)
    for k in range(n):
        a2 = ch[k] + 1j * (sh[k] * ct[k])
        by = sh[k] * st[k]
        qa, qb = qa * a2 - qb * by, qa * by + qb * np.conj(a2)
    w, xq, yq, zq = qa.real, qa.imag, qb.real, qb.imag
    x, y, z = xq, yq, zq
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
