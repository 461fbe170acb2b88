"""Compiled kernels (numba, optional extra ``fast``); the numpy code paths are the reference.

* :func:`closed_form_batch` -- joint angles, tip pose and the per-row status of
  a batch of tension rows, in blocks of rows (transposed, tendon-major): no
  library calls but one square root per joint (``cos(phi/2)`` and ``sin(phi/2)``
  follow from the two tension sums of the closed form, taken over each joint's
  crossing tendons only, the angle from a 1-ulp rational ``atan``), the chain as
  a unit quaternion, so the loops over rows vectorise.
* :func:`tip_inverse` -- tensions for a tip position (and orientation) of the
  load-free closed form: bounded Levenberg-Marquardt with the analytic Jacobian
  (``vnlkit.tensions_for_tip``'s fast path).
* :func:`loaded_constants` -- the arrays the loaded kernels read (the residual and
  Jacobian of the loaded equilibrium and its continuation are in ``_kernels_loaded``).

``AVAILABLE`` is False when numba is not installed; callers then use numpy.
Results agree with the numpy paths to 1e-12 (tested).
"""

from __future__ import annotations

import math

import numpy as np

import importlib.util

#: numba is installed (it is imported, and the kernels compiled, on first use only)
AVAILABLE = importlib.util.find_spec("numba") is not None

__all__ = ["AVAILABLE", "closed_form_batch", "loaded_constants", "constants", "num_threads", "set_num_threads",
           "tip_inverse", "tip_residual"]


def c_array(a, dtype=np.float64):
    """``a`` as a C-contiguous, writeable array of ``dtype``: the one signature the kernels are compiled for.

    numba compiles a kernel again for every new argument type, and a read-only array (a manipulator's
    fields are read-only) or a strided one is a different type from a plain one: passing every array
    argument through here keeps one compiled version of each kernel (a copy only when ``a`` is read-only,
    strided or of another dtype).
    """
    a = np.ascontiguousarray(a, dtype=dtype)
    return a if a.flags.writeable else a.copy()


def constants(manipulator):
    """Per-manipulator arrays the kernels read (cached on the manipulator).

    ``C`` ``(n, 2m + 3)``: per joint the ``y`` of every crossing tendon (0 where
    not crossing), then ``sqrt(r^2 - y^2)``, then ``cos theta``, ``sin theta``, ``r``;
    and ``L`` ``(n + 1,)`` -- packed so that a single call passes few arguments.
    """
    cache = manipulator.__dict__.setdefault("_kernel_cache", {})
    if "closed" not in cache:
        m = manipulator
        th = m.joint_orientations
        C = np.concatenate([m.crossing_offsets.T, m.crossing_heights.T, np.cos(th)[:, None], np.sin(th)[:, None],
                            m.curve_radii[:, None]], axis=1)
        X = np.zeros((m.n_joints, m.n_tendons + 1), dtype=np.int64)  # per joint: count, crossing tendons
        for k in range(m.n_joints):
            js = np.flatnonzero(m.crossing[:, k])
            X[k, 0] = js.size
            X[k, 1:1 + js.size] = js
        cache["closed"] = (np.ascontiguousarray(C), np.ascontiguousarray(m.disk_lengths))
        cache["crossing_lists"] = X
    return cache["closed"]


def crossing_lists(manipulator):
    """``(n, m + 1)`` int64: per joint the number of tendons crossing it, then their indices (cached)."""
    constants(manipulator)
    return manipulator.__dict__["_kernel_cache"]["crossing_lists"]


_BLOCK = 256
_TMIN, _TMAX = 1e-12, 1e12  # vnlkit._tensions.TENSION_MIN / TENSION_MAX (a test keeps them equal)


# atan to 1 ulp without a library call (so that loops over rows vectorise): the range reduction and the
# rational approximation of Cephes' atan.c (S. L. Moshier), on [0, 0.66] after reduction
_AP = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
       -1.228866684490136173410e2, -6.485021904942025371773e1)
