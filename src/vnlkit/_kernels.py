"""Compiled kernels (numba, optional extra ``fast``); the numpy code paths are the reference.

* :func:`closed_form_batch` -- joint angles, tip pose and the per-row status of
  a batch of tension rows, one pass per row with no trigonometry but one
  ``atan2`` per joint: ``cos(phi/2)`` and ``sin(phi/2)`` come straight from the
  two tension sums of the closed form.
* :func:`loaded_terms` -- the residual ``G`` and Jacobian ``K`` of the loaded
  equilibrium (the same formulas as :func:`vnlkit._loads._residual`).

``AVAILABLE`` is False when numba is not installed; callers then use numpy.
Results agree with the numpy paths to 1e-12 (tested).
"""

from __future__ import annotations

import math

import numpy as np

try:  # pragma: no cover - exercised when numba is installed
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover
    numba = None
    AVAILABLE = False

__all__ = ["AVAILABLE", "closed_form_batch", "loaded_terms", "constants"]


def constants(manipulator):
    """Per-manipulator arrays the kernels read (cached on the manipulator).

    ``C`` ``(n, 2m + 3)``: per joint the ``y`` of every crossing tendon (0 where
    not crossing), then ``sqrt(r^2 - y^2)``, then ``cos theta``, ``sin theta``, ``r``;
    and ``L`` ``(n + 1,)`` -- packed so that a single call passes few arguments.
    """
    cache = manipulator.__dict__.setdefault("_kernel_cache", {})
    if "closed" not in cache:
        m = manipulator
        y, r = m.lateral_offsets, m.curve_radii
        X = m.crossing
        th = m.joint_orientations
        C = np.concatenate([np.where(X, y, 0.0).T, np.where(X, np.sqrt(r * r - y * y), 0.0).T,
                            np.cos(th)[:, None], np.sin(th)[:, None], r[:, None]], axis=1)
        cache["closed"] = (np.ascontiguousarray(C), np.ascontiguousarray(m.disk_lengths))
    return cache["closed"]


_BLOCK = 256


