"""Compiled load-free statics for general rolling faces (numba, optional extra ``fast``).

The numpy reference is :func:`vnlkit._statics.decoupled_angles` (per joint, the
lowest minimum of ``V = sum_j T_j g_j(phi)`` found by a scan of the contact
range and a finer scan around the best balance) with the tip pose of
:func:`vnlkit._kinematics.tip_pose`.  This module gives the same numbers (to
1e-10 rad and 1e-12 m, tested; in practice ~1e-15) by the same scan rules on a
faster route:

* once per manipulator (:func:`constants`, cached on it), per joint: the
  contact (``yL, yU`` and their rates) and every crossing tendon's span
  ``g, g', g''`` on a table of ``32 R_SUB + 1`` angles over the contact range,
  from the numpy code itself (:meth:`vnlkit.JointShape.contact`,
  :meth:`~vnlkit.JointShape.spans`); the table's every ``R_SUB``-th angle is
  a point of the reference's coarse scan;
* per row and joint: the coarse scan from the table (exact values at the scan
  points), the balances located on the piecewise cubic Hermite interpolant of
  the joint moment ``F = sum T g'`` (slopes ``sum T g''``), the potential of
  each balance from the Hermite interpolant of ``V``, the finer scan around the
  best one on the interpolant -- then the exact formulas: the contact by a 2-D
  Newton solve of equal arcs and opposed normals from the table's guess, the
  spans, and Newton steps on the exact ``F`` until the step is below 1e-8 rad
  (the next error below ~1e-16 rad);
* the tip pose: per joint the rotation by ``phi`` about the rolling axis and
  ``t = c - R(phi) p`` in the joint plane, chained from the base.

Each face is a small record in flat arrays: kind (circle, ellipse, profile),
parameters, and tables -- an ellipse's arc length ``a E(t | 1 - b^2/a^2)``
(scipy's ``ellipeinc``) at ``Q + 1`` parameter angles, a profile's knots
``y, h, M``, tension and arc length at the knots and at ``Q`` points inside each
interval -- so that an arc length at any ``y`` is a table entry plus an
8-point Gauss-Legendre integral over a short stretch (to ~1e-18 m).

``AVAILABLE`` is :data:`vnlkit._kernels.AVAILABLE`; callers use numpy when it is False.
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels import AVAILABLE

__all__ = ["AVAILABLE", "constants", "faces_batch", "R_SUB"]

#: table intervals per cell of the reference's coarse scan
R_SUB = 4
_Q = 128  # arc-length table points per ellipse quadrant (a quarter of them per profile interval)
_SAMPLES = 64  # samples of g'' a coarse cell, for the bounds of F'
_GL = 4  # Gauss-Legendre nodes of the arc-length remainder


def _scan_points():
    from ._faces import SCAN_POINTS

    return SCAN_POINTS


#: profiles whose tension spline is stiffer than this (``p * max dy``) are left to numpy: nearly polygonal faces,
#: nearly flat between their knots, where the contact jumps across the flats and the 2-D contact solve is
#: ill-conditioned (the two paths then disagree)
MAX_TENSION = 3.0


def supported(manipulator) -> bool:
    """The kernel serves this manipulator: every profile's tension ``p * max dy <= MAX_TENSION``, and every joint
    crossed by at least two tendons (a joint held by one tendon can have two stable balances a round-off apart,
    where its tendon pulls its span nearly shut; the numpy reference's choice between them is kept)."""
    from ._faces import Profile

    if (manipulator.crossing.sum(axis=0) < 2).any():
        return False
    return all(not isinstance(f, Profile) or f._p * float(np.diff(f._y).max()) <= MAX_TENSION
               for pair in manipulator.faces for f in pair)


def _face_record(face, FD):
    """``(kind, params (4,), offset)`` of one face; its tables appended to the list ``FD``."""
    from scipy.special import ellipeinc

    from ._faces import Circle, Ellipse, Profile

    off = sum(a.size for a in FD)
    if isinstance(face, Circle):
        return 0, (face.radius, 0.0, 0.0, 0.0), off
    if isinstance(face, Ellipse):
        a, b = face.a, face.b
        dt = (math.pi / 2) / _Q
        t = np.arange(_Q + 1) * dt
        FD.append(a * ellipeinc(t, 1.0 - (b / a) ** 2))
        return 1, (a, b, float(_Q), dt), off
    if isinstance(face, Profile):
        y, h, M, s = face._y, face._h, face._M, face._s
        N = y.size
        # points per interval: the remainder's integrand varies on the scale 1/p of a tension spline
        Q = max(_Q // 4, int(math.ceil(8 * face._p * float(np.diff(y).max()))))
        sub = np.empty((N - 1) * Q)
        for i in range(N - 1):
            ys = y[i] + np.arange(Q) * ((y[i + 1] - y[i]) / Q)
            sub[i * Q:(i + 1) * Q] = s[i] + face._arc_in(i, np.full(Q, y[i]), ys)
        FD.extend([y, h, M, s, sub])
        return 2, (face._p, float(N), float(Q), 0.0), off
    raise TypeError(f"unknown face {face!r}")  # pragma: no cover - the three kinds are all there are


def constants(manipulator):
    """Per-manipulator arrays the kernel reads (cached on the manipulator): a tuple, see :func:`faces_batch`."""
    cache = manipulator.__dict__.setdefault("_kernel_cache", {})
    if "faces" in cache:
        return cache["faces"]
    m = manipulator
    S = _scan_points()
    n = m.n_joints
    r = R_SUB
    N = (S - 1) * r + 1
    half = (S - 1) // 2 * r  # the table's angle 0
    X = m.crossing
    mk = X.sum(axis=0)
    mmax = max(int(mk.max()), 1)
    FD = []
    FK, FP, FO = [], [], []
    JI = np.zeros((n, 4), dtype=np.int64)
    SEL = np.zeros((n, mmax), dtype=np.int64)
    JY = np.zeros((n, mmax))
    JH = np.zeros((n, 2, mmax))
    JF = np.zeros((n, 6))
    KN = np.empty((n, N))
    LIN = np.empty((n, S))
    G = np.zeros((n, 3, N, mmax))
    M2 = np.zeros((n, 2, S - 1, mmax))
    CT = np.empty((n, 4, N - half))
    y = m.lateral_offsets
    depth = m.face_depths
    th = m.joint_orientations
    for k, js in enumerate(m.joint_shapes):
        for face in (js.lower, js.upper):
            kind, par, off = _face_record(face, FD)
            FK.append(kind)
            FP.append(par)
            FO.append(off)
        sel = np.flatnonzero(X[:, k])
        JI[k] = (2 * k, 2 * k + 1, int(js.circles), sel.size)
        SEL[k, :sel.size] = sel
        JY[k, :sel.size] = y[sel, k]
        JH[k, 0, :sel.size] = depth[sel, k, 0]
        JH[k, 1, :sel.size] = depth[sel, k, 1]
        span = m.contact_range[k] * (1 - 1e-9)
        xs = np.linspace(-span, span, S)  # the reference's coarse scan
        knots = np.empty(N)
        for q in range(S - 1):
            knots[q * r:(q + 1) * r] = np.linspace(xs[q], xs[q + 1], r + 1)[:-1]
        knots[-1] = xs[-1]
        KN[k] = knots
        d = 2.0 * (xs[1] - xs[0])
        LIN[k] = np.linspace(-d, d, S)  # the reference's finer scan, about the best balance
        JF[k] = (span, math.cos(th[k]), math.sin(th[k]), js.lower.half_width * (1 - 1e-12),
                 js.upper.half_width * (1 - 1e-12), (knots[-1] - knots[0]) / (N - 1))
        if sel.size:
            g, g1, g2 = js.spans(y[sel, k], knots)
            G[k, 0, :, :sel.size] = g
            G[k, 1, :, :sel.size] = g1
            G[k, 2, :, :sel.size] = g2
            # per coarse cell, bounds of each span's g'' (sampled at _SAMPLES points a cell, widened by the
            # largest change between neighbouring samples and by 2 % of the joint's largest |g''|), for a lower
            # bound of F' = sum T g''
            fine = np.concatenate([np.linspace(xs[q], xs[q + 1], _SAMPLES + 1)[:-1] for q in range(S - 1)] + [xs[-1:]])
            g2f = js.spans(y[sel, k], fine)[2]
            jump = np.abs(np.diff(g2f, axis=0)).max(axis=0)
            margin = 0.02 * np.abs(g2f).max() + jump
            for q in range(S - 1):
                cell = g2f[q * _SAMPLES:(q + 1) * _SAMPLES + 1]
                M2[k, 0, q, :sel.size] = cell.min(axis=0) - margin
                M2[k, 1, q, :sel.size] = cell.max(axis=0) + margin
        yA, yB, _, dA, dB = js.contact(knots[half:])
        CT[k] = (yA, yB, dA, dB)
    FD = np.ascontiguousarray(np.concatenate(FD)) if FD else np.zeros(1)
    gx, gw = np.polynomial.legendre.leggauss(_GL)
    out = (JI, SEL, JY, JH, JF, KN, LIN, G, M2, CT, np.array(FK, dtype=np.int64), np.array(FP, dtype=np.float64),
           np.array(FO, dtype=np.int64), FD, gx, gw, np.ascontiguousarray(m.disk_lengths, dtype=np.float64))
    cache["faces"] = out
    return out


# ---------------------------------------------------------------------------------------- compiled part
def _prof_local(FD, off, N, p, i, y):  # pragma: no cover - compiled
    """A profile's ``h, h', h''`` on its interval ``i`` at ``y`` (as ``vnlkit.Profile._local``)."""
    y0 = FD[off + i]
    y1 = FD[off + i + 1]
    d = y1 - y0
    h0 = FD[off + N + i]
    h1 = FD[off + N + i + 1]
    M0 = FD[off + 2 * N + i]
    M1 = FD[off + 2 * N + i + 1]
    a = y1 - y
    b = y - y0
    delta = (h1 - h0) / d
    if p * d < 1e-3:
        hh = M0 * a ** 3 / (6 * d) + M1 * b ** 3 / (6 * d) + (h0 - M0 * d * d / 6) * a / d \
            + (h1 - M1 * d * d / 6) * b / d
        d1 = -M0 * a * a / (2 * d) + M1 * b * b / (2 * d) + delta - (M1 - M0) * d / 6
        d2 = (M0 * a + M1 * b) / d
        return hh, d1, d2
    sh = math.sinh(p * d)
    sa = math.sinh(p * a)
    sb = math.sinh(p * b)
    hh = (M0 * sa + M1 * sb) / (p * p * sh) + (h0 - M0 / p ** 2) * a / d + (h1 - M1 / p ** 2) * b / d
    d1 = (-M0 * math.cosh(p * a) + M1 * math.cosh(p * b)) / (p * sh) + delta - (M1 - M0) / (p * p * d)
    d2 = (M0 * sa + M1 * sb) / sh
    return hh, d1, d2


def _face_eval(kind, par, off, FD, gx, gw, y, want_s):  # pragma: no cover - compiled
    """``h, h', h'', s`` of one face at ``0 <= y < half_width`` (``s`` only when ``want_s``, else 0)."""
    if kind == 0:
        R = par[0]
        q = math.sqrt(max(R * R - y * y, 0.0))
        s = R * math.asin(min(y / R, 1.0)) if want_s else 0.0
        return R - q, y / q, R * R / (q * q * q), s
    if kind == 1:
        a = par[0]
        b = par[1]
        st = min(y / a, 1.0)
        ct = math.sqrt(max(1.0 - st * st, 0.0))
        s = 0.0
        if want_s:
            t = math.asin(st)
            Q = int(par[2])
            dt = par[3]
            i = min(int(t / dt), Q - 1)
            t0 = i * dt
            half = 0.5 * (t - t0)
            mid = t0 + half
            A = 0.5 * (a * a + b * b)
            Bc = 0.5 * (a * a - b * b)
            acc = 0.0
            for q in range(gx.size):  # a^2 cos^2 + b^2 sin^2 = A + B cos 2t
                acc += gw[q] * math.sqrt(A + Bc * math.cos(2.0 * (mid + half * gx[q])))
            s = FD[off + i] + half * acc
        return b * (1.0 - ct), (b / a) * st / ct, b / (a * a * ct * ct * ct), s
    p = par[0]
    N = int(par[1])
    lo = 0
    hi = N - 1
    while hi - lo > 1:  # the interval of y: searchsorted(side="right") - 1, within [0, N - 2]
        mid = (lo + hi) // 2
        if FD[off + mid] <= y:
            lo = mid
        else:
            hi = mid
    i = lo
    hh, d1, d2 = _prof_local(FD, off, N, p, i, y)
    s = 0.0
    if want_s:
        Q = int(par[2])
        y0 = FD[off + i]
        w = (FD[off + i + 1] - y0) / Q
        j = min(max(int((y - y0) / w), 0), Q - 1)
        ys = y0 + j * w
        half = 0.5 * (y - ys)
        mid = ys + half
        acc = 0.0
        for q in range(gx.size):
            _, e1, _ = _prof_local(FD, off, N, p, i, mid + half * gx[q])
            acc += gw[q] * math.sqrt(1.0 + e1 * e1)
        s = FD[off + 4 * N + i * Q + j] + half * acc
    return hh, d1, d2, s


def _contact(k, a, JI, JF, CT, KN, FK, FP, FO, FD, gx, gw, half, hinv):  # pragma: no cover - compiled
    """Contact at ``|phi| = a``: ``yL, yU``, their rates ``d/d|phi|``, and ``h_L, h_L', h_U, h_U'`` there."""
    fa = JI[k, 0]
    fb = JI[k, 1]
    ka, kb = FK[fa], FK[fb]
    pa, pb = FP[fa], FP[fb]
    oa, ob = FO[fa], FO[fb]
    if JI[k, 2] == 1:  # two circles: rolling in the ratio of the radii
        RA, RB = pa[0], pb[0]
        kk = RA * RB / (RA + RB)
        s = a * kk
        yA = RA * math.sin(s / RA)
        yB = RB * math.sin(s / RB)
        dA = math.cos(s / RA) * kk
        dB = math.cos(s / RB) * kk
        hA, hA1, _, _ = _face_eval(ka, pa, oa, FD, gx, gw, yA, False)
        hB, hB1, _, _ = _face_eval(kb, pb, ob, FD, gx, gw, yB, False)
        return yA, yB, dA, dB, hA, hA1, hB, hB1
    # a guess from the table (cubic Hermite in |phi|), then Newton on equal arcs and opposed normals
    nh = CT.shape[2]
    i = min(max(int(a * hinv), 0), nh - 2)
    while i > 0 and a < KN[k, half + i]:
        i -= 1
    while i < nh - 2 and a >= KN[k, half + i + 1]:
        i += 1
    x0 = KN[k, half + i]
    hh = KN[k, half + i + 1] - x0
    u = (a - x0) / hh
    u2 = u * u
    u3 = u2 * u
    h00 = 2 * u3 - 3 * u2 + 1
    h10 = (u3 - 2 * u2 + u) * hh
    h01 = -2 * u3 + 3 * u2
    h11 = (u3 - u2) * hh
    yA = h00 * CT[k, 0, i] + h10 * CT[k, 2, i] + h01 * CT[k, 0, i + 1] + h11 * CT[k, 2, i + 1]
    yB = h00 * CT[k, 1, i] + h10 * CT[k, 3, i] + h01 * CT[k, 1, i + 1] + h11 * CT[k, 3, i + 1]
    capA = JF[k, 3]
    capB = JF[k, 4]
    yA = min(max(yA, 0.0), capA)
    yB = min(max(yB, 0.0), capB)
    for _ in range(60):
        _, a1, a2, sA = _face_eval(ka, pa, oa, FD, gx, gw, yA, True)
        _, b1, b2, sB = _face_eval(kb, pb, ob, FD, gx, gw, yB, True)
        secA = math.sqrt(1 + a1 * a1)
        secB = math.sqrt(1 + b1 * b1)
        kA = a2 / (1 + a1 * a1)
        kB = b2 / (1 + b1 * b1)
        F1 = sA - sB
        F2 = math.atan(a1) + math.atan(b1) - a
        det = secA * kB + secB * kA
        dA = (kB * F1 + secB * F2) / det
        dB = (-kA * F1 + secA * F2) / det
        yA = min(max(yA - dA, 0.0), capA)
        yB = min(max(yB - dB, 0.0), capB)
        step = abs(dA) + abs(dB)
        scale = 1e-3 + yA + yB
        # quadratic convergence where both faces are curved (not nearly flat, against their half-widths): a step
        # below 1e-8 of the scale leaves an error below ~1e-18 m; else the reference's rule
        curved = min(kA * capA, kB * capB) > 0.2
        if step <= (1e-8 if curved else 1e-16) * scale or not (step == step):
            break
    hA, a1, a2, _ = _face_eval(ka, pa, oa, FD, gx, gw, yA, False)
    hB, b1, b2, _ = _face_eval(kb, pb, ob, FD, gx, gw, yB, False)
    kA = a2 / (1 + a1 * a1) ** 1.5
    kB = b2 / (1 + b1 * b1) ** 1.5
    ds = 1.0 / (kA + kB)
    return yA, yB, ds / math.sqrt(1 + a1 * a1), ds / math.sqrt(1 + b1 * b1), hA, a1, hB, b1


def _exact(k, x, Tk, JI, JY, JH, JF, CT, KN, FK, FP, FO, FD, gx, gw, half, hinv):  # pragma: no cover - compiled
    """At angle ``x``: exact ``F = sum T g'``, ``K = sum T g''``, ``V = sum T g`` and the plane contact
    ``c, dc, p, dp``."""
    sg = -1.0 if x < 0 else 1.0
    yA, yB, dyA, dyB, hA, hA1, hB, hB1 = _contact(k, abs(x), JI, JF, CT, KN, FK, FP, FO, FD, gx, gw, half, hinv)
    c0 = -sg * yA
    c1 = -hA
    dc0 = -dyA
    dc1 = -sg * hA1 * dyA
    p0 = -sg * yB
    p1 = hB
    dp0 = -dyB
    dp1 = sg * hB1 * dyB
    cp = math.cos(x)
    sp = math.sin(x)
    F = 0.0
    K = 0.0
    V = 0.0
    for j in range(JI[k, 3]):
        y = JY[k, j]
        q0 = y - p0
        q1 = JH[k, 1, j] - p1
        w0 = cp * q0 - sp * q1
        w1 = sp * q0 + cp * q1
        v0 = c0 + w0 - y
        v1 = c1 + w1 + JH[k, 0, j]
        g = math.hypot(v0, v1)
        Jc0 = -dc1
        Jc1 = dc0
        if g <= 1e-14 * (1e-3 + abs(y)):
            g2 = math.hypot(w0 + Jc0, w1 + Jc1)
            g1 = 0.0
        else:
            Nn = -v0 * w1 + v1 * w0
            N1 = w0 * w0 + w1 * w1 - (v0 * w0 + v1 * w1) - (v0 * Jc0 + v1 * Jc1)
            g1 = Nn / g
            g2 = N1 / g - Nn * Nn / (g * g * g)
        F += Tk[j] * g1
        K += Tk[j] * g2
        V += Tk[j] * g
    return F, K, V, c0, c1, dc0, dc1, p0, p1, dp0, dp1


def _newton_exact(k, x, lo, hi, accept, Tk, JI, JY, JH, JF, CT, KN, FK, FP, FO, FD, gx, gw, half,
                  hinv):  # pragma: no cover - compiled
    """Root of the exact ``F`` in ``[lo, hi]`` (``F(lo) <= 0 < F(hi)``) from ``x``: Newton safeguarded by
    bisection, the steps and stopping rules of ``vnlkit._statics._newton_in`` (tol 1e-15).  With
    ``accept > 0`` a Newton step below ``accept`` ends it at once (quadratic convergence: the error left is
    of order ``step^2``).  Returns ``x, V`` and the plane contact ``c0, c1, p0, p1`` at ``x``."""
    xe = x
    F, K, V, c0, c1, dc0, dc1, p0, p1, dp0, dp1 = _exact(k, xe, Tk, JI, JY, JH, JF, CT, KN, FK, FP, FO, FD,
                                                         gx, gw, half, hinv)
    for _ in range(100):
        if F > 0:
            hi = x
        else:
            lo = x
        newton = x - F / K
        good = K > 0 and newton >= lo and newton <= hi
        nxt = newton if good else 0.5 * (lo + hi)
        if F == 0:
            nxt = x
        step = abs(nxt - x)
        x = nxt
        if (accept > 0 and good and step <= accept) or step <= 1e-15 * (1 + abs(x)) \
                or hi - lo <= 4e-16 * (1 + abs(x)):
            break
        xe = x
        F, K, V, c0, c1, dc0, dc1, p0, p1, dp0, dp1 = _exact(k, xe, Tk, JI, JY, JH, JF, CT, KN, FK, FP, FO, FD,
                                                             gx, gw, half, hinv)
    dx = x - xe
    if dx != 0:
        if (xe > 0) == (x > 0) and xe != 0:
            # first order in dx for the contact (its error is O(dx^2), below 1e-18 m)
            c0 += dc0 * dx
            c1 += dc1 * dx
            p0 += dp0 * dx
            p1 += dp1 * dx
        else:  # across phi = 0, where the contact's rate changes side: evaluate it again
            F, K, V, c0, c1, dc0, dc1, p0, p1, dp0, dp1 = _exact(k, x, Tk, JI, JY, JH, JF, CT, KN, FK, FP, FO,
                                                                 FD, gx, gw, half, hinv)
    return x, V, c0, c1, p0, p1


def _locate(KN, k, N, hinv, x):  # pragma: no cover - compiled
    """Index ``i`` of the table interval ``[KN[i], KN[i+1])`` holding ``x`` (within ``[0, N - 2]``)."""
    i = min(max(int((x - KN[k, 0]) * hinv), 0), N - 2)
    while i > 0 and x < KN[k, i]:
        i -= 1
    while i < N - 2 and x >= KN[k, i + 1]:
        i += 1
    return i


def _ensure(k, i, full, Tk, mk, G, Fs, Ks, Vs, sF, sK, stamp):  # pragma: no cover - compiled
    """The row's sums at table angle ``i``: ``F`` always, ``K`` and ``V`` when ``full``."""
    if sF[i] != stamp:
        acc = 0.0
        for j in range(mk):
            acc += Tk[j] * G[k, 1, i, j]
        Fs[i] = acc
        sF[i] = stamp
    if full and sK[i] != stamp:
        a = 0.0
        c = 0.0
        for j in range(mk):
            a += Tk[j] * G[k, 2, i, j]
            c += Tk[j] * G[k, 0, i, j]
        Ks[i] = a
        Vs[i] = c
        sK[i] = stamp


def _interp(k, x, Tk, mk, G, KN, N, hinv, Fs, Ks, Vs, sF, sK, stamp):  # pragma: no cover - compiled
    """The Hermite interpolant of ``F`` at ``x``."""
    i = _locate(KN, k, N, hinv, x)
    _ensure(k, i, True, Tk, mk, G, Fs, Ks, Vs, sF, sK, stamp)
    _ensure(k, i + 1, True, Tk, mk, G, Fs, Ks, Vs, sF, sK, stamp)
    x0 = KN[k, i]
    hh = KN[k, i + 1] - x0
    u = (x - x0) / hh
    u2 = u * u
    u3 = u2 * u
    return ((2 * u3 - 3 * u2 + 1) * Fs[i] + (u3 - 2 * u2 + u) * hh * Ks[i] + (-2 * u3 + 3 * u2) * Fs[i + 1]
            + (u3 - u2) * hh * Ks[i + 1])


def _refine(k, lo, Flo, hi, Fhi, Tk, mk, G, KN, N, hinv, Fs, Ks, Vs, sF, sK, stamp):  # pragma: no cover
    """A balance in ``[lo, hi]`` (``F(lo) <= 0 < F(hi)``) on the interpolant and its ``V``: ``(x, V)``."""
    i = _locate(KN, k, N, hinv, lo)
    a, b = lo, hi
    piece = i
    q = i + 1
    while q < N and KN[k, q] < hi:  # the first table angle inside the cell where F turns positive
        _ensure(k, q, False, Tk, mk, G, Fs, Ks, Vs, sF, sK, stamp)
        if Fs[q] > 0:
            b = KN[k, q]
            break
        a = KN[k, q]
        piece = q
        q += 1
    _ensure(k, piece, True, Tk, mk, G, Fs, Ks, Vs, sF, sK, stamp)
    _ensure(k, piece + 1, True, Tk, mk, G, Fs, Ks, Vs, sF, sK, stamp)
    x0 = KN[k, piece]
    hh = KN[k, piece + 1] - x0
    p0, m0, p1, m1 = Fs[piece], hh * Ks[piece], Fs[piece + 1], hh * Ks[piece + 1]
    c1 = m0
    c2 = -3 * p0 - 2 * m0 + 3 * p1 - m1
    c3 = 2 * p0 + m0 - 2 * p1 + m1
    ulo = (a - x0) / hh
    uhi = (b - x0) / hh
    u = 0.5 * (ulo + uhi)
    for _ in range(100):  # Newton on the cubic, safeguarded by bisection
        f = p0 + u * (c1 + u * (c2 + u * c3))
        if f == 0:
            break
        df = c1 + u * (2 * c2 + 3 * c3 * u)
        if f > 0:
            uhi = u
        else:
            ulo = u
        nu = u - f / df
        if not (df > 0 and nu >= ulo and nu <= uhi):
            nu = 0.5 * (ulo + uhi)
        done = abs(nu - u) <= 1e-15 or uhi - ulo <= 1e-15
        u = nu
        if done:
            break
    x = min(max(x0 + u * hh, a), b)
    u = (x - x0) / hh
    u2 = u * u
    u3 = u2 * u
    V = ((2 * u3 - 3 * u2 + 1) * Vs[piece] + (u3 - 2 * u2 + u) * hh * Fs[piece] + (-2 * u3 + 3 * u2) * Vs[piece + 1]
         + (u3 - u2) * hh * Fs[piece + 1])
    return x, V


_BLOCK = 128


def _faces_rows(T, JI, SEL, JY, JH, JF, KN, LIN, G, M2, CT, FK, FP, FO, FD, gx, gw, L, want_pose,
                phi, pose, in_range, Tk, Fs, Ks, Vs, sF, sK, Ff, xf, TT, FC, PH, CC):  # pragma: no cover - compiled
    """Rows in blocks; per joint the coarse scan of the whole block (a loop over rows that vectorises), then
    per row the reference's rules on the interpolant and the exact Newton steps; then the tip poses.

    ``Tk`` ``(mmax,)``, ``Fs, Ks, Vs`` ``(N,)``, ``sF, sK`` ``(N,)`` int64 (all -1), ``Ff, xf`` ``(S,)``,
    ``TT`` ``(m, _BLOCK)``, ``FC`` ``(S, _BLOCK)``, ``PH`` ``(n, _BLOCK)``, ``CC`` ``(n, 4, _BLOCK)`` are
    scratch space, passed in so that the kernel allocates nothing (it runs without numba's reference counts).
    """
    B, mt = T.shape
    n = JI.shape[0]
    N = KN.shape[1]
    S = LIN.shape[1]
    r = (N - 1) // (S - 1)
    half = (S - 1) // 2 * r
    BL = TT.shape[1]
    stamp = 0
    for start in range(0, B, BL):
        nb = min(BL, B - start)
        for i in range(nb):
            for c in range(mt):
                TT[c, i] = T[start + i, c]
        for k in range(n):
            mk = JI[k, 3]
            hinv = 1.0 / JF[k, 5]
            span = JF[k, 0]
            # the coarse scan at the reference's points (every r-th table angle: exact values), whole block
            for q in range(S):
                for i in range(nb):
                    FC[q, i] = 0.0
                for j in range(mk):
                    g = G[k, 1, q * r, j]
                    col = SEL[k, j]
                    for i in range(nb):
                        FC[q, i] += g * TT[col, i]
            for i in range(nb):
                b = start + i
                stamp += 1
                tot = 0.0
                finite = True
                for j in range(mk):
                    t = TT[SEL[k, j], i]
                    if not (abs(t) < math.inf):
                        finite = False
                    Tk[j] = t
                    tot += t
                x = math.nan
                c0 = c1 = p0 = p1 = 0.0
                if finite and tot > 0:
                    ncell = 0
                    qc = 0
                    for q in range(S - 1):
                        if FC[q, i] <= 0 and FC[q + 1, i] > 0:
                            ncell += 1
                            qc = q
                    # (a single tendon: nearly neutral potentials, whose balances can lie closer than any table
                    # resolves -- the reference's rules on the exact F)
                    fast = ncell == 1 and mk > 1
                    if fast:
                        # one coarse cell holds a balance; where a lower bound of F' = sum T g'' over the cells
                        # the finer scan would cover is positive, F increases there and the finer scan can only
                        # find the same balance again: then the interpolant's balance, polished by exact Newton
                        qa = max(qc - 3, 0)
                        qb = min(qc + 3, S - 2)
                        lowK = 0.0
                        for j in range(mk):
                            t = Tk[j]
                            if t >= 0:
                                e = M2[k, 0, qa, j]
                                for q in range(qa + 1, qb + 1):
                                    e = min(e, M2[k, 0, q, j])
                            else:
                                e = M2[k, 1, qa, j]
                                for q in range(qa + 1, qb + 1):
                                    e = max(e, M2[k, 1, q, j])
                            lowK += t * e
                        fast = lowK > 0
                    if fast:
                        lo_b = KN[k, qc * r]
                        hi_b = KN[k, qc * r + r]
                        x0, _ = _refine(k, lo_b, FC[qc, i], hi_b, FC[qc + 1, i], Tk, mk, G, KN, N, hinv,
                                        Fs, Ks, Vs, sF, sK, stamp)
                        x, _, c0, c1, p0, p1 = _newton_exact(k, x0, lo_b, hi_b, 1e-8, Tk, JI, JY, JH, JF, CT, KN,
                                                             FK, FP, FO, FD, gx, gw, half, hinv)
                    elif ncell > 0:
                        # the reference's rules on the exact F: every coarse cell, then the finer scan
                        best_V = math.inf
                        for q in range(S - 1):
                            if FC[q, i] <= 0 and FC[q + 1, i] > 0:
                                lo_b = KN[k, q * r]
                                hi_b = KN[k, q * r + r]
                                xc, Vc, e0, e1, e2, e3 = _newton_exact(k, 0.5 * (lo_b + hi_b), lo_b, hi_b, 0.0, Tk,
                                                                       JI, JY, JH, JF, CT, KN, FK, FP, FO, FD, gx,
                                                                       gw, half, hinv)
                                if Vc < best_V:
                                    x, best_V, c0, c1, p0, p1 = xc, Vc, e0, e1, e2, e3
                        span = JF[k, 0]
                        for q in range(S):
                            xf[q] = min(max(x + LIN[k, q], -span), span)
                            Ff[q] = _exact(k, xf[q], Tk, JI, JY, JH, JF, CT, KN, FK, FP, FO, FD, gx, gw, half,
                                           hinv)[0]
                        xb = x
                        for q in range(S - 1):
                            if Ff[q] <= 0 and Ff[q + 1] > 0:
                                lo_b = xf[q]
                                hi_b = xf[q + 1]
                                xc, Vc, e0, e1, e2, e3 = _newton_exact(k, 0.5 * (lo_b + hi_b), lo_b, hi_b, 0.0, Tk,
                                                                       JI, JY, JH, JF, CT, KN, FK, FP, FO, FD, gx,
                                                                       gw, half, hinv)
                                if Vc < best_V:
                                    xb, best_V, c0, c1, p0, p1 = xc, Vc, e0, e1, e2, e3
                        x = xb
                    else:
                        in_range[b] = False
                phi[b, k] = x
                PH[k, i] = x
                CC[k, 0, i] = c0
                CC[k, 1, i] = c1
                CC[k, 2, i] = p0
                CC[k, 3, i] = p1
        if not want_pose:
            continue
        for i in range(nb):
            b = start + i
            ok_row = True
            R00, R01, R02, R10, R11, R12, R20, R21, R22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
            P0, P1, P2 = 0.0, 0.0, L[0]
            for k in range(n):
                x = PH[k, i]
                if not (x == x):
                    ok_row = False
                    break
                # the joint's transform: rotation by x about u = (ct, st, 0), t = c - R(x) p in the joint plane
                ct = JF[k, 1]
                st = JF[k, 2]
                cp = math.cos(x)
                sp = math.sin(x)
                one = 1.0 - cp
                a00 = cp + one * ct * ct
                a01 = one * ct * st
                a02 = sp * st
                a11 = cp + one * st * st
                a12 = -sp * ct
                p0 = CC[k, 2, i]
                p1 = CC[k, 3, i]
                v0 = CC[k, 0, i] - (cp * p0 - sp * p1)
                v1 = CC[k, 1, i] - (sp * p0 + cp * p1)
                tx = -st * v0
                ty = ct * v0
                tz = v1
                P0 += R00 * tx + R01 * ty + R02 * tz
                P1 += R10 * tx + R11 * ty + R12 * tz
                P2 += R20 * tx + R21 * ty + R22 * tz
                n00 = R00 * a00 + R01 * a01 - R02 * a02
                n01 = R00 * a01 + R01 * a11 - R02 * a12
                n02 = R00 * a02 + R01 * a12 + R02 * cp
                n10 = R10 * a00 + R11 * a01 - R12 * a02
                n11 = R10 * a01 + R11 * a11 - R12 * a12
                n12 = R10 * a02 + R11 * a12 + R12 * cp
                n20 = R20 * a00 + R21 * a01 - R22 * a02
                n21 = R20 * a01 + R21 * a11 - R22 * a12
                n22 = R20 * a02 + R21 * a12 + R22 * cp
                R00, R01, R02, R10, R11, R12, R20, R21, R22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
                Lk = L[k + 1]
                P0 += R02 * Lk
                P1 += R12 * Lk
                P2 += R22 * Lk
            if ok_row:
                pose[b, 0, 0], pose[b, 0, 1], pose[b, 0, 2], pose[b, 0, 3] = R00, R01, R02, P0
                pose[b, 1, 0], pose[b, 1, 1], pose[b, 1, 2], pose[b, 1, 3] = R10, R11, R12, P1
                pose[b, 2, 0], pose[b, 2, 1], pose[b, 2, 2], pose[b, 2, 3] = R20, R21, R22, P2
            else:
                for q in range(3):
                    for e in range(4):
                        pose[b, q, e] = math.nan
            pose[b, 3, 0] = 0.0
            pose[b, 3, 1] = 0.0
            pose[b, 3, 2] = 0.0
            pose[b, 3, 3] = 1.0


_HELPERS = ("_prof_local", "_face_eval", "_contact", "_exact", "_newton_exact", "_locate", "_ensure",
            "_interp", "_refine")
_JIT = {}


def _compiled():
    """The compiled kernel (compiled, or loaded from numba's cache, on first use)."""
    if not _JIT:
        import numba

        g = globals()
        # no reference counting (_nrt=False): nothing here allocates, and the counts on every call of a helper
        # taking arrays would cost more than the helper's arithmetic
        opts = dict(cache=True, nogil=True, error_model="numpy", _nrt=False)
        for name in _HELPERS:
            g[name] = numba.njit(**opts)(g[name])
        _JIT["rows"] = numba.njit(**opts)(_faces_rows)
    return _JIT["rows"]


def faces_batch(manipulator, T2, want_pose=True):
    """``(phi (B, n), tip pose (B, 4, 4) or None, in_range (B,) bool)`` for tensions ``T2`` ``(B, m)``.

    As :func:`vnlkit._statics.decoupled_angles` (NaN angles where a joint has no
    finite, positive tension sum or no balance in its contact range; ``in_range``
    False for the latter) and :func:`vnlkit.tip_pose` of those angles.
    ``T2`` must be C-contiguous float64.
    """
    C = constants(manipulator)
    B = T2.shape[0]
    phi = np.empty((B, manipulator.n_joints))
    pose = np.empty((B if want_pose else 0, 4, 4))
    in_range = np.ones(B, dtype=np.bool_)
    N = C[5].shape[1]
    S = C[6].shape[1]
    n = manipulator.n_joints
    scratch = (np.empty(C[1].shape[1]), np.empty(N), np.empty(N), np.empty(N), np.full(N, -1, dtype=np.int64),
               np.full(N, -1, dtype=np.int64), np.empty(S), np.empty(S), np.empty((T2.shape[1], _BLOCK)),
               np.empty((S, _BLOCK)), np.empty((n, _BLOCK)), np.empty((n, 4, _BLOCK)))
    _compiled()(T2, *C, want_pose, phi, pose, in_range, *scratch)
    return phi, (pose if want_pose else None), in_range