_AQ = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
       4.853903996359136964868e2, 1.945506571482613964425e2)
_T3P8 = 2.41421356237309504880  # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - double(pi/2)


def _atan(x):  # pragma: no cover - compiled
    # the three ranges by selects, one division (no branches: the loops calling it vectorise)
    sign = 1.0 if x >= 0.0 else -1.0
    a = abs(x)
    big = a > _T3P8
    mid = a > 0.66
    y = math.pi / 2 if big else (math.pi / 4 if mid else 0.0)
    extra = _MOREBITS if big else (0.5 * _MOREBITS if mid else 0.0)
    num = -1.0 if big else (a - 1.0 if mid else a)
    den = a if big else (a + 1.0 if mid else 1.0)
    a = num / den
    z = a * a
    p = (((_AP[0] * z + _AP[1]) * z + _AP[2]) * z + _AP[3]) * z + _AP[4]
    q = ((((z + _AQ[0]) * z + _AQ[1]) * z + _AQ[2]) * z + _AQ[3]) * z + _AQ[4]
    return sign * (y + (a * (z * p / q) + a + extra))


def _joint(ch, sh, sp, cp, c, s, r):  # pragma: no cover - compiled
    """One rolling joint from cos/sin of phi/2 and phi: the rotation by phi about u = (c, s, 0)
    (Rodrigues; entries a00 a01 a02 a11 a12 a22 = cp, the rest by symmetry) and the translation
    r (2 Q e_z - Q^2 e_z - e_z) in the lower apex frame (as in ``_kinematics._rolling``)."""
    one = 1.0 - cp
    w = r * (2.0 * sh - sp)
    return (cp + one * c * c, one * c * s, sp * s, cp + one * s * s, -sp * c, cp, s * w, -c * w,
            r * (2.0 * ch - cp - 1.0))


