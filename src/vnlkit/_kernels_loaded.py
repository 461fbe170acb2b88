"""Compiled loaded solves (numba): the load continuation and its Newton steps, per row, in one call.

The reference is :func:`vnlkit._loaded.solve_loaded` (numpy, batched in lock-step).  This kernel runs the same
algorithm on each row in turn -- the load ramped from 0 in ``ramp_steps`` steps, each step's Newton with the
shift that makes it descend where ``K`` is not positive definite, a step halved when it does not converge,
jumps more than ``max_jump`` or leaves the stable branch, doubled after a success.  Three things differ,
none in the answer: ``G`` and ``K`` come from :func:`_gk`, the reference kernel's formulas with ``K``'s
coupling terms regrouped into dot products (the residual of ``_loads``, tested against its numpy path);
positive definiteness is decided by a Cholesky factorisation (the eigenvalue is computed only where it
fails, to set the shift); and the linear solves are Gaussian elimination with partial pivoting written out
for these small systems (both from ``_kernels_common``).  A row whose branch ends (the step would shrink below ``min_step``: a
snap-through) is handed back unfinished, in exactly the state the numpy loop would be in, and the numpy
solver finishes it (its trust-region descent).  Same angles as the reference to round-off and the same
iteration counts (tests/test_kernels_loaded.py).
"""

from __future__ import annotations

import math
import types

import numpy as np

from . import _kernels, _kernels_common

__all__ = ["AVAILABLE", "continuation"]

AVAILABLE = _kernels.AVAILABLE
_MIN_ROWS_PER_THREAD = 64  # a loaded row costs ~100x a closed-form row
_joint = _cross = None  # in the compiled functions' globals: vnlkit._kernels' helpers, compiled
_tip = _solve_small = _cholesky = None  # likewise: vnlkit._kernels_common's


