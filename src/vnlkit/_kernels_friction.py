"""Compiled kernels (numba) for tendon friction and displacement actuation on equal-circle joints, no loads.

The numpy code paths (:mod:`vnlkit._friction`, :mod:`vnlkit._actuation`) are the reference; these give the
same numbers to 1e-12 rad (tests/test_friction.py, tests/test_actuation.py).

* :func:`branch_batch` -- a sliding branch (``vnlkit.solve(m, T, friction=mu, sliding=s)``).  Without loads
  the span tensions at joint k, ``t_jk = T_j exp(-s_j mu_j beta_jk)`` with
  ``beta_jk = sum_{i<k} |phi_i| + |phi_k|/2``, depend only on joints ``1..k``, so the balance
  ``sum_j t_jk g'_jk(phi_k) = 0`` is solved joint by joint from the base: a 1-D root per joint (its side from
  the sign of the balance at ``phi_k = 0``, bracketed Newton), then the tip pose.
* :func:`displacement_batch` -- elastic tendons under displacements (``vnlkit.solve_displacements``): Newton
  with the analytic Hessian and an Armijo search on the convex elastic potential, from straight.
* :func:`path_step` -- one step of ``vnlkit.solve_path``: Newton on the joints' balance with every capstan's
  log ratio from its return mapping (rigid or elastic tendons).

Equal circles: with ``y`` the hole's lateral offset and ``h = sqrt(r^2 - y^2)``, the span is
``g = 2 (h (1 - cos(phi/2)) + y sin(phi/2)) + g(0)``, ``g' = y cos(phi/2) + h sin(phi/2)`` and
``g'' = (h cos(phi/2) - y sin(phi/2)) / 2`` (docs/model.md, section 2).
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernels, _kernels_common

AVAILABLE = _kernels.AVAILABLE

__all__ = ["AVAILABLE", "supported", "branch_batch", "displacement_batch", "path_step"]


def supported(m) -> bool:
    """The kernels handle this manipulator (numba installed, every joint two equal circles)."""
    return AVAILABLE and bool(m.equal_circles)


def _constants(m):
    """``Y, H (m, n)`` offsets and ``sqrt(r^2 - y^2)`` (0 off the tendon), ``X (m, n)`` crossing as float,
    ``ct, st, r (n,)``, ``L (n + 1,)``: cached on the manipulator."""
    cache = m.__dict__.setdefault("_kernel_cache", {})
    if "friction" not in cache:
        X = m.crossing.astype(np.float64)
        Y = np.ascontiguousarray(m.crossing_offsets, dtype=np.float64) * X
        H = np.ascontiguousarray(m.crossing_heights, dtype=np.float64) * X
        th = m.joint_orientations
        cache["friction"] = (np.ascontiguousarray(Y), np.ascontiguousarray(H), np.ascontiguousarray(X),
                             np.ascontiguousarray(np.cos(th)), np.ascontiguousarray(np.sin(th)),
                             np.ascontiguousarray(m.curve_radii, dtype=np.float64),
                             np.ascontiguousarray(m.disk_lengths, dtype=np.float64))
    return cache["friction"]


# ------------------------------------------------------------------------------------------- helpers
# ------------------------------------------------------------------------------------ sliding branch
def _branch_rows(T, ms_in, mu, mode, K3, jt, L, out):  # pragma: no cover - compiled
    """Rows of a sliding branch without loads.  ``mode`` 0: ``ms = ms_in`` (``s mu``) given per row; 1: each
    tendon's direction from the sign of its frictionless length change (``s = +1`` where it does not grow).
    ``K3 = (Y, H, X)``, ``jt = (cos theta, sin theta, r)``; ``out`` row: status, phi (n), pose (16), span
    tensions (m n), Jacobian (n n), sliding (m)."""
    B, mt = T.shape
    Y, H, X = K3[0], K3[1], K3[2]
    ct, st, r = jt[0], jt[1], jt[2]
    n = Y.shape[1]
    w = np.empty(mt)
    ms = np.empty(mt)
    o_phi, o_pose, o_t, o_J, o_s = 1, 1 + n, 17 + n, 17 + n + mt * n, 17 + n + mt * n + n * n
    for b in range(B):
        code = 0
        for j in range(mt):
            tj = T[b, j]
            if not (abs(tj) < math.inf):  # NaN or infinite
                code = 1
                break
            if tj < 0.0 and (code == 0 or code == 7):
                code = 2
            if code == 0 and ((0.0 < tj < 1e-12) or tj > 1e12):
                code = 7  # Status.TENSION_OUT_OF_RANGE (as _tensions.check_tensions)
        if code == 0:
            for k in range(n):
                tot = 0.0
                for j in range(mt):
                    if X[j, k] != 0.0:
                        tot += T[b, j]
                if not (tot > 0.0):
                    code = 3  # Status.SLACK_JOINT
                    break
        out[b, 0] = code
        if code != 0:
            for q in range(1, out.shape[1]):
                out[b, q] = math.nan
            continue
        phi = out[b, o_phi:o_phi + n]
        pose = out[b, o_pose:o_pose + 16].reshape((4, 4))
        t = out[b, o_t:o_t + mt * n].reshape((mt, n))
        J = out[b, o_J:o_J + n * n].reshape((n, n))
        s_out = out[b, o_s:o_s + mt]
        if mode == 1:
            for j in range(mt):
                w[j] = 0.0  # the frictionless length change of every tendon
            for k in range(n):
                num = 0.0
                den = 0.0
                for j in range(mt):
                    num += T[b, j] * Y[j, k]
                    den += T[b, j] * H[j, k]
                q = math.atan(-num / den)  # phi/2
                cq, sq = math.cos(q), math.sin(q)
                for j in range(mt):
                    if X[j, k] != 0.0:
                        w[j] += 2.0 * (H[j, k] * (1.0 - cq) + Y[j, k] * sq)
            for j in range(mt):
                s = 1.0 if w[j] <= 0.0 else -1.0
                s_out[j] = s
                ms[j] = s * mu[j]
        else:
            for j in range(mt):
                ms[j] = ms_in[b, j]
                s_out[j] = 1.0 if ms[j] >= 0.0 else -1.0
        prefix = 0.0  # sum_{i<k} |phi_i|
        for k in range(n):
            f0 = 0.0
            num = 0.0
            den = 0.0
            for j in range(mt):
                if X[j, k] != 0.0:
                    w[j] = T[b, j] * math.exp(-ms[j] * prefix)
                    f0 += w[j] * Y[j, k]
                    den += w[j] * H[j, k]
                else:
                    w[j] = 0.0
            x = 0.0
            if f0 != 0.0:
                side = -1.0 if f0 > 0.0 else 1.0
                lo, hi = 0.0, side * math.pi  # f(lo) has the sign of f0, f(hi) the other
                x = 2.0 * math.atan(-f0 / den)  # the frictionless root with these weights: on the same side
                close = False
                for it in range(100):
                    f = 0.0
                    d = 0.0
                    ch, sh = math.cos(0.5 * x), math.sin(0.5 * x)
                    for j in range(mt):
                        if w[j] != 0.0:
                            e = w[j] * math.exp(-0.5 * ms[j] * side * x)
                            g1 = Y[j, k] * ch + H[j, k] * sh
                            f += e * g1
                            d += e * (0.5 * (H[j, k] * ch - Y[j, k] * sh) - 0.5 * ms[j] * side * g1)
                    if f == 0.0:
                        break
                    if (f > 0.0) == (f0 > 0.0):
                        lo = x
                    else:
                        hi = x
                    xn = x - f / d if d != 0.0 else 0.5 * (lo + hi)
                    if not ((xn - lo) * (xn - hi) <= 0.0):  # outside the bracket: bisect
                        xn = 0.5 * (lo + hi)
                    step = abs(xn - x)
                    x = xn
                    if close or lo == hi or step == 0.0:  # one Newton step after a tiny one: at round-off
                        break
                    close = step <= 1e-12 * abs(x)
            phi[k] = x
            beta = prefix + 0.5 * abs(x)
            ch, sh = math.cos(0.5 * x), math.sin(0.5 * x)
            sg = 0.0 if x == 0.0 else (1.0 if x > 0.0 else -1.0)
            diag = 0.0
            for l in range(n):
                J[k, l] = 0.0
            for j in range(mt):
                if X[j, k] != 0.0:
                    tj = T[b, j] * math.exp(-ms[j] * beta)
                    t[j, k] = tj
                    g1 = Y[j, k] * ch + H[j, k] * sh
                    c = -ms[j] * tj * g1
                    diag += tj * 0.5 * (H[j, k] * ch - Y[j, k] * sh) + 0.5 * sg * c
                    for l in range(k):  # d beta_jk / d phi_l = sign(phi_l)
                        pl = phi[l]
                        if pl > 0.0:
                            J[k, l] += c
                        elif pl < 0.0:
                            J[k, l] -= c
                else:
                    t[j, k] = 0.0
            J[k, k] = diag
            prefix += abs(x)
        _tip(phi, ct, st, r, L, pose)


def branch_batch(m, T2, mu, ms=None):
    """``(phi (B, n), pose (B, 4, 4), span tensions (B, m, n), Jacobian (B, n, n), sliding (B, m), status (B,))``.

    ``T2 (B, m)`` tensions (checked in the kernel: flagged rows are NaN), ``mu (m,)``; ``ms (B, m)`` = sliding x
    mu, or None for the directions of monotone loading.
    """
    K3, jt, L = _packed(m)
    c_ = _kernels.c_array
    T2 = c_(T2)
    B, mt = T2.shape
    n = m.n_joints
    out = np.empty((B, 17 + n + mt * n + n * n + mt))
    mode = 1 if ms is None else 0
    ms_in = np.zeros((1, mt)) if ms is None else c_(ms)
    fn = _JIT.get("_branch_rows") or _compiled("_branch_rows")
    fn(T2, ms_in, c_(mu), mode, K3, jt, L, out)
    a = 1 + n
    phi = out[:, 1:a]  # (views of one buffer)
    pose = out[:, a:a + 16].reshape(B, 4, 4)
    t = out[:, a + 16:a + 16 + mt * n].reshape(B, mt, n)
    J = out[:, a + 16 + mt * n:a + 16 + mt * n + n * n].reshape(B, n, n)
    s = out[:, a + 16 + mt * n + n * n:]
    return phi, pose, t, J, s, out[:, 0].astype(np.int8)


def _packed(m):
    cache = m.__dict__.setdefault("_kernel_cache", {})
    if "friction_packed" not in cache:
        Y, H, X, ct, st, r, L = _constants(m)
        cache["friction_packed"] = (np.ascontiguousarray(np.stack([Y, H, X])), np.ascontiguousarray(
            np.stack([ct, st, r])), L)
    return cache["friction_packed"]


# ------------------------------------------------------------------------------- displacement actuation
def _elastic_eval(x, c, k, Y, H, X, g1, e, taut):  # pragma: no cover - compiled
    """Spans' ``g'`` into ``g1 (m, n)``, stretches ``e (m,)`` and ``taut``; returns the potential ``U``."""
    mt, n = Y.shape
    for j in range(mt):
        e[j] = c[j]
    for kk in range(n):
        ch, sh = math.cos(0.5 * x[kk]), math.sin(0.5 * x[kk])
        one = 1.0 - ch
        for j in range(mt):
            if X[j, kk] != 0.0:
                e[j] += 2.0 * (H[j, kk] * one + Y[j, kk] * sh)
                g1[j, kk] = Y[j, kk] * ch + H[j, kk] * sh
            else:
                g1[j, kk] = 0.0
    U = 0.0
    for j in range(mt):
        taut[j] = e[j] > 0.0
        if taut[j]:
            U += 0.5 * k[j] * e[j] * e[j]
    return U


def _elastic_grad(x, c, k, Y, H, X, g1, e, taut, G, Hm, hessian, g0s):  # pragma: no cover - compiled
    """Gradient ``G (n,)`` (and Hessian ``Hm (n, n)``) of the elastic potential; returns ``(U, round-off floor)``."""
    mt, n = Y.shape
    U = _elastic_eval(x, c, k, Y, H, X, g1, e, taut)
    eps8 = 8.0 * 2.220446049250313e-16
    floor = 0.0
    for kk in range(n):
        G[kk] = 0.0
    for j in range(mt):
        if taut[j]:
            Tj = k[j] * e[j]
            gs = 0.0
            for kk in range(n):
                G[kk] += Tj * g1[j, kk]
                gs += abs(g1[j, kk])
            # |c| + sum (g + g0) bounds the terms of the stretch (as _actuation._Model.evaluate); g0s[j] =
            # sum_k g_jk(0)
            ulp = eps8 * (k[j] * (abs(c[j]) + abs(e[j] - c[j]) + 2.0 * g0s[j]) + Tj)
            floor += ulp * gs
    if hessian:
        for a in range(n):
            for q in range(n):
                Hm[a, q] = 0.0
        for j in range(mt):
            if taut[j]:
                kj = k[j]
                for a in range(n):
                    if X[j, a] != 0.0:
                        ga = kj * g1[j, a]
                        for q in range(n):
                            Hm[a, q] += ga * g1[j, q]
        for a in range(n):
            ch, sh = math.cos(0.5 * x[a]), math.sin(0.5 * x[a])
            s = 0.0
            for j in range(mt):
                if taut[j] and X[j, a] != 0.0:
                    s += k[j] * e[j] * 0.5 * (H[j, a] * ch - Y[j, a] * sh)
            Hm[a, a] += s
    return U, floor


def _displacement_rows(C, k, tol, max_iter, K3, jt, L, out):  # pragma: no cover - compiled
    """Rows of ``c = T0/k + delta``: the minimum of the (convex, load-free) elastic potential from straight.
    ``out`` row: status, iterations, residual, phi (n), pose (16), T (m); status 1 on entry skips the row."""
    B, mt = C.shape
    Y, H, X = K3[0], K3[1], K3[2]
    ct, st, r = jt[0], jt[1], jt[2]
    n = Y.shape[1]
    g0s = np.zeros(mt)  # every tendon's spans when straight, 2 (r - h)
    for j in range(mt):
        for kk in range(n):
            if X[j, kk] != 0.0:
                g0s[j] += 2.0 * (r[kk] - H[j, kk])
    g1 = np.empty((mt, n))
    e = np.empty(mt)
    taut = np.empty(mt, dtype=np.bool_)
    G = np.empty(n)
    Hm = np.empty((n, n))
    Hn = np.empty((n, n))
    A = np.empty((n, n))
    Lw = np.empty((n, n))
    rhs = np.empty(n)
    dx = np.empty(n)
    x = np.empty(n)
    xt = np.empty(n)
    Gt = np.empty(n)
    for b in range(B):
        c = C[b]
        status = out[b, 0:1]
        phi = out[b, 3:3 + n]
        pose = out[b, 3 + n:19 + n].reshape((4, 4))
        T = out[b, 19 + n:19 + n + mt]
        if status[0] != 0:
            for q in range(1, out.shape[1]):
                out[b, q] = math.nan
            out[b, 1] = 0.0
            continue
        for kk in range(n):
            x[kk] = 0.0
        conv = False
        it = 0
        res = math.inf
        fresh = False  # G, Hm, U, floor are x's already (the accepted full step's evaluation)
        while True:
            if not fresh:
                U, floor = _elastic_grad(x, c, k, Y, H, X, g1, e, taut, G, Hm, True, g0s)
            fresh = False
            res = 0.0
            for kk in range(n):
                res = max(res, abs(G[kk]))
            if res < max(tol, floor):
                conv = True
                break
            if it >= max_iter:
                break
            size = 0.0
            for kk in range(n):
                size += abs(Hm[kk, kk])
            size = max(size / n, 1e-300)
            shift = 0.0
            ok = False
            for _ in range(40):  # Newton, shifted until the matrix is positive definite (flat, slack directions)
                for a in range(n):
                    rhs[a] = -G[a]
                    for q in range(n):
                        A[a, q] = Hm[a, q]
                    A[a, a] += shift
                if _cholesky_solve(A, rhs, dx, Lw, 1e-9 * size if shift == 0.0 else 0.0):
                    ok = True
                    break
                shift = 1e-3 * size if shift == 0.0 else 10.0 * shift
            if not ok:
                break
            big = 0.0
            for kk in range(n):
                big = max(big, abs(dx[kk]))
            scl = min(1.0, 0.25 / max(big, 1e-300))
            slope = 0.0
            for kk in range(n):
                dx[kk] *= scl
                slope += G[kk] * dx[kk]
            lam = 1.0
            for q in range(30):  # Armijo on U (or, for the full step, the residual halved: U's round-off)
                for kk in range(n):
                    xt[kk] = x[kk] + lam * dx[kk]
                if q == 0:
                    Ut, ft = _elastic_grad(xt, c, k, Y, H, X, g1, e, taut, Gt, Hn, True, g0s)
                    rt = 0.0
                    for kk in range(n):
                        rt = max(rt, abs(Gt[kk]))
                    if rt <= 0.5 * res or Ut <= U + 1e-4 * slope + 1e-13 * abs(U) + 1e-300:
                        fresh = True
                        break
                else:
                    Ut = _elastic_eval(xt, c, k, Y, H, X, g1, e, taut)
                    if Ut <= U + 1e-4 * lam * slope + 1e-13 * abs(U) + 1e-300:
                        break
                lam *= 0.5
            for kk in range(n):
                x[kk] += lam * dx[kk]
            if fresh:
                U, floor = Ut, ft
                for a in range(n):
                    G[a] = Gt[a]
                    for q in range(n):
                        Hm[a, q] = Hn[a, q]
            it += 1
        if conv:  # one more Newton step where the Hessian is definite: from tol to the round-off floor
            for a in range(n):
                rhs[a] = -G[a]
                for q in range(n):
                    A[a, q] = Hm[a, q]
            r0 = 0.0
            for kk in range(n):
                r0 = max(r0, abs(G[kk]))
            if _cholesky_solve(A, rhs, dx, Lw, 0.0):
                for kk in range(n):
                    xt[kk] = x[kk] + dx[kk]
                _elastic_grad(xt, c, k, Y, H, X, g1, e, taut, Gt, Hm, False, g0s)
                r1 = 0.0
                for kk in range(n):
                    r1 = max(r1, abs(Gt[kk]))
                if r1 < r0:
                    for kk in range(n):
                        x[kk] = xt[kk]
                        G[kk] = Gt[kk]  # (e and taut are xt's: the last evaluation)
                else:
                    _elastic_grad(x, c, k, Y, H, X, g1, e, taut, G, Hm, False, g0s)
            else:
                _elastic_grad(x, c, k, Y, H, X, g1, e, taut, G, Hm, False, g0s)
        else:
            _elastic_grad(x, c, k, Y, H, X, g1, e, taut, G, Hm, False, g0s)
        res = 0.0
        for kk in range(n):
            res = max(res, abs(G[kk]))
        out[b, 2] = res
        out[b, 1] = it
        for j in range(mt):
            T[j] = k[j] * e[j] if taut[j] else 0.0
        slack_joint = -1
        for kk in range(n):
            any_taut = False
            for j in range(mt):
                if X[j, kk] != 0.0 and taut[j]:
                    any_taut = True
            if not any_taut:
                slack_joint = kk
                break
        if not conv:
            status[0] = 6  # Status.NOT_CONVERGED
        elif slack_joint >= 0:
            status[0] = 3  # Status.SLACK_JOINT
        for kk in range(n):
            phi[kk] = x[kk] if (conv and (slack_joint < 0 or kk < slack_joint)) else math.nan
        if status[0] == 0:
            _tip(x, ct, st, r, L, pose)
        else:
            for q in range(4):
                for e2 in range(4):
                    pose[q, e2] = math.nan


def displacement_batch(m, c2, k, tol=1e-13, max_iter=100):
    """``(phi (B, n), pose (B, 4, 4), T (B, m), status (B,), iterations (B,), residual (B,))`` for rows of
    ``c = T0/k + delta`` (``(B, m)``; non-finite rows skipped, status 1)."""
    K3, jt, L = _packed(m)
    c2 = _kernels.c_array(c2)
    B, mt = c2.shape
    n = m.n_joints
    out = np.empty((B, 19 + n + mt))
    out[:, 0] = ~np.isfinite(c2).all(axis=-1)
    fn = _JIT.get("_displacement_rows") or _compiled("_displacement_rows")
    fn(c2, _kernels.c_array(k), float(tol), int(max_iter), K3, jt, L, out)
    return (out[:, 3:3 + n], out[:, 3 + n:19 + n].reshape(B, 4, 4), out[:, 19 + n:], out[:, 0].astype(np.int8),
            out[:, 1].astype(np.int64), out[:, 2])


# ------------------------------------------------------------------------------------------ path step
def _path_terms(x, Tin, elastic, kel, cel, mu, eta, ell_p, D_p, Y, H, X, tcur, ell, state, D, Tact,
                G):  # pragma: no cover - compiled
    """The balance of one path step at angles ``x`` (docs/model.md, section 8): return mapping of every capstan,
    span tensions ``tcur`` and ``G``, at the angles the step's solve found (its Jacobian is :func:`_mcp_eval`'s).
    Elastic tendons (``elastic``): the actuator tension ``max(0, k (c + dl(phi)))``; else ``Tin``."""
    mt, n = Y.shape
    eta_inv = 1.0 / eta
    for j in range(mt):
        # spans, lengths beyond every disk, actuator tension
        ext = cel[j] if elastic else 0.0
        for kk in range(n):
            D[j, kk] = 0.0
        acc = 0.0
        for kk in range(n - 1, -1, -1):
            if X[j, kk] != 0.0:
                ch, sh = math.cos(0.5 * x[kk]), math.sin(0.5 * x[kk])
                g0 = 2.0 * (math.sqrt(H[j, kk] ** 2 + Y[j, kk] ** 2) - H[j, kk])
                dg = 2.0 * (H[j, kk] * (1.0 - ch) + Y[j, kk] * sh)
                acc += g0 + dg
                ext += dg
            D[j, kk] = acc
        Tj = (kel[j] * ext if ext > 0.0 else 0.0) if elastic else Tin[j]
        Tact[j] = Tj
        logt = 0.0
        for kk in range(n):
            if X[j, kk] == 0.0:
                ell[j, kk] = 0.0
                state[j, kk] = 0
                tcur[j, kk] = 0.0
                continue
            b = 0.5 * abs(x[kk]) + (0.5 * abs(x[kk - 1]) if kk > 0 else 0.0)
            lo, hi = -mu[j] * b, mu[j] * b
            u = ell_p[j, kk] + (D[j, kk] - D_p[j, kk]) * eta_inv
            li = min(max(u, lo), hi)
            ell[j, kk] = li
            st = 1 if u < lo - 1e-9 else (-1 if u > hi + 1e-9 else 0)
            state[j, kk] = st
            logt += li
            tcur[j, kk] = Tj * math.exp(logt)
    for kk in range(n):
        ch, sh = math.cos(0.5 * x[kk]), math.sin(0.5 * x[kk])
        s = 0.0
        for j in range(mt):
            if X[j, kk] != 0.0:
                s += tcur[j, kk] * (Y[j, kk] * ch + H[j, kk] * sh)
        G[kk] = s


def _mcp_eval(x, ellz, Tin, elastic, kel, cel, mu, eta, cc, scale, ell_p, D_p, Y, H, X, R, t, ratio, g1, D, Ta,
              inner, dll, jac, Jpp, Jlp, strict):  # pragma: no cover - compiled
    """The step as a mixed complementarity problem in ``(phi, l)`` (``_friction._PathStep.system``): the scaled
    balance ``R[:n]`` and the capstan rows ``R[n:]`` (``(j, i)`` at ``n + j n + i``); with ``jac`` the blocks of
    its generalised Jacobian: ``Jpp (n, n)`` (d balance / d phi), ``dll (m, n)`` (the capstan rows' diagonal
    d/dl) and ``Jlp (m, n, n)`` (d capstan / d phi); d balance_k / d l_ji = ``t_jk g'_jk / scale`` (i <= k)."""
    mt, n = Y.shape
    res = 0.0
    for j in range(mt):
        acc = 0.0
        ext = cel[j] if elastic else 0.0
        for kk in range(n - 1, -1, -1):
            g1[j, kk] = 0.0
            if X[j, kk] != 0.0:
                ch, sh = math.cos(0.5 * x[kk]), math.sin(0.5 * x[kk])
                g0 = 2.0 * (math.sqrt(H[j, kk] ** 2 + Y[j, kk] ** 2) - H[j, kk])
                dg = 2.0 * (H[j, kk] * (1.0 - ch) + Y[j, kk] * sh)
                acc += g0 + dg
                ext += dg
                g1[j, kk] = Y[j, kk] * ch + H[j, kk] * sh
            D[j, kk] = acc
        if elastic:
            Ta[j] = kel[j] * ext if ext > 0.0 else 0.0
        else:
            Ta[j] = Tin[j]
        logt = 0.0
        for kk in range(n):
            if X[j, kk] == 0.0:
                R[n + j * n + kk] = ellz[j, kk]
                t[j, kk] = 0.0
                ratio[j, kk] = 0.0
                inner[j, kk] = False
                dll[j, kk] = 1.0
                if jac:
                    for l in range(n):
                        Jlp[j, kk, l] = 0.0
                continue
            li = ellz[j, kk]
            logt += li
            ratio[j, kk] = math.exp(logt)
            t[j, kk] = Ta[j] * ratio[j, kk]
            b = 0.5 * abs(x[kk]) + (0.5 * abs(x[kk - 1]) if kk > 0 else 0.0)
            lo, hi = -mu[j] * b, mu[j] * b
            F = eta * (li - ell_p[j, kk]) - (D[j, kk] - D_p[j, kk])
            trial = li - cc * F
            # (a tie -- a ratio exactly at its bound with no slide yet, the start of every step after a sliding
            # one -- is at the bound as in the numpy reference; ``strict``: stuck, the retry where the motion
            # reverses and the hole sticks first)
            at_lo = trial < lo if strict else trial <= lo
            at_hi = ((trial > hi) if strict else (trial >= hi)) and not at_lo
            inn = not at_lo and not at_hi
            inner[j, kk] = inn
            if inn:
                r = cc * F
                dll[j, kk] = cc * eta
            elif at_lo:
                r = li - lo
                dll[j, kk] = 1.0
            else:
                r = li - hi
                dll[j, kk] = 1.0
            R[n + j * n + kk] = r
            if jac:
                for l in range(n):
                    Jlp[j, kk, l] = 0.0
                if inn:  # -c dD_ji/dphi_l = -c g'_jl, l >= i
                    for l in range(kk, n):
                        Jlp[j, kk, l] = -cc * g1[j, l]
                else:  # R = l + mu b (at lo) or l - mu b (at hi): +- mu db/dphi (joints i-1 and i)
                    sg = mu[j] if at_lo else -mu[j]
                    dt = 0.0 if x[kk] == 0.0 else (0.5 if x[kk] > 0.0 else -0.5)
                    Jlp[j, kk, kk] += sg * dt
                    if kk > 0:
                        db = 0.0 if x[kk - 1] == 0.0 else (0.5 if x[kk - 1] > 0.0 else -0.5)
                        Jlp[j, kk, kk - 1] += sg * db
    for kk in range(n):
        s = 0.0
        for j in range(mt):
            s += t[j, kk] * g1[j, kk]
        R[kk] = s / scale
    for q in range(R.shape[0]):
        res = max(res, abs(R[q]))
    if jac:
        for kk in range(n):
            for l in range(n):
                Jpp[kk, l] = 0.0
            ch, sh = math.cos(0.5 * x[kk]), math.sin(0.5 * x[kk])
            for j in range(mt):
                if X[j, kk] != 0.0:
                    Jpp[kk, kk] += t[j, kk] * 0.5 * (H[j, kk] * ch - Y[j, kk] * sh) / scale
                    if elastic and Ta[j] > 0.0:
                        f = ratio[j, kk] * g1[j, kk] * kel[j] / scale
                        for l in range(n):
                            Jpp[kk, l] += f * g1[j, l]
    return res