def _closed_form_rows(T, C, L, X, phi, pose, status):  # pragma: no cover - compiled
    """Rows in blocks: the block's tensions transposed (tendon-major, so that every loop below runs over
    rows and vectorises), the status flags, the two tension sums of every joint over its crossing tendons
    only (``X[k, 0]`` of them, indices ``X[k, 1:]``), then angles, half-angle cosines/sines and the pose
    chain joint by joint across the block."""
    B, mt = T.shape
    n = C.shape[0]
    bad = 0
    TT = np.empty((mt, _BLOCK))
    NF = np.empty(_BLOCK, dtype=np.bool_)
    NG = np.empty(_BLOCK, dtype=np.bool_)
    OR = np.empty(_BLOCK, dtype=np.bool_)
    SL = np.empty(_BLOCK, dtype=np.bool_)
    NUM = np.empty(_BLOCK)
    DEN = np.empty(_BLOCK)
    CH = np.empty((n, _BLOCK))
    SH = np.empty((n, _BLOCK))
    PH = np.empty((n, _BLOCK))
    R = np.empty((4, _BLOCK))  # the chain's quaternion
    P = np.empty((3, _BLOCK))
    for start in range(0, B, _BLOCK):
        nb = min(_BLOCK, B - start)
        for i in range(nb):
            NF[i] = False
            NG[i] = False
            OR[i] = False
            SL[i] = False
        for i in range(nb):
            for j in range(mt):
                TT[j, i] = T[start + i, j]
        for j in range(mt):
            for i in range(nb):
                t = TT[j, i]
                NF[i] |= ~(abs(t) < math.inf)  # NaN or infinite (bitwise, not `or`: no branches)
                NG[i] |= t < 0.0
                OR[i] |= ((0.0 < t) & (t < _TMIN)) | (t > _TMAX)
        for k in range(n):
            for i in range(nb):
                NUM[i] = 0.0
                DEN[i] = 0.0
            for q in range(X[k, 0]):
                j = X[k, q + 1]
                y = C[k, j]
                h = C[k, mt + j]
                for i in range(nb):
                    t = TT[j, i]
                    NUM[i] += t * y
                    DEN[i] += t * h
            # tan(phi/2) = -num/den with den > 0, so |phi/2| < pi/2; den <= 0: no tension crosses joint k
            for i in range(nb):
                SL[i] |= not (DEN[i] > 0.0)
                SH[k, i] = -NUM[i] / DEN[i] if DEN[i] > 0.0 else 0.0
        for i in range(nb):
            # Status: NONFINITE_TENSION, then NEGATIVE_TENSION, TENSION_OUT_OF_RANGE, SLACK_JOINT
            code = 1 if NF[i] else (2 if NG[i] else (7 if OR[i] else (3 if SL[i] else 0)))
            status[start + i] = code
            if code != 0:
                bad += 1
                for k in range(n):
                    SH[k, i] = 0.0
        # angles, cos(phi/2) and sin(phi/2) from t = tan(phi/2), across the block (no calls: vectorised)
        for k in range(n):
            for i in range(nb):
                tq = SH[k, i]
                PH[k, i] = 2.0 * _atan(tq)
                ch = 1.0 / math.sqrt(1.0 + tq * tq)
                CH[k, i] = ch
                SH[k, i] = tq * ch
        for i in range(nb):
            b = start + i
            ok = status[b] == 0
            for k in range(n):
                phi[b, k] = PH[k, i] if ok else math.nan
        # the chain as a unit quaternion (w, x, y, z) of the frame below joint k and its apex P: joint k turns by
        # (cos(phi/2), sin(phi/2) u), u = (c, s, 0), and moves P by the lower frame's
        # (s W, -c W, Z), W = r (2 sin(phi/2) - sin phi) + L sin phi, Z = r (2 cos(phi/2) - cos phi - 1) + L cos phi
        for i in range(nb):
            R[0, i] = 1.0
            R[1, i] = 0.0
            R[2, i] = 0.0
            R[3, i] = 0.0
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
                W = rk * (2.0 * sh - sp) + Lk * sp
                v0 = s * W
                v1 = -c * W
                v2 = rk * (2.0 * ch - cp - 1.0) + Lk * cp
                qw = R[0, i]
                qx = R[1, i]
                qy = R[2, i]
                qz = R[3, i]
                # v' = v + qw t + q x t, t = 2 q x v
                t0 = 2.0 * (qy * v2 - qz * v1)
                t1 = 2.0 * (qz * v0 - qx * v2)
                t2 = 2.0 * (qx * v1 - qy * v0)
                P[0, i] += v0 + qw * t0 + (qy * t2 - qz * t1)
                P[1, i] += v1 + qw * t1 + (qz * t0 - qx * t2)
                P[2, i] += v2 + qw * t2 + (qx * t1 - qy * t0)
                bx = sh * c
                by = sh * s
                R[0, i] = qw * ch - qx * bx - qy * by
                R[1, i] = qw * bx + qx * ch - qz * by
                R[2, i] = qw * by + qy * ch + qz * bx
                R[3, i] = qx * by - qy * bx + qz * ch
        for i in range(nb):
            b = start + i
            if status[b] != 0:
                for q in range(4):
                    for e in range(4):
                        pose[b, q, e] = math.nan
                continue
            qw = R[0, i]
            qx = R[1, i]
            qy = R[2, i]
            qz = R[3, i]
            pose[b, 0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
            pose[b, 0, 1] = 2.0 * (qx * qy - qz * qw)
            pose[b, 0, 2] = 2.0 * (qx * qz + qy * qw)
            pose[b, 1, 0] = 2.0 * (qx * qy + qz * qw)
            pose[b, 1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
            pose[b, 1, 2] = 2.0 * (qy * qz - qx * qw)
            pose[b, 2, 0] = 2.0 * (qx * qz - qy * qw)
            pose[b, 2, 1] = 2.0 * (qy * qz + qx * qw)
            pose[b, 2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)
            for q in range(3):
                pose[b, q, 3] = P[q, i]
                pose[b, 3, q] = 0.0
            pose[b, 3, 3] = 1.0
    return bad


_JIT = {}


def _compiled(name):
    """The numba-compiled kernel ``name`` (compiled, or loaded from numba's cache, on first use)."""
    if name not in _JIT:
        import numba

        g = globals()
        if "_joint" not in _JIT:  # the helpers the kernels call, compiled to be inlined
            _JIT["_joint"] = True
            g["_joint"] = numba.njit(inline="always")(_joint)
            g["_cross"] = numba.njit(inline="always")(_cross)
            g["_atan"] = numba.njit(inline="always")(_atan)
        if name == "_tip_lm":
            g["_tip_eval"] = _compiled("_tip_eval")
            g["_tip_step"] = _compiled("_tip_step")
        # reassociation and contraction only: NaN and inf keep their meaning (the status checks rely on them)
        fast = {"reassoc", "contract", "nsz", "arcp"} if name == "_closed_form_rows" else False
        # numpy's error model: a division is an instruction, not a branch raising ZeroDivisionError (the
        # kernels never divide by zero: every divisor is guarded), so the loops over rows vectorise
        _JIT[name] = numba.njit(cache=True, nogil=True, fastmath=fast, error_model="numpy")(g[name])
    return _JIT[name]


def closed_form_batch(manipulator, T2):
    """``(phi (B, n), tip pose (B, 4, 4), status (B,) int8, number of bad rows)`` for tensions ``(B, m)``
    (any array: taken as C-contiguous float64 by :func:`c_array`)."""
    C, L = constants(manipulator)
    X = crossing_lists(manipulator)
    T2 = c_array(T2)
    B = T2.shape[0]
    n = manipulator.n_joints
    phi = np.empty((B, n))
    pose = np.empty((B, 4, 4))
    status = np.empty(B, dtype=np.int8)
    kernel = _compiled("_closed_form_rows")
    threads = min(num_threads(), B // _MIN_ROWS_PER_THREAD)
    if threads <= 1:
        bad = kernel(T2, C, L, X, phi, pose, status)
    else:  # the kernel releases the GIL (nogil): contiguous row ranges on threads, one per core
        from concurrent.futures import ThreadPoolExecutor

        edges = np.linspace(0, B, threads + 1).astype(int)
        with ThreadPoolExecutor(threads) as pool:
            parts = [pool.submit(kernel, T2[a:b], C, L, X, phi[a:b], pose[a:b], status[a:b])
                     for a, b in zip(edges[:-1], edges[1:])]
            bad = sum(f.result() for f in parts)
    return phi, pose, status, bad


_MIN_ROWS_PER_THREAD = 20_000  # below this a thread costs more than it saves
_THREADS = None


def num_threads() -> int:
    """Threads a batch solve uses: :func:`set_num_threads`, else ``VNLKIT_NUM_THREADS``, else every core."""
    import os

    if _THREADS is not None:
        return _THREADS
    env = os.environ.get("VNLKIT_NUM_THREADS", "")
    if env.strip():
        try:
            n = int(env)
        except ValueError:
            raise ValueError(f"VNLKIT_NUM_THREADS must be a whole number >= 1, got {env!r}") from None
        if n < 1:
            raise ValueError(f"VNLKIT_NUM_THREADS must be a whole number >= 1, got {env!r}")
        return n
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def set_num_threads(n) -> None:
    """Cap the threads of batch solves (``None``: back to ``VNLKIT_NUM_THREADS`` or every core).

    Results do not depend on it: each row is computed by the same code on whichever thread.
    """
    global _THREADS
    if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1):
        raise ValueError(f"Expected `n` to be a whole number >= 1 or None, got {n!r}")
    _THREADS = None if n is None else int(n)


def _cross(a0, a1, a2, b0, b1, b2):  # pragma: no cover - compiled
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def loaded_constants(manipulator):
    """The manipulator's arrays :func:`_loaded_rows` reads (cached on the manipulator)."""
    cache = manipulator.__dict__.setdefault("_kernel_cache", {})
    if "loaded" not in cache:
        m = manipulator
        r = m.curve_radii
        cache["loaded"] = (np.ascontiguousarray(m.span_angles),
                           np.ascontiguousarray(m.crossing.astype(np.float64)), np.ascontiguousarray(r),
                           np.ascontiguousarray(np.cos(m.joint_orientations)),
                           np.ascontiguousarray(np.sin(m.joint_orientations)), np.ascontiguousarray(m.disk_lengths))
    return cache["loaded"]


def _tip_eval(T, C, L, p_t, Rt, use_R, length, r, J):  # pragma: no cover - compiled
    """Residual ``r`` (3 or 6: tip position minus target, m; then ``length`` times the rotation vector of
    ``R_tip Rt^T``) and its Jacobian ``J`` (rows, n_tendons) in the tensions, of the load-free closed form.

    ``d phi_k / d T_j = -2 (den_k y_jk - num_k h_jk) / (num_k^2 + den_k^2)`` and the tip Jacobian's
    column ``[u_k x (p_tip - c_k); u_k]`` (``vnlkit._kinematics.tip_jacobian``).  The orientation rows use
    the angular velocity (exact at the target, where the rotation vector is zero).  Returns
    ``(ok, |r|^2)``; ``ok`` is False when a joint is crossed by no tension (no equilibrium).
    """
    n = C.shape[0]
    mt = T.shape[0]
    k_rows = 6 if use_R else 3
    D = np.empty((n, mt))
    CH = np.empty(n)
    SH = np.empty(n)
    for k in range(n):
        num = 0.0
        den = 0.0
        for j in range(mt):
            num += T[j] * C[k, j]
            den += T[j] * C[k, mt + j]
        if not (den > 0.0):
            return False, math.inf
        q = num * num + den * den
        for j in range(mt):
            D[k, j] = -2.0 * (den * C[k, j] - num * C[k, mt + j]) / q
        tq = -num / den
        ch = 1.0 / math.sqrt(1.0 + tq * tq)
        CH[k] = ch
        SH[k] = tq * ch
    U = np.empty((n, 3))
    Cc = np.empty((n, 3))
    R = np.eye(3)
    P = np.zeros(3)
    P[2] = L[0]
    for k in range(n):
        c = C[k, 2 * mt]
        s = C[k, 2 * mt + 1]
        rk = C[k, 2 * mt + 2]
        ch = CH[k]
        sh = SH[k]
        cl0, cl1, cl2 = rk * s * sh, -rk * c * sh, rk * (ch - 1.0)
        for a in range(3):
            U[k, a] = R[a, 0] * c + R[a, 1] * s
            Cc[k, a] = P[a] + R[a, 0] * cl0 + R[a, 1] * cl1 + R[a, 2] * cl2
        a00, a01, a02, a11, a12, cp, tx, ty, tz = _joint(ch, sh, 2.0 * sh * ch, ch * ch - sh * sh, c, s, rk)
        Lk = L[k + 1]
        for a in range(3):
            R0, R1, R2 = R[a, 0], R[a, 1], R[a, 2]
            n2 = R0 * a02 + R1 * a12 + R2 * cp
            P[a] += R0 * tx + R1 * ty + R2 * tz + n2 * Lk
            R[a, 0] = R0 * a00 + R1 * a01 - R2 * a02
            R[a, 1] = R0 * a01 + R1 * a11 - R2 * a12
            R[a, 2] = n2
    for a in range(3):
        r[a] = P[a] - p_t[a]
    if use_R:
        E = np.empty((3, 3))
        for a in range(3):
            for b in range(3):
                E[a, b] = R[a, 0] * Rt[b, 0] + R[a, 1] * Rt[b, 1] + R[a, 2] * Rt[b, 2]
        s0 = 0.5 * (E[2, 1] - E[1, 2])
        s1 = 0.5 * (E[0, 2] - E[2, 0])
        s2 = 0.5 * (E[1, 0] - E[0, 1])
        sn = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        ang = math.atan2(sn, 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0))
        f = length * (ang / sn if sn > 1e-300 else 1.0)
        r[3] = f * s0
        r[4] = f * s1
        r[5] = f * s2
    Jp = np.empty((k_rows, n))
    for k in range(n):
        d0, d1, d2 = P[0] - Cc[k, 0], P[1] - Cc[k, 1], P[2] - Cc[k, 2]
        x0, x1, x2 = _cross(U[k, 0], U[k, 1], U[k, 2], d0, d1, d2)
        Jp[0, k] = x0
        Jp[1, k] = x1
        Jp[2, k] = x2
        if use_R:
            Jp[3, k] = U[k, 0] * length
            Jp[4, k] = U[k, 1] * length
            Jp[5, k] = U[k, 2] * length
    for i in range(k_rows):
        for j in range(mt):
            acc = 0.0
            for k in range(n):
                acc += Jp[i, k] * D[k, j]
            J[i, j] = acc
    cost = 0.0
    for i in range(k_rows):
        cost += r[i] * r[i]
    return True, cost


def _tip_step(J, r, T, lo, hi, free, lam, A, y, Tn):  # pragma: no cover - compiled
    """The damped minimum-norm step over the free tensions into ``Tn`` (projected on the box); a tension at a
    bound that the step would push out is held and the step recomputed.  False if the system is singular."""
    k_rows, mt = J.shape
    for _ in range(mt + 1):
        scale = 0.0
        for a in range(k_rows):
            for b in range(k_rows):
                acc = 0.0
                for j in range(mt):
                    if free[j]:
                        acc += J[a, j] * J[b, j]
                A[a, b] = acc
            if A[a, a] > scale:
                scale = A[a, a]
        if not (scale > 0.0):
            return False
        for a in range(k_rows):
            A[a, a] += lam * scale
            y[a] = -r[a]
        # Cholesky solve of the (k, k) system (symmetric positive definite with the damping)
        for a in range(k_rows):
            for b in range(a + 1):
                acc = A[a, b]
                for e in range(b):
                    acc -= A[a, e] * A[b, e]
                if a == b:
                    if not (acc > 0.0):
                        return False
                    A[a, a] = math.sqrt(acc)
                else:
                    A[a, b] = acc / A[b, b]
        for a in range(k_rows):
            acc = y[a]
            for e in range(a):
                acc -= A[a, e] * y[e]
            y[a] = acc / A[a, a]
        for a in range(k_rows - 1, -1, -1):
            acc = y[a]
            for e in range(a + 1, k_rows):
                acc -= A[e, a] * y[e]
            y[a] = acc / A[a, a]
        again = False
        for j in range(mt):
            step = 0.0
            if free[j]:
                for a in range(k_rows):
                    step += J[a, j] * y[a]
                if (T[j] <= lo[j] and step < 0.0) or (T[j] >= hi[j] and step > 0.0):
                    free[j] = False
                    again = True
            v = T[j] + step
            Tn[j] = lo[j] if v < lo[j] else (hi[j] if v > hi[j] else v)
        if not again:
            return True
    return True


def _tip_lm(T, C, L, lo, hi, p_t, Rt, use_R, length, rescale, stop, max_iter, lam0):  # pragma: no cover - compiled
    """Bounded Levenberg-Marquardt on :func:`_tip_eval`'s residual from ``T`` (updated in place).

    Each step is the damped minimum-norm Gauss-Newton step ``dT = J_F^T (J_F J_F^T + lam I)^{-1} (-r)``
    over the free tensions ``F`` (those at a bound whose gradient pushes out of the box are held), then
    projected on the box; a step that does not lower ``|r|`` is refused and the damping raised.  With
    ``rescale`` (no loads: the shape depends on the tension ratios only) every accepted point is scaled so
    that its smallest tension is ``lo``.  ``lam0``: the first damping (relative to the largest diagonal of
    ``J J^T``).  Stops once ``|r| <= stop``.  Returns ``(|r|, evaluations)``.
    """
    mt = T.shape[0]
    k_rows = 6 if use_R else 3
    r = np.empty(k_rows)
    J = np.empty((k_rows, mt))
    r2 = np.empty(k_rows)
    J2 = np.empty((k_rows, mt))
    Tn = np.empty(mt)
    free = np.empty(mt, dtype=np.bool_)
    A = np.empty((k_rows, k_rows))
    y = np.empty(k_rows)
    ok, cost = _tip_eval(T, C, L, p_t, Rt, use_R, length, r, J)
    nfev = 1
    if not ok:
        return math.inf, nfev
    lam = lam0
    stop2 = stop * stop
    for _ in range(max_iter):
        if cost <= stop2:
            break
        for j in range(mt):
            g = 0.0
            for i in range(k_rows):
                g += J[i, j] * r[i]
            free[j] = not ((T[j] <= lo[j] and g > 0.0) or (T[j] >= hi[j] and g < 0.0))
        good = _tip_step(J, r, T, lo, hi, free, lam, A, y, Tn)
        if not good:
            lam *= 10.0
            if lam > 1e12:
                break
            continue
        ok, c2 = _tip_eval(Tn, C, L, p_t, Rt, use_R, length, r2, J2)
        nfev += 1
        if ok and c2 < cost:
            f = 1.0
            if rescale:
                tmin = Tn[0]
                for j in range(1, mt):
                    if Tn[j] < tmin:
                        tmin = Tn[j]
                if tmin > 0.0 and lo[0] > 0.0:
                    f = lo[0] / tmin
            for j in range(mt):
                T[j] = Tn[j] * f
                for i in range(k_rows):
                    J[i, j] = J2[i, j] / f
            for i in range(k_rows):
                r[i] = r2[i]
            cost = c2
            lam = max(lam * 0.2, 1e-15)
        else:
            lam *= 8.0
            if lam > 1e12:
                break
    return math.sqrt(cost), nfev


def tip_inverse(manipulator, T0, lo, hi, p_target, R_target, length, rescale, stop, max_iter=200, lam0=1e-3):
    """Compiled :func:`_tip_lm` from ``T0`` (equal circles, no loads): ``(T, |r|, evaluations, phi, pose,
    status)``, the last three the forward solve at ``T`` by :func:`closed_form_batch`'s kernel (its numbers,
    bit for bit)."""
    C, L = constants(manipulator)
    T = np.array(T0, dtype=np.float64)
    use_R = R_target is not None
    Rt = c_array(R_target) if use_R else _EYE
    res, nfev = _compiled("_tip_lm")(T, C, L, lo, hi, p_target, Rt, use_R, float(length), bool(rescale),
                                     float(stop), int(max_iter), float(lam0))
    phi = np.empty((1, C.shape[0]))
    pose = np.empty((1, 4, 4))
    status = np.empty(1, dtype=np.int8)
    _compiled("_closed_form_rows")(T[None], C, L, crossing_lists(manipulator), phi, pose, status)
    return T, res, nfev, phi[0], pose[0], int(status[0])


_EYE = np.eye(3)


def tip_residual(manipulator, T, p_target, R_target=None, length=1.0):
    """Compiled :func:`_tip_eval` (for tests): ``(ok, residual, Jacobian)``."""
    C, L = constants(manipulator)
    use_R = R_target is not None
    k = 6 if use_R else 3
    r = np.empty(k)
    J = np.empty((k, manipulator.n_tendons))
    Rt = c_array(R_target) if use_R else _EYE
    ok, _ = _compiled("_tip_eval")(c_array(T), C, L, c_array(p_target), Rt, use_R, float(length), r, J)
    return ok, r, J