def _gk(T, phi, lam, psi, Xf, r, ct, st, L, bodies, local, forces, moments, G, K, R, p, u, c, dc, F, A, S, M,
        W, Z, V):  # pragma: no cover - compiled
    """``G`` (n,) and ``K`` (n, n) of one row: ``G = dV_T/dphi - lam Q`` and its Jacobian (vnlkit._loads).

    The chain, then the loads' sums above every joint (suffix sums from the tip); ``K``'s coupling terms are
    grouped so that each costs a dot product:
    for ``l < k`` (loads above joint k, axis ``u_l``), ``d_kl = u_l . z_k`` with
    ``z_k = S_k^T u_k - (u_k . c_k) F_k - (tr S_k - c_k . F_k) u_k + u_k x W_k``, and for ``l >= k``,
    ``d_kl = u_k . v_l`` with ``v_l = S_l u_l - c_l (u_l . F_l) - u_l (tr S_l - c_l . F_l)`` (sums over the
    loads above joint l), which is the triple product ``(u_l x u_k) . W_k = u_l . (u_k x W_k)`` and
    ``u_k . S u_l = u_l . S^T u_k`` applied to the reference's terms.  Scratch arrays from the caller.
    """
    mt = T.shape[0]
    n = phi.shape[0]
    nb = n + 1
    P = bodies.shape[0]
    for a in range(3):
        for e in range(3):
            R[0, a, e] = 1.0 if a == e else 0.0
        p[0, a] = 0.0
    for k in range(1, nb):
        q = phi[k - 1]
        h = 0.5 * q
        ch, sh = math.cos(h), math.sin(h)
        cs, sn, rk = ct[k - 1], st[k - 1], r[k - 1]
        a00, a01, a02, a11, a12, cq, t0, t1, t2 = _joint(ch, sh, math.sin(q), math.cos(q), cs, sn, rk)
        cl0, cl1, cl2 = rk * sn * sh, -rk * cs * sh, rk * (ch - 1.0)
        dl0, dl1, dl2 = rk * sn * ch / 2, -rk * cs * ch / 2, -rk * sh / 2
        Lk = L[k - 1]
        for a in range(3):
            x0, x1, x2 = R[k - 1, a, 0], R[k - 1, a, 1], R[k - 1, a, 2]
            top = p[k - 1, a] + x2 * Lk
            u[k - 1, a] = x0 * cs + x1 * sn
            c[k - 1, a] = top + x0 * cl0 + x1 * cl1 + x2 * cl2
            dc[k - 1, a] = x0 * dl0 + x1 * dl1 + x2 * dl2
            p[k, a] = top + x0 * t0 + x1 * t1 + x2 * t2
            R[k, a, 0] = x0 * a00 + x1 * a01 - x2 * a02
            R[k, a, 1] = x0 * a01 + x1 * a11 - x2 * a12
            R[k, a, 2] = x0 * a02 + x1 * a12 + x2 * cq
    for i in range(nb):
        for a in range(3):
            F[i, a] = 0.0
            A[i, a] = 0.0
            M[i, a] = moments[i, a]
            for e in range(3):
                S[i, a, e] = 0.0
    for q in range(P):
        i = bodies[q]
        half = L[i] / 2
        pw0 = p[i, 0] + R[i, 0, 0] * local[q, 0] + R[i, 0, 1] * local[q, 1] + R[i, 0, 2] * (local[q, 2] + half)
        pw1 = p[i, 1] + R[i, 1, 0] * local[q, 0] + R[i, 1, 1] * local[q, 1] + R[i, 1, 2] * (local[q, 2] + half)
        pw2 = p[i, 2] + R[i, 2, 0] * local[q, 0] + R[i, 2, 1] * local[q, 1] + R[i, 2, 2] * (local[q, 2] + half)
        f0, f1, f2 = forces[q, 0], forces[q, 1], forces[q, 2]
        x0, x1, x2 = _cross(pw0, pw1, pw2, f0, f1, f2)
        F[i, 0] += f0
        F[i, 1] += f1
        F[i, 2] += f2
        A[i, 0] += x0
        A[i, 1] += x1
        A[i, 2] += x2
        S[i, 0, 0] += pw0 * f0
        S[i, 0, 1] += pw0 * f1
        S[i, 0, 2] += pw0 * f2
        S[i, 1, 0] += pw1 * f0
        S[i, 1, 1] += pw1 * f1
        S[i, 1, 2] += pw1 * f2
        S[i, 2, 0] += pw2 * f0
        S[i, 2, 1] += pw2 * f1
        S[i, 2, 2] += pw2 * f2
    for i in range(nb - 2, 0, -1):
        for a in range(3):
            F[i, a] += F[i + 1, a]
            A[i, a] += A[i + 1, a]
            M[i, a] += M[i + 1, a]
            for e in range(3):
                S[i, a, e] += S[i + 1, a, e]
    for k in range(n):
        i = k + 1
        x0, x1, x2 = _cross(c[k, 0], c[k, 1], c[k, 2], F[i, 0], F[i, 1], F[i, 2])
        W[k, 0] = A[i, 0] - x0 + M[i, 0]
        W[k, 1] = A[i, 1] - x1 + M[i, 1]
        W[k, 2] = A[i, 2] - x2 + M[i, 2]
        # z_k and v_k (the docstring), over the loads above joint k (body index i = k + 1)
        tr = S[i, 0, 0] + S[i, 1, 1] + S[i, 2, 2]
        cF = c[k, 0] * F[i, 0] + c[k, 1] * F[i, 1] + c[k, 2] * F[i, 2]
        uc = u[k, 0] * c[k, 0] + u[k, 1] * c[k, 1] + u[k, 2] * c[k, 2]
        uF = u[k, 0] * F[i, 0] + u[k, 1] * F[i, 1] + u[k, 2] * F[i, 2]
        y0, y1, y2 = _cross(u[k, 0], u[k, 1], u[k, 2], W[k, 0], W[k, 1], W[k, 2])
        V[k, 0], V[k, 1], V[k, 2] = y0, y1, y2  # (scratch for u_k x W_k)
        for e in range(3):
            Z[k, e] = (S[i, 0, e] * u[k, 0] + S[i, 1, e] * u[k, 1] + S[i, 2, e] * u[k, 2] - uc * F[i, e]
                       - (tr - cF) * u[k, e] + V[k, e])
            V[k, e] = (S[i, e, 0] * u[k, 0] + S[i, e, 1] * u[k, 1] + S[i, e, 2] * u[k, 2] - c[k, e] * uF
                       - u[k, e] * (tr - cF))
    for k in range(n):
        Qk = u[k, 0] * W[k, 0] + u[k, 1] * W[k, 1] + u[k, 2] * W[k, 2]
        g = 0.0
        kt = 0.0
        for j in range(mt):
            if Xf[j, k] != 0.0:
                arg = psi[j, k] + phi[k] / 2
                g += T[j] * r[k] * math.sin(arg)
                kt += T[j] * r[k] / 2 * math.cos(arg)
        G[k] = g - lam * Qk
        for l in range(n):
            if l < k:
                d = u[l, 0] * Z[k, 0] + u[l, 1] * Z[k, 1] + u[l, 2] * Z[k, 2]
            else:
                d = u[k, 0] * V[l, 0] + u[k, 1] * V[l, 1] + u[k, 2] * V[l, 2]
                if l == k:
                    ik = k + 1
                    z0, z1, z2 = _cross(dc[k, 0], dc[k, 1], dc[k, 2], F[ik, 0], F[ik, 1], F[ik, 2])
                    d -= u[k, 0] * z0 + u[k, 1] * z1 + u[k, 2] * z2
            K[k, l] = -lam * d
        K[k, k] += kt