def _path_newton(x, ellz, Tin, elastic, kel, cel, mu, eta, cc, scale, ell_p, D_p, tol, max_iter, Y, H, X,
                 strict):  # pragma: no cover - compiled
    """Semismooth Newton on the step's complementarity system (the rules of ``_friction._newton`` on
    ``z = (phi, l)``, the capstan unknowns eliminated from each Newton system: their rows are diagonal in
    ``l``).  ``x`` and ``ellz`` are updated in place.  Returns ``(converged, iterations, residual)``."""
    mt, n = Y.shape
    nz = n + mt * n
    R = np.empty(nz)
    Rn = np.empty(nz)
    t = np.empty((mt, n))
    ratio = np.empty((mt, n))
    g1 = np.empty((mt, n))
    D = np.empty((mt, n))
    Ta = np.empty(mt)
    inner = np.empty((mt, n), dtype=np.bool_)
    dll = np.empty((mt, n))
    Jpp = np.empty((n, n))
    Jlp = np.empty((mt, n, n))
    S = np.empty((n, n))
    rhs = np.empty(n)
    dx = np.empty(n)
    dl = np.empty((mt, n))
    xt = np.empty(n)
    lt = np.empty((mt, n))
    best_x = x.copy()
    best_l = ellz.copy()
    res = _mcp_eval(x, ellz, Tin, elastic, kel, cel, mu, eta, cc, scale, ell_p, D_p, Y, H, X, R, t, ratio, g1, D,
                    Ta, inner, dll, True, Jpp, Jlp, strict)
    best_res = res
    stuck = False
    it = 0
    while it < max_iter and res > tol and res < math.inf:
        # Schur complement: (Jpp - Jpl dll^-1 Jlp) dphi = -R_phi + Jpl dll^-1 R_l, with Jpl[k, (j, i)] =
        # t_jk g'_jk / scale for i <= k
        for kk in range(n):
            rhs[kk] = -R[kk]
            for l in range(n):
                S[kk, l] = Jpp[kk, l]
        for j in range(mt):
            for kk in range(n):
                if X[j, kk] == 0.0:
                    break
                a = t[j, kk] * g1[j, kk] / scale
                if a == 0.0:
                    continue
                for i in range(kk + 1):
                    w = a / dll[j, i]
                    rhs[kk] += w * R[n + j * n + i]
                    for l in range(n):
                        S[kk, l] -= w * Jlp[j, i, l]
        if not _solve_small(S, rhs, dx):
            stuck = True
            break
        big = 0.0
        for kk in range(n):
            big = max(big, abs(dx[kk]))
        for j in range(mt):
            for i in range(n):
                v = R[n + j * n + i]
                for l in range(n):
                    v += Jlp[j, i, l] * dx[l]
                dl[j, i] = -v / dll[j, i]
                big = max(big, abs(dl[j, i]))
        scl = min(1.0, 0.2 / max(big, 1e-300))
        lam = 1.0
        acc = False
        slack = 10.0 if it < max_iter // 2 else 1.0
        rn = math.inf
        for _ in range(12):
            for kk in range(n):
                xt[kk] = x[kk] + lam * scl * dx[kk]
            for j in range(mt):
                for i in range(n):
                    lt[j, i] = ellz[j, i] + lam * scl * dl[j, i]
            rn = _mcp_eval(xt, lt, Tin, elastic, kel, cel, mu, eta, cc, scale, ell_p, D_p, Y, H, X, Rn, t, ratio,
                           g1, D, Ta, inner, dll, False, Jpp, Jlp, strict)
            if rn < math.inf and (rn < res or (lam == 1.0 and rn < slack * res)):
                acc = True
                break
            lam /= 4.0
        it += 1
        if not acc:
            stuck = True
            break
        for kk in range(n):
            x[kk] = xt[kk]
        for j in range(mt):
            for i in range(n):
                ellz[j, i] = lt[j, i]
        res = _mcp_eval(x, ellz, Tin, elastic, kel, cel, mu, eta, cc, scale, ell_p, D_p, Y, H, X, R, t, ratio, g1,
                        D, Ta, inner, dll, True, Jpp, Jlp, strict)
        if res < best_res:
            best_res = res
            for kk in range(n):
                best_x[kk] = x[kk]
            for j in range(mt):
                for i in range(n):
                    best_l[j, i] = ellz[j, i]
    for kk in range(n):
        x[kk] = best_x[kk]
    conv = best_res <= tol or (best_res <= 1e3 * tol and (stuck or it >= max_iter))
    return conv, it, best_res


