"""Compiled outputs of a solve (numba): every geometric and contact output in one pass, and the disks' clearance.

* :func:`outputs_batch` -- for two equal circles at every joint (the closed-form case): per row the disk
  poses, hole positions, tendon lengths, contact forces and moments, and the contacts' normal and in-plane
  tangential forces, in one compiled pass over the rows (threads as :func:`vnlkit.set_num_threads`).  The
  numpy reference is ``vnlkit._kinematics`` (``disk_poses``, ``hole_positions``, ``tendon_lengths``) and
  ``vnlkit._statics.contact_loads`` / ``vnlkit._feasibility.contact_feasibility``; the results agree to
  1e-12 (tests/test_kernels_outputs.py).  Other faces, and contacts given by a solver (loaded, friction,
  displacement solves), use the numpy paths.
* :func:`clearance_batch` -- the self-collision check of ``vnlkit._feasibility`` compiled: GJK on the disks'
  support functions, pair by pair, the pairs of a row in increasing order of a rigorous lower bound and
  skipped once the bound proves them neither the nearest pair nor colliding.  Overlapping pairs are handed
  back to the numpy EPA (``_feasibility._penetration``) with GJK's last simplex.  Faces: flat, circles and
  ellipses (a sampled profile uses the numpy path).

``AVAILABLE`` (from ``vnlkit._kernels``) is False without numba; callers then use numpy.
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernels

__all__ = ["NAMES", "supported", "outputs_batch", "clearance_supported", "clearance_batch"]

_MIN_ROWS_PER_THREAD = 4_000  # below this a thread costs more than it saves


def supported(manipulator) -> bool:
    """The compiled outputs serve this manipulator: numba is installed and every joint is two equal circles."""
    return _kernels.AVAILABLE and bool(manipulator.equal_circles)


def _constants(m):
    """Per-manipulator arrays of :func:`_outputs_rows` (cached on the manipulator)."""
    cache = m.__dict__.setdefault("_kernel_cache", {})
    if "outputs" not in cache:
        from ._statics import _bottom_holes

        X = m.crossing
        n = m.n_joints
        th = m.joint_orientations
        J = np.stack([np.cos(th), np.sin(th), m.curve_radii], axis=1)  # per joint: cos theta, sin theta, r
        tau, d = m.tendon_angles, m.tendon_offsets
        # per tendon and joint: hole x, y (apex frames), lower depth, upper depth, cos psi, bottom hole in disk k's
        # paper frame (x, y, z) (zero where the tendon does not cross), sin psi
        H = np.zeros((m.n_tendons, n, 9))
        H[..., 0] = (d * np.cos(tau))[:, None]
        H[..., 1] = (d * np.sin(tau))[:, None]
        H[..., 2] = m.face_depths[..., 0]
        H[..., 3] = m.face_depths[..., 1]
        H[..., 4] = np.cos(m.span_angles)
        H[..., 8] = np.sin(m.span_angles)
        H[..., 5:8] = _bottom_holes(m) * X[..., None]
        cache["outputs"] = (np.ascontiguousarray(J), np.ascontiguousarray(H), np.ascontiguousarray(X),
                            np.ascontiguousarray(m.disk_lengths, dtype=float),
                            np.ascontiguousarray(_straight(m)))
    return cache["outputs"]


def _straight(m):
    from ._kinematics import straight_tendon_lengths

    return straight_tendon_lengths(m)


def _outputs_rows(phi, T, status, J, H, X, L, l0, poses, holes, lengths, forces, moments, normal, tangential):  # pragma: no cover - compiled
    """Every output of rows ``phi (B, n)``, ``T (B, m)`` into the arrays given (flagged rows: NaN)."""
    B, n = phi.shape
    mt = T.shape[1]
    nan = math.nan
    for b in range(B):
        if status[b] != 0:
            poses[b, :, :, :] = nan
            holes[b, :, :, :, :] = nan
            lengths[b, :] = nan
            forces[b, :, :] = nan
            moments[b, :, :] = nan
            normal[b, :] = nan
            tangential[b, :] = nan
            continue
        R00, R01, R02, R10, R11, R12, R20, R21, R22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        P0, P1, P2 = 0.0, 0.0, 0.0  # bottom apex of disk 0
        for q in range(mt):
            lengths[b, q] = l0[q]
        for i in range(n + 1):
            # disk i: pose at mid-length from its bottom apex
            h = 0.5 * L[i]
            p = poses[b, i]
            p[0, 0], p[0, 1], p[0, 2], p[0, 3] = R00, R01, R02, P0 + R02 * h
            p[1, 0], p[1, 1], p[1, 2], p[1, 3] = R10, R11, R12, P1 + R12 * h
            p[2, 0], p[2, 1], p[2, 2], p[2, 3] = R20, R21, R22, P2 + R22 * h
            p[3, 0], p[3, 1], p[3, 2], p[3, 3] = 0.0, 0.0, 0.0, 1.0
            if i == n:
                break
            k = i  # joint k+1 (column k) above disk i
            # top apex of disk i (the frame of joint k+1's lower holes)
            Q0, Q1, Q2 = P0 + R02 * L[i], P1 + R12 * L[i], P2 + R22 * L[i]
            x = phi[b, k]
            c, s, r = J[k, 0], J[k, 1], J[k, 2]
            cp, sp = math.cos(x), math.sin(x)
            ch, sh = math.cos(0.5 * x), math.sin(0.5 * x)
            one = 1.0 - cp
            a00, a01, a02 = cp + one * c * c, one * c * s, sp * s
            a10, a11, a12 = a01, cp + one * s * s, -sp * c
            a20, a21, a22 = -a02, -a12, cp
            w = r * (2.0 * sh - sp)
            tx, ty, tz = s * w, -c * w, r * (2.0 * ch - cp - 1.0)
            # bottom apex of disk i+1
            P0 = Q0 + R00 * tx + R01 * ty + R02 * tz
            P1 = Q1 + R10 * tx + R11 * ty + R12 * tz
            P2 = Q2 + R20 * tx + R21 * ty + R22 * tz
            N00 = R00 * a00 + R01 * a10 + R02 * a20
            N01 = R00 * a01 + R01 * a11 + R02 * a21
            N02 = R00 * a02 + R01 * a12 + R02 * a22
            N10 = R10 * a00 + R11 * a10 + R12 * a20
            N11 = R10 * a01 + R11 * a11 + R12 * a21
            N12 = R10 * a02 + R11 * a12 + R12 * a22
            N20 = R20 * a00 + R21 * a10 + R22 * a20
            N21 = R20 * a01 + R21 * a11 + R22 * a21
            N22 = R20 * a02 + R21 * a12 + R22 * a22
            # holes of joint k+1: lower exits (top apex of disk i, rotation R), upper entries (bottom apex of
            # disk i+1, rotation N); the tendon sums of the contact loads
            Tb, S0, S1, S2 = 0.0, 0.0, 0.0, 0.0
            for q in range(mt):
                hq = holes[b, q, k]
                if not X[q, k]:
                    hq[:, :] = nan
                    continue
                hx, hy, dl, du = H[q, k, 0], H[q, k, 1], H[q, k, 2], H[q, k, 3]
                hq[0, 0] = R00 * hx + R01 * hy - R02 * dl + Q0
                hq[0, 1] = R10 * hx + R11 * hy - R12 * dl + Q1
                hq[0, 2] = R20 * hx + R21 * hy - R22 * dl + Q2
                hq[1, 0] = N00 * hx + N01 * hy + N02 * du + P0
                hq[1, 1] = N10 * hx + N11 * hy + N12 * du + P1
                hq[1, 2] = N20 * hx + N21 * hy + N22 * du + P2
                cpsi = H[q, k, 4]  # cos(psi + phi/2) = cos psi cos(phi/2) - sin psi sin(phi/2)
                lengths[b, q] += 2.0 * r * (cpsi - (cpsi * ch - H[q, k, 8] * sh))
                t = T[b, q]
                Tb += t
                S0 += t * H[q, k, 5]
                S1 += t * H[q, k, 6]
                S2 += t * H[q, k, 7]
            # contact loads (vnlkit._statics.contact_loads): f = Tb (0, sh, ch); M = -(S - Tb r_cb) x (0, -sh, -ch)
            # with its x component dropped, r_cb = (0, -r sh, -r ch + r - L/2): only (S - Tb r_cb)_x = S0 enters
            forces[b, k, 0] = 0.0
            forces[b, k, 1] = Tb * sh
            forces[b, k, 2] = Tb * ch
            moments[b, k, 0] = 0.0
            moments[b, k, 1] = -S0 * ch
            moments[b, k, 2] = S0 * sh
            # the common normal of two equal circles is the bisector (0, sin phi/2, cos phi/2)
            normal[b, k] = forces[b, k, 1] * sh + forces[b, k, 2] * ch
            tangential[b, k] = -forces[b, k, 1] * ch + forces[b, k, 2] * sh
            R00, R01, R02, R10, R11, R12, R20, R21, R22 = N00, N01, N02, N10, N11, N12, N20, N21, N22


_JIT = {}


def _compiled(name):
    """The numba-compiled kernel ``name`` (compiled, or loaded from numba's cache, on first use)."""
    if name not in _JIT:
        import numba

        _JIT[name] = numba.njit(cache=True, nogil=True, error_model="numpy")(globals()[name])
    return _JIT[name]


def outputs_batch(manipulator, joint_angles, tensions, status):
    """Every geometric and contact output of a closed-form solve, flagged rows NaN.

    Parameters
    ----------
    manipulator : Manipulator
        Two equal circles at every joint (:func:`supported`).
    joint_angles : ndarray, shape (..., n_joints)
        rad.
    tensions : ndarray, shape (..., n_tendons)
        N.
    status : ndarray, shape (...)
        Rows with ``status != 0`` give NaN everywhere.

    Returns
    -------
    dict
        ``disk_poses`` ``(..., n_disks, 4, 4)`` m, ``hole_positions`` ``(..., n_tendons, n_joints, 2, 3)`` m,
        ``tendon_lengths`` ``(..., n_tendons)`` m, ``contact_forces`` and ``contact_moments``
        ``(..., n_joints, 3)`` N and N m, ``contact_normal_forces`` and ``contact_tangential_forces``
        ``(..., n_joints)`` N; as ``vnlkit.Equilibrium``'s attributes of those names.

    Examples
    --------
    >>> import numpy as np, vnlkit
    >>> m = vnlkit.load("paper-1")
    >>> out = outputs_batch(m, np.zeros(9), np.array([1.0, 1.0]), np.int8(0))
    >>> round(float(out["disk_poses"][1, 2, 3]) * 1e3, 6), out["hole_positions"].shape
    (18.0, (2, 9, 2, 3))
    """
    m = manipulator
    J, H, X, L, l0 = _constants(m)
    phi = np.asarray(joint_angles, float)
    batch = phi.shape[:-1]
    n, mt = m.n_joints, m.n_tendons
    phi2 = np.ascontiguousarray(phi.reshape(-1, n))
    T2 = np.ascontiguousarray(np.asarray(tensions, float).reshape(-1, mt))
    B = phi2.shape[0]
    st = np.ascontiguousarray(np.asarray(status).reshape(-1))
    out = (np.empty(batch + (n + 1, 4, 4)), np.empty(batch + (mt, n, 2, 3)), np.empty(batch + (mt,)),
           np.empty(batch + (n, 3)), np.empty(batch + (n, 3)), np.empty(batch + (n,)), np.empty(batch + (n,)))
    flat = [o.reshape((B,) + o.shape[len(batch):]) for o in out]  # views of the outputs
    kernel = _compiled("_outputs_rows")
    threads = 1 if B < 2 * _MIN_ROWS_PER_THREAD else min(_kernels.num_threads(), B // _MIN_ROWS_PER_THREAD)
    if threads <= 1:
        kernel(phi2, T2, st, J, H, X, L, l0, *flat)
    else:  # nogil: contiguous row ranges on threads
        from concurrent.futures import ThreadPoolExecutor

        edges = np.linspace(0, B, threads + 1).astype(int)
        with ThreadPoolExecutor(threads) as pool:
            parts = [pool.submit(kernel, phi2[a:e], T2[a:e], st[a:e], J, H, X, L, l0, *(o[a:e] for o in flat))
                     for a, e in zip(edges[:-1], edges[1:])]
            for f in parts:
                f.result()
    return dict(zip(NAMES, out))


#: the outputs of :func:`outputs_batch`, in order
NAMES = ("disk_poses", "hole_positions", "tendon_lengths", "contact_forces", "contact_moments",
         "contact_normal_forces", "contact_tangential_forces")