def _rows(T, phi0, psi, Xf, r, ct, st, L, bodies, local, forces, moments, tol, max_iter, ramp_steps, max_jump,
          min_step, phi, lam_out, step_out, stable_out, iters_out, state, res_out, pose):  # pragma: no cover
    """Per row: ``state`` 0 done (lam = 1), 1 branch ended (numpy finishes it), 2 not finite (numpy decides)."""
    B, mt = T.shape
    n = phi0.shape[1]
    G1 = np.empty(n)
    K1 = np.empty((n, n))
    sR, sp, su, sc_, sdc, sF, sA, sS, sM, sW, sZ, sV = _scratch(n)
    Ks = np.empty((n, n))
    A = np.empty((n, n))
    Lw = np.empty((n, n))
    rhs = np.empty(n)
    dx = np.empty(n)
    x1 = np.empty(n)
    for b in range(B):
        Tb = T[b]
        for k in range(n):
            phi[b, k] = phi0[b, k]
        lam = 0.0
        step = 1.0 / max(1, ramp_steps)
        stable = True
        total = 0
        last = 0.0
        state[b] = 0
        while lam < 1.0:
            target = min(1.0, lam + step)
            for k in range(n):
                x1[k] = phi[b, k]
            # Newton at this load (vnlkit._loaded._newton)
            conv = False
            st_ok = False
            it = 0
            bad = False
            for _ in range(max_iter + 1):
                _gk(Tb, x1, target, psi, Xf, r, ct, st, L, bodies, local, forces, moments, G1, K1, sR, sp, su, sc_,
                    sdc, sF, sA, sS, sM, sW, sZ, sV)
                res = 0.0
                for k in range(n):
                    a = abs(G1[k])
                    if not a <= res:  # NaN propagates
                        res = a
                if not math.isfinite(res):
                    bad = True
                    break
                size = 0.0
                for i in range(n):
                    for j in range(n):
                        Ks[i, j] = 0.5 * (K1[i, j] + K1[j, i])
                    size += abs(Ks[i, i])
                size /= n
                if res < tol:
                    conv = True
                    st_ok = _cholesky(Ks, Lw, 0.0)
                    break
                # (after max_iter steps the reference steps once more, unchecked: counted, the row not accepted)
                for i in range(n):
                    for j in range(n):
                        A[i, j] = Ks[i, j] - (1e-9 * size if i == j else 0.0)
                if _cholesky(A, Lw, 0.0):
                    mu = 0.0
                else:
                    lmin = np.linalg.eigvalsh(Ks)[0]
                    mu = 0.0 if lmin > 1e-9 * size else 1e-3 * size - lmin
                for i in range(n):
                    for j in range(n):
                        A[i, j] = K1[i, j] + (mu if i == j else 0.0)
                for k in range(n):
                    rhs[k] = G1[k]
                if not _solve_small(A, rhs, dx):
                    bad = True
                    break
                big = 0.0
                for k in range(n):
                    big = max(big, abs(dx[k]))
                f = min(1.0, 0.25 / max(big, 1e-300))
                for k in range(n):
                    x1[k] -= f * dx[k]
                it += 1
            total += it
            if bad:
                state[b] = 2
                break
            jump = 0.0
            for k in range(n):
                jump = max(jump, abs(x1[k] - phi[b, k]))
            keeps = st_ok or not stable or step <= min_step
            if conv and jump <= max_jump and keeps:
                last = res
                stable = st_ok
                for k in range(n):
                    phi[b, k] = x1[k]
                lam = target
                step = min(2.0 * step, 1.0)
            else:
                step /= 2.0
                if step < min_step:
                    state[b] = 1
                    break
        lam_out[b] = lam
        step_out[b] = step
        stable_out[b] = stable
        iters_out[b] = total
        if state[b] == 0:
            res_out[b] = last  # max|G| where the last Newton (at the full load) stopped: at phi, scale 1
            _tip(phi[b], ct, st, r, L, pose[b])
        else:
            res_out[b] = np.nan


_JIT = {}


def _compiled(name="rows"):
    if name not in _JIT:
        import numba

        g = dict(globals())
        _kernels._compiled("_closed_form_rows")  # compiles _joint and _cross into vnlkit._kernels' globals
        g["_cross"] = _kernels._cross
        g["_gk"] = numba.njit(inline="never")(types.FunctionType(_gk.__code__, g, "_gk"))
        g["_scratch"] = numba.njit(inline="always")(_scratch)
        g["_joint"] = _kernels._joint  # compiled (inlined) by vnlkit._kernels._compiled above
        g.update(_kernels_common.compiled())  # _tip, _solve_small, _cholesky
        for key, fn in (("rows", _rows), ("terms", _terms_rows)):
            _JIT[key] = numba.njit(cache=True, nogil=True)(types.FunctionType(fn.__code__, g, fn.__name__))
    return _JIT[name]