def _path_solve(x, Tin, elastic, kel, cel, mu, eta, cc, scale, ell_p, D_p, tol, max_iter, Y, H, X, tcur, ell,
                state, D, Tact):  # pragma: no cover - compiled
    """The step: the complementarity solve from ``(x, ell_p)``, then every capstan's return mapping at the
    angles found (as ``_friction.solve_path`` reports).  Returns ``(converged, iterations, max |G| N m)``."""
    mt, n = Y.shape
    x0 = x.copy()
    ellz = ell_p.copy()
    conv, it, r = _path_newton(x, ellz, Tin, elastic, kel, cel, mu, eta, cc, scale, ell_p, D_p, tol, max_iter,
                               Y, H, X, False)
    if not conv:  # again, ties stuck
        for kk in range(n):
            x[kk] = x0[kk]
        ellz[:, :] = ell_p
        conv, it2, r = _path_newton(x, ellz, Tin, elastic, kel, cel, mu, eta, cc, scale, ell_p, D_p, tol, max_iter,
                                    Y, H, X, True)
        it += it2
    G = np.empty(n)
    _path_terms(x, Tin, elastic, kel, cel, mu, eta, ell_p, D_p, Y, H, X, tcur, ell, state, D, Tact, G)
    res = 0.0
    for kk in range(n):
        res = max(res, abs(G[kk]))
    return conv, it, res


