"""Row helpers shared by the compiled kernels (numba): one row's tip pose, small dense solves.

``_kernels_friction`` (friction branches, displacement solves, path steps) and ``_kernels_loaded`` (the loaded
continuation) call these from their compiled loops; :func:`compiled` gives them compiled (``_joint`` from
``vnlkit._kernels`` inlined).
"""

from __future__ import annotations

import math

from . import _kernels

__all__ = ["compiled"]

_joint = None  # vnlkit._kernels._joint, compiled into the helpers' globals by compiled()
_HELPERS = ("_tip", "_solve_small", "_cholesky", "_cholesky_solve")
_JIT = {}


def _tip(phi, ct, st, r, L, pose):  # pragma: no cover - compiled
    """``world_T_tip`` of one row (the chain of ``_kernels._closed_form_rows``) into ``pose (4, 4)``."""
    n = phi.shape[0]
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    P0, P1, P2 = 0.0, 0.0, L[0]
    for k in range(n):
        h = 0.5 * phi[k]
        ch, sh = math.cos(h), math.sin(h)
        a00, a01, a02, a11, a12, cp, tx, ty, tz = _joint(ch, sh, 2.0 * sh * ch, ch * ch - sh * sh, ct[k], st[k],
                                                        r[k])
        Lk = L[k + 1]
        n02 = R00 * a02 + R01 * a12 + R02 * cp
        n12 = R10 * a02 + R11 * a12 + R12 * cp
        n22 = R20 * a02 + R21 * a12 + R22 * cp
        P0 += R00 * tx + R01 * ty + R02 * tz + n02 * Lk
        P1 += R10 * tx + R11 * ty + R12 * tz + n12 * Lk
        P2 += R20 * tx + R21 * ty + R22 * tz + n22 * Lk
        R00, R01, R02 = R00 * a00 + R01 * a01 - R02 * a02, R00 * a01 + R01 * a11 - R02 * a12, n02
        R10, R11, R12 = R10 * a00 + R11 * a01 - R12 * a02, R10 * a01 + R11 * a11 - R12 * a12, n12
        R20, R21, R22 = R20 * a00 + R21 * a01 - R22 * a02, R20 * a01 + R21 * a11 - R22 * a12, n22
    pose[0, 0], pose[0, 1], pose[0, 2], pose[0, 3] = R00, R01, R02, P0
    pose[1, 0], pose[1, 1], pose[1, 2], pose[1, 3] = R10, R11, R12, P1
    pose[2, 0], pose[2, 1], pose[2, 2], pose[2, 3] = R20, R21, R22, P2
    pose[3, 0], pose[3, 1], pose[3, 2], pose[3, 3] = 0.0, 0.0, 0.0, 1.0


def _solve_small(A, b, x):  # pragma: no cover - compiled
    """``x = A^-1 b`` by Gaussian elimination with partial pivoting (A and b are overwritten); False if singular."""
    n = b.shape[0]
    for c in range(n):
        p = c
        big = abs(A[c, c])
        for i in range(c + 1, n):
            if abs(A[i, c]) > big:
                big = abs(A[i, c])
                p = i
        if not (big > 0.0) or not (big < math.inf):
            return False
        if p != c:
            for e in range(n):
                A[c, e], A[p, e] = A[p, e], A[c, e]
            b[c], b[p] = b[p], b[c]
        for i in range(c + 1, n):
            f = A[i, c] / A[c, c]
            if f != 0.0:
                for e in range(c, n):
                    A[i, e] -= f * A[c, e]
                b[i] -= f * b[c]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for e in range(i + 1, n):
            s -= A[i, e] * x[e]
        x[i] = s / A[i, i]
    return True


def _cholesky(A, Lw, minpiv):  # pragma: no cover - compiled
    """The Cholesky factor of symmetric ``A`` into ``Lw`` (lower); False if a pivot is ``<= minpiv`` (A not positive
    definite, or nearly singular: its smallest eigenvalue is below every squared pivot)."""
    n = A.shape[0]
    for i in range(n):
        for e in range(i + 1):
            s = A[i, e]
            for q in range(e):
                s -= Lw[i, q] * Lw[e, q]
            if i == e:
                if not (s > minpiv):
                    return False
                Lw[i, i] = math.sqrt(s)
            else:
                Lw[i, e] = s / Lw[e, e]
    return True


def _cholesky_solve(A, b, x, Lw, minpiv):  # pragma: no cover - compiled
    """``x = A^-1 b`` for symmetric A by Cholesky into ``Lw``; False where :func:`_cholesky` is."""
    n = b.shape[0]
    if not _cholesky(A, Lw, minpiv):
        return False
    for i in range(n):
        s = b[i]
        for q in range(i):
            s -= Lw[i, q] * x[q]
        x[i] = s / Lw[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for q in range(i + 1, n):
            s -= Lw[q, i] * x[q]
        x[i] = s / Lw[i, i]
    return True


def compiled():
    """``{name: compiled function}`` of the helpers (compiled, or loaded from numba's cache, once)."""
    if not _JIT:
        import numba

        g = globals()
        j = _kernels._joint
        g["_joint"] = numba.njit(inline="always")(getattr(j, "py_func", j))
        for h in _HELPERS:
            _JIT[h] = g[h] = numba.njit(cache=True)(g[h])
    return dict(_JIT)