def _scratch(n):  # pragma: no cover - compiled
    """The scratch arrays of :func:`_gk` for n joints."""
    nb = n + 1
    return (np.empty((nb, 3, 3)), np.empty((nb, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
            np.empty((nb, 3)), np.empty((nb, 3)), np.empty((nb, 3, 3)), np.empty((nb, 3)), np.empty((n, 3)),
            np.empty((n, 3)), np.empty((n, 3)))


def _terms_rows(T, phi, scale, psi, Xf, r, ct, st, L, bodies, local, forces, moments, G, K):  # pragma: no cover
    """:func:`_gk` for every row."""
    B, n = phi.shape
    sR, sp, su, sc_, sdc, sF, sA, sS, sM, sW, sZ, sV = _scratch(n)
    for b in range(B):
        _gk(T[b], phi[b], scale[b], psi, Xf, r, ct, st, L, bodies, local, forces, moments, G[b], K[b], sR, sp, su,
            sc_, sdc, sF, sA, sS, sM, sW, sZ, sV)


def loaded_terms(manipulator, T, phi, point_loads, scale):
    """``(G (B, n), K (B, n, n))`` for ``T (B, m)``, ``phi (B, n)``, ``scale (B,)`` (C-contiguous float64): the
    residual and Jacobian of :func:`vnlkit._loads._residual`, compiled."""
    psi, Xf, r, ct, st, L = _kernels.loaded_constants(manipulator)
    bodies, local, forces, moments = point_loads
    B, n = phi.shape
    G = np.empty((B, n))
    K = np.empty((B, n, n))
    _compiled("terms")(T, phi, np.ascontiguousarray(scale, dtype=float), psi, Xf, r, ct, st, L, bodies, local,
                       forces, moments, G, K)
    return G, K


def continuation(manipulator, T, phi0, point_loads, *, tol, max_iter, ramp_steps, max_jump, min_step):
    """The load continuation of every row of ``T`` ``(B, m)`` from ``phi0`` ``(B, n)`` (finite, C-contiguous).

    Returns ``phi (B, n)``, ``lam (B,)`` (the load fraction reached), ``step (B,)``, ``stable (B,)`` bool,
    ``iterations (B,)``, ``state (B,)`` (0 done, 1 branch ended: snap-through, 2 not finite) and the residual
    ``max |G|`` at the full load ``(B,)`` and ``world_T_tip`` ``(B, 4, 4)`` (NaN unless done).  Rows with ``state != 0`` are in the state the
    numpy loop of :func:`vnlkit._loaded.solve_loaded` would hold at that point.
    """
    psi, Xf, r, ct, st, L = _kernels.loaded_constants(manipulator)
    bodies, local, forces, moments = point_loads
    T = np.ascontiguousarray(T, dtype=float)
    phi0 = np.ascontiguousarray(phi0, dtype=float)
    B, n = phi0.shape
    phi = np.empty((B, n))
    lam = np.empty(B)
    step = np.empty(B)
    stable = np.empty(B, dtype=np.bool_)
    iters = np.empty(B, dtype=np.int64)
    state = np.empty(B, dtype=np.int8)
    res = np.empty(B)
    pose = np.full((B, 4, 4), np.nan)
    kernel = _compiled()
    args = (psi, Xf, r, ct, st, L, bodies, local, forces, moments, float(tol), int(max_iter), int(ramp_steps),
            float(max_jump), float(min_step))
    threads = B // _MIN_ROWS_PER_THREAD and min(_kernels.num_threads(), B // _MIN_ROWS_PER_THREAD)
    if threads <= 1:
        kernel(T, phi0, *args, phi, lam, step, stable, iters, state, res, pose)
    else:  # nogil: contiguous row ranges on threads
        from concurrent.futures import ThreadPoolExecutor

        edges = np.linspace(0, B, threads + 1).astype(int)
        with ThreadPoolExecutor(threads) as pool:
            parts = [pool.submit(kernel, T[a:b], phi0[a:b], *args, phi[a:b], lam[a:b], step[a:b], stable[a:b],
                                 iters[a:b], state[a:b], res[a:b], pose[a:b]) for a, b in zip(edges[:-1], edges[1:])]
            for p in parts:
                p.result()
    return phi, lam, step, stable, iters, state, res, pose