def path_step(m, x0, T, mu, eta, ell_p, D_p, tol, max_iter, k=None, c=None, scale=1.0):
    """One step: ``(phi, converged, iterations, residual (N m), span tensions (m, n), log ratios (m, n),
    states (m, n) int8, D (m, n), actuator tensions (m,))``.  ``T`` the actuator tensions (rigid tendons) or, with
    ``k`` and ``c`` (``T0/k + delta``), elastic tendons; ``tol`` on the scaled system (balance / ``scale``)."""
    Y, H, X, _, _, _, _ = _constants(m)
    mt, n = Y.shape
    x = np.array(x0, dtype=np.float64)
    tcur = np.empty((mt, n))
    ell = np.empty((mt, n))
    state = np.empty((mt, n), dtype=np.int8)
    D = np.empty((mt, n))
    Tact = np.empty(mt)
    elastic = k is not None
    c_ = _kernels.c_array  # one signature: a read-only argument would compile the kernel again
    Tin = np.zeros(mt) if T is None else c_(T)
    kel = np.zeros(mt) if k is None else c_(k)
    cel = np.zeros(mt) if c is None else c_(c)
    cc = 1.0 / float(np.max(m.tendon_offsets))
    conv, it, res = _compiled("_path_solve")(x, Tin, elastic, kel, cel, c_(mu), float(eta), cc, float(scale),
                                             c_(ell_p), c_(D_p), float(tol), int(max_iter), Y, H, X, tcur, ell,
                                             state, D, Tact)
    return x, bool(conv), int(it), float(res), tcur, ell, state, D, Tact


# ------------------------------------------------------------------------------------------- compile
_tip = _solve_small = _cholesky_solve = None  # from _kernels_common, compiled
_JIT = {}
_HELPERS = ("_elastic_eval", "_elastic_grad", "_path_terms", "_mcp_eval",
            "_path_newton")


def _compiled(name):
    """The numba-compiled kernel ``name`` (compiled, or loaded from numba's cache, on first use)."""
    if name not in _JIT:
        import numba

        g = globals()
        if not _JIT:
            j = _kernels._joint
            g["_joint"] = numba.njit(inline="always")(getattr(j, "py_func", j))
            g.update(_kernels_common.compiled())  # _tip, _solve_small, _cholesky_solve
            for h in _HELPERS:
                g[h] = numba.njit(cache=True)(g[h])
        _JIT[name] = numba.njit(cache=True, nogil=True)(g[name])
    return _JIT[name]


def _joint(ch, sh, sp, cp, c, s, r):  # pragma: no cover - replaced by the compiled _kernels._joint
    return _kernels._joint(ch, sh, sp, cp, c, s, r)