def _closed_form_rows(T, C, L, phi, pose, status):  # pragma: no cover - compiled
    """Rows in blocks: per row the status, angles and half-angle cosines/sines; then the pose chain
    joint by joint across the block, a loop without calls that the compiler vectorises over rows."""
    B, mt = T.shape
    n = C.shape[0]
    bad = 0
    CH = np.empty((n, _BLOCK))
    SH = np.empty((n, _BLOCK))
    R = np.empty((9, _BLOCK))
    P = np.empty((3, _BLOCK))
    for start in range(0, B, _BLOCK):
        nb = min(_BLOCK, B - start)
        for i in range(nb):
            b = start + i
            code = 0
            for j in range(mt):
                t = T[b, j]
                if not (abs(t) < math.inf):  # NaN or infinite
                    code = 1
                    break
                if t < 0.0 and code == 0:
                    code = 2
            if code == 0:
                for k in range(n):
                    num = 0.0
                    den = 0.0
                    for j in range(mt):
                        t = T[b, j]
                        num += t * C[k, j]
                        den += t * C[k, mt + j]
                    if not (den > 0.0):  # S > 0 for every crossing tendon: no tension crosses joint k
                        code = 3
                        break
                    # tan(phi/2) = -num/den with den > 0, so |phi/2| < pi/2: atan, cos and sin algebraically
                    tq = -num / den
                    phi[b, k] = 2.0 * math.atan(tq)
                    ch = 1.0 / math.sqrt(1.0 + tq * tq)
                    CH[k, i] = ch
                    SH[k, i] = tq * ch
            status[b] = code
            if code != 0:
                bad += 1
                for k in range(n):
                    phi[b, k] = math.nan
                    CH[k, i] = 1.0
                    SH[k, i] = 0.0
        for i in range(nb):
            R[0, i] = 1.0
            R[1, i] = 0.0
            R[2, i] = 0.0
            R[3, i] = 0.0
            R[4, i] = 1.0
            R[5, i] = 0.0
            R[6, i] = 0.0
            R[7, i] = 0.0
            R[8, i] = 1.0
            P[0, i] = 0.0
            P[1, i] = 0.0
            P[2, i] = L[0]
        for k in range(n):
            c = C[k, 2 * mt]
            s = C[k, 2 * mt + 1]
            rk = C[k, 2 * mt + 2]
            Lk = L[k + 1]
            for i in range(nb):
                ch = CH[k, i]
                sh = SH[k, i]
                sp = 2.0 * sh * ch
                cp = ch * ch - sh * sh
                one = 1.0 - cp
                # joint rotation: by phi about u = (c, s, 0)  (Rodrigues)
                a00 = cp + one * c * c
                a01 = one * c * s
                a02 = sp * s
                a11 = cp + one * s * s
                a12 = -sp * c
                # translation r (2 Q e_z - Q^2 e_z - e_z) in the lower apex frame
                w = rk * (2.0 * sh - sp)
                tx = s * w
                ty = -c * w
                tz = rk * (2.0 * ch - cp - 1.0)
                R00 = R[0, i]
                R01 = R[1, i]
                R02 = R[2, i]
                R10 = R[3, i]
                R11 = R[4, i]
                R12 = R[5, i]
                R20 = R[6, i]
                R21 = R[7, i]
                R22 = R[8, i]
                n02 = R00 * a02 + R01 * a12 + R02 * cp
                n12 = R10 * a02 + R11 * a12 + R12 * cp
                n22 = R20 * a02 + R21 * a12 + R22 * cp
                P[0, i] += R00 * tx + R01 * ty + R02 * tz + n02 * Lk
                P[1, i] += R10 * tx + R11 * ty + R12 * tz + n12 * Lk
                P[2, i] += R20 * tx + R21 * ty + R22 * tz + n22 * Lk
                R[0, i] = R00 * a00 + R01 * a01 - R02 * a02
                R[1, i] = R00 * a01 + R01 * a11 - R02 * a12
                R[2, i] = n02
                R[3, i] = R10 * a00 + R11 * a01 - R12 * a02
                R[4, i] = R10 * a01 + R11 * a11 - R12 * a12
                R[5, i] = n12
                R[6, i] = R20 * a00 + R21 * a01 - R22 * a02
                R[7, i] = R20 * a01 + R21 * a11 - R22 * a12
                R[8, i] = n22
        for i in range(nb):
            b = start + i
            if status[b] != 0:
                for q in range(4):
                    for e in range(4):
                        pose[b, q, e] = math.nan
                continue
            pose[b, 0, 0] = R[0, i]
            pose[b, 0, 1] = R[1, i]
            pose[b, 0, 2] = R[2, i]
            pose[b, 0, 3] = P[0, i]
            pose[b, 1, 0] = R[3, i]
            pose[b, 1, 1] = R[4, i]
            pose[b, 1, 2] = R[5, i]
            pose[b, 1, 3] = P[1, i]
            pose[b, 2, 0] = R[6, i]
            pose[b, 2, 1] = R[7, i]
            pose[b, 2, 2] = R[8, i]
            pose[b, 2, 3] = P[2, i]
            pose[b, 3, 0] = 0.0
            pose[b, 3, 1] = 0.0
            pose[b, 3, 2] = 0.0
            pose[b, 3, 3] = 1.0
    return bad


if AVAILABLE:  # pragma: no branch
    # reassociation and contraction only: NaN and inf keep their meaning (the status checks rely on them)
    _FAST = {"reassoc", "contract", "nsz", "arcp"}
    _closed_form_rows_jit = numba.njit(cache=True, fastmath=_FAST, nogil=True)(_closed_form_rows)


def closed_form_batch(manipulator, T2):
    """``(phi (B, n), tip pose (B, 4, 4), status (B,) int8, number of bad rows)`` for tensions ``(B, m)``.

    ``T2`` must be C-contiguous float64.
    """
    C, L = constants(manipulator)
    B = T2.shape[0]
    n = manipulator.n_joints
    phi = np.empty((B, n))
    pose = np.empty((B, 4, 4))
    status = np.empty(B, dtype=np.int8)
    bad = _closed_form_rows_jit(T2, C, L, phi, pose, status)
    return phi, pose, status, bad


def loaded_terms(*args):  # pragma: no cover - defined below when numba is present
    raise RuntimeError("numba is not installed")
