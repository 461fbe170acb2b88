"""Static equilibrium under tendon tensions: closed form and the paper's recursion.

Two independent implementations of the same model:

* :func:`closed_form_angles` -- virtual work.  Frictionless tendons at fixed
  tensions and rolling without slip are conservative, so the equilibrium makes
  ``V = sum_j T_j l_j`` stationary; the joints decouple and each has

  .. math:: \\tan\\frac{\\phi_k}{2} = -\\frac{\\sum_j T_j y_{jk}}{\\sum_j T_j \\sqrt{r_k^2 - y_{jk}^2}}

* :func:`recursion` -- the paper's tip-to-base force and moment balance of
  every disk (Eqs. 1-12, with Eq. 4 corrected as in NOTES.md), which also gives
  the contact force and pure contact moment at every joint.

Contact loads (both paths) are those exerted on disk k by disk k-1 at joint k,
in the paper's frame of disk k: origin at the disk's mid-length on its axis,
z along the axis, x along joint k's rolling axis.  The moment is the pure
moment about the centre of the contact line; its x component is zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _io, _kernels, _loads
from . import _kinematics as kin
from ._errors import TensionError, as_real_array
from ._geometry import Manipulator
from ._tensions import STATUS_MESSAGES, Status, check_tensions, describe_row, raise_for_single

__all__ = ["Equilibrium", "solve", "closed_form_angles", "recursion", "contact_loads"]


def _sums(manipulator, T):
    """Per-joint tension sums ``sum T y`` and ``sum T sqrt(r^2 - y^2)`` over crossing tendons, ``(..., n)``."""
    return T @ manipulator.crossing_offsets, T @ manipulator.crossing_heights


def closed_form_angles(manipulator, tensions, kernel: str = "auto") -> np.ndarray:
    """Joint angles at equilibrium from virtual work, ``(..., n_joints)``, rad.

    .. math:: \\phi_k = -2 \\operatorname{atan2}\\Big(\\sum_j T_j y_{jk},\\ \\sum_j T_j \\sqrt{r_k^2 - y_{jk}^2}\\Big)

    the sums over the tendons that cross joint k.  No validation: rows with
    a bad tension or a slack joint give NaN; use :func:`vnlkit.solve` for
    checked input.  ``kernel`` as in :func:`vnlkit.solve`.

    Examples
    --------
    >>> import vnlkit
    >>> m = vnlkit.load("paper-1")
    >>> round(float(np.degrees(closed_form_angles(m, [2.0, 1.0])[0])), 2)
    -26.93
    """
    T = np.asarray(tensions, dtype=float)
    if not manipulator.equal_circles:
        return decoupled_angles(manipulator, T, kernel=kernel)[0]
    if T.ndim >= 1 and T.shape[-1] == manipulator.n_tendons:
        T2 = np.ascontiguousarray(T.reshape(-1, T.shape[-1]))
        if kernel != "numpy" and _kernels.AVAILABLE:
            phi = _kernels.closed_form_batch(manipulator, T2)[0]
        else:  # numpy, in cache-sized chunks of rows (vnlkit._batch_numpy)
            from . import _batch_numpy

            phi = _batch_numpy.closed_form_batch(manipulator, T2, pose=False)[0]
        return phi.reshape(T.shape[:-1] + (manipulator.n_joints,))
    num, den = _sums(manipulator, T)
    with np.errstate(invalid="ignore"):
        phi = -2.0 * np.arctan2(num, den)
    return np.where(den > 0, phi, np.nan)


def _joint_moment(js, y, T, phi):
    """Joint moment ``F = sum_j T_j dg_j/dphi`` and stiffness ``sum_j T_j d2g_j/dphi2`` at one joint, ``(B,)``."""
    _, g1, g2 = js.spans(y, phi)
    return np.einsum("bj,bj->b", T, g1), np.einsum("bj,bj->b", T, g2)


_SCAN = 33  # grid points of the contact range scanned for the minima of a joint's potential


def _newton_in(js, y, T, lo, hi, tol, max_iter):
    """Root of ``F = sum_j T_j dg_j/dphi`` in ``[lo, hi]`` (F(lo) <= 0 < F(hi)) per row: Newton, safeguarded by
    bisection."""
    lo = np.broadcast_to(np.asarray(lo, float), T.shape[:1]).copy()
    hi = np.broadcast_to(np.asarray(hi, float), T.shape[:1]).copy()
    x = 0.5 * (lo + hi)
    active = np.ones(T.shape[0], dtype=bool)
    for _ in range(max_iter):
        if not active.any():
            break
        F, K = _joint_moment(js, y, T, x)
        pos = F > 0
        hi = np.where(active & pos, x, hi)
        lo = np.where(active & ~pos, x, lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - F / K
        good = (K > 0) & (newton >= lo) & (newton <= hi)
        nxt = np.where(good, newton, 0.5 * (lo + hi))
        nxt = np.where(F == 0, x, nxt)
        step = np.abs(nxt - x)
        x = np.where(active, nxt, x)
        active &= ~((step <= tol * (1 + np.abs(x))) | (hi - lo <= 4e-16 * (1 + np.abs(x))))
    return x


def _lowest_minimum(js, y, T, span, scan, refine):
    """Per row, the lowest of the minima of ``V = sum_j T_j g_j`` in ``[-span, span]``; NaN where there is none.

    ``scan(rows, grid)`` marks the grid cells ``(len(rows), G - 1)`` that hold a balance (a sign change of the
    joint's moment) and ``refine(rows, lo, hi)`` finds it in a cell.  A scan of :data:`_SCAN` points over the
    range, then a second one of the cells around the best balance (two balances close together, as where a
    single tendon nearly closes its span, share a coarse cell); the balance of lowest V is kept.
    """
    B = T.shape[0]
    everyone = np.arange(B)
    xs = np.linspace(-span, span, _SCAN)
    best_x = np.full(B, np.nan)
    best_V = np.full(B, np.inf)

    def over(rows, grid):
        cand = scan(rows, grid)
        for q in np.flatnonzero(cand.any(axis=0)):
            r = np.flatnonzero(cand[:, q])
            x = refine(rows[r], grid[r, q], grid[r, q + 1])
            g, _, _ = js.spans(y, x)
            V = np.einsum("bj,bj->b", g, T[rows[r]])
            better = V < best_V[rows[r]]
            best_x[rows[r][better]] = x[better]
            best_V[rows[r][better]] = V[better]

    over(everyone, np.broadcast_to(xs, (B, _SCAN)))
    rows = np.flatnonzero(np.isfinite(best_x))
    if rows.size:
        d = 2.0 * (xs[1] - xs[0])
        fine = np.clip(best_x[rows, None] + np.linspace(-d, d, _SCAN), -span, span)
        over(rows, fine)
    return best_x


def decoupled_angles(manipulator, tensions, *, tol: float = 1e-15, max_iter: int = 100, kernel: str = "auto"):
    """Load-free joint angles for any faces: one 1-D root per joint, ``(..., n_joints)`` rad.

    Without loads each joint balances on its own: ``sum_j T_j dg_jk/dphi_k = 0``
    over the tendons crossing joint k (``g`` the span lengths; the potential
    ``sum_j T_j g_jk`` is a minimum there, the stable root).  Newton with the
    analytic derivative, safeguarded by bisection, in the bracket (found by
    scanning the contact range) of the potential's lowest minimum.  For two
    equal circles this is the closed form.

    Returns
    -------
    joint_angles : ndarray, shape (..., n_joints)
        rad; NaN where a joint is slack or its equilibrium lies beyond the contact range.
    in_range : ndarray of bool, shape (...)
        False where some joint's equilibrium lies beyond its contact range.

    ``kernel`` as in :func:`vnlkit.solve`: the compiled path
    (:mod:`vnlkit._kernels_faces`, same numbers to 1e-10 rad, tested) serves the
    default ``tol`` and ``max_iter``; ``"numpy"`` is the reference.
    """
    m = manipulator
    T = np.asarray(tensions, dtype=float)
    batch = T.shape[:-1]
    T2 = T.reshape(-1, m.n_tendons)
    from . import _kernels_faces

    if kernel != "numpy" and _kernels.AVAILABLE and tol == 1e-15 and max_iter == 100 and _kernels_faces.supported(m):
        phi, _, in_range = _kernels_faces.faces_batch(m, np.ascontiguousarray(T2), want_pose=False)
        return phi.reshape(batch + (m.n_joints,)), in_range.reshape(batch)
    B = T2.shape[0]
    phi = np.full((B, m.n_joints), np.nan)
    in_range = np.ones(B, dtype=bool)
    y = m.lateral_offsets
    for k, js in enumerate(m.joint_shapes):
        sel = np.flatnonzero(m.crossing[:, k])
        Tk = T2[:, sel]
        ok = np.isfinite(Tk).all(axis=-1) & (Tk.sum(axis=-1) > 0)
        Tk = np.where(ok[:, None], Tk, 0.0)
        yk = y[sel, k]
        span = m.contact_range[k] * (1 - 1e-9)
        # scan the range for the minima of the joint's potential (faces with wavy curvature can have more than
        # one stable balance; circles and ellipses have one) and keep the lowest
        def scan(rows, grid, js=js, yk=yk, Tk=Tk, ok=ok):
            _, g1, _ = js.spans(yk, grid)
            F = np.einsum("bgj,bj->bg", g1, Tk[rows])
            return (F[:, :-1] <= 0) & (F[:, 1:] > 0) & ok[rows, None]  # a minimum of V in the cell

        x = _lowest_minimum(js, yk, Tk, span, scan,
                            lambda rows, a, b, js=js, yk=yk, Tk=Tk: _newton_in(js, yk, Tk[rows], a, b, tol, max_iter))
        bracketed = np.isfinite(x)
        in_range &= ~ok | bracketed
        phi[:, k] = np.where(bracketed, x, np.nan)
    return phi.reshape(batch + (m.n_joints,)), in_range.reshape(batch)


def _frames(manipulator):
    """Per-disk constants of the paper's frames (disk i: x along joint i's rolling axis)."""
    th = manipulator.joint_orientations
    tau = manipulator.tendon_angles[:, None]
    d = manipulator.tendon_offsets[:, None]
    # hole coordinates of tendon j in disk i's paper frame (i = 1..n at column i-1)
    hx = d * np.cos(tau - th[None, :])
    hy = d * np.sin(tau - th[None, :])
    return hx, hy


def _bottom_holes(manipulator):
    """``r_tb`` of Eq. (2): ``(m, n, 3)`` bottom-hole positions in each disk's paper frame."""
    hx, hy = _frames(manipulator)
    r = manipulator.curve_radii[None, :]
    L = manipulator.disk_lengths[None, 1:]
    hz = -np.sqrt(np.maximum(r * r - hy * hy, 0.0)) + r - L / 2  # Eq. (2) (clipped: only crossings are used)
    return np.stack([hx, hy, hz], axis=-1)


def _rz_rx(a, b, v):
    """``Rz(a) Rx(b) v`` for batched v ``(..., 3)``; a scalar, b ``(...)``."""
    cb, sb = np.cos(b), np.sin(b)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    y1 = cb * y - sb * z
    z1 = sb * y + cb * z
    ca, sa = np.cos(a), np.sin(a)
    return np.stack([ca * x - sa * y1, sa * x + ca * y1, z1], axis=-1)


def contact_loads(manipulator, tensions, joint_angles):
    """Contact force and pure moment at every joint from the balance of everything above it.

    Everything above joint k (disks k..n with the tendon pieces inside them
    and the free spans between them) is loaded only by the free spans at
    joint k and by the contact at joint k, so

    .. math:: f_{cb,k} = -\\sum_j f_{tb,k,j}, \\qquad M_{cb,k} = -\\sum_j (r_{tb,k,j} - r_{cb,k}) \\times f_{tb,k,j}

    in disk k's paper frame (Eqs. 1, 2, 5).  Independent of the recursion,
    which accumulates the same loads disk by disk from the tip.

    Returns
    -------
    forces, moments : ndarray, shape (..., n_joints, 3)
        N and N m.
    """
    T = np.asarray(tensions, dtype=float)
    phi = np.asarray(joint_angles, dtype=float)
    if not manipulator.equal_circles:
        return _contact_loads_general(manipulator, T, phi)
    X = manipulator.crossing.astype(float)
    holes = _bottom_holes(manipulator)  # (m, n, 3)
    Tb = T @ X  # (..., n)
    P = np.einsum("...j,jkc->...kc", T, holes * X[..., None])  # sum T r_tb, (..., n, 3)
    s, c = np.sin(phi / 2), np.cos(phi / 2)
    r = manipulator.curve_radii
    L = manipulator.disk_lengths[1:]
    u = np.stack([np.zeros_like(s), -s, -c], axis=-1)  # Eq. (1) direction
    rcb = np.stack([np.zeros_like(s), -r * s, -r * c + r - L / 2], axis=-1)  # Eq. (5)
    forces = -Tb[..., None] * u
    moments = -np.cross(P - Tb[..., None] * rcb, u)
    moments[..., 0] = 0.0  # exactly zero by the joint's balance; drop round-off
    return forces, moments


def span_forces(manipulator, joint_angles):
    """Unit force on disk k at each crossing tendon's bottom hole, and the points, in disk k's paper frame.

    Returns ``f`` ``(..., m, n, 3)`` (per newton of tension: from the upper hole toward
    the lower hole across joint k), the bottom holes ``r_tb`` ``(m, n, 3)`` m and the
    contact points ``r_cb`` ``(..., n, 3)`` m; zero where a tendon does not cross.
    """
    m = manipulator
    phi = np.asarray(joint_angles, dtype=float)
    hx, hy = _frames(m)
    L = m.disk_lengths[1:]
    depth = m.face_depths
    r_tb = np.stack([hx, hy, depth[..., 1] - L / 2], axis=-1) * m.crossing[..., None]
    f = np.zeros(phi.shape[:-1] + (m.n_tendons, m.n_joints, 3))
    r_cb = np.zeros(phi.shape + (3,))
    for k, js in enumerate(m.joint_shapes):
        sel = np.flatnonzero(m.crossing[:, k])
        pk = phi[..., k]
        (v0, v1), _, c, dc, p = js.span_vectors(hy[sel, k], depth[sel, k, 0], depth[sel, k, 1], pk)
        cp, sp = np.cos(pk)[..., None], np.sin(pk)[..., None]
        g = np.hypot(v0, v1)
        # toward the lower hole, rotated into the upper (disk k's) frame by R(-phi)
        a0, a1 = -v0 / g, -v1 / g
        f[..., sel, k, 1] = cp * a0 + sp * a1
        f[..., sel, k, 2] = -sp * a0 + cp * a1
        r_cb[..., k, 1] = p[..., 0]
        r_cb[..., k, 2] = p[..., 1] - L[k] / 2
    return f, r_tb, r_cb


def _contact_loads_general(manipulator, T, phi):
    f, r_tb, r_cb = span_forces(manipulator, phi)
    fT = T[..., :, None, None] * f  # (..., m, n, 3)
    forces = -fT.sum(axis=-3)
    arm = r_tb - r_cb[..., None, :, :]
    moments = -np.cross(arm, fT).sum(axis=-3)
    moments[..., 0] = 0.0  # zero by the joint's balance; drop round-off
    return forces, moments


def _to_paper(dth, v2):
    """Joint-plane vectors ``(..., 2)`` of the joint above -> disk frame (paper frame of the joint below), ``(..., 3)``."""
    return np.stack([-np.sin(dth) * v2[..., 0], np.cos(dth) * v2[..., 0], v2[..., 1]], axis=-1)


def general_recursion(manipulator, tensions, *, tol: float = 1e-15, max_iter: int = 200):
    """The paper's tip-to-base recursion for any faces: each disk's force and moment balance in turn.

    For disk i from the distal one down, the loads from the disk above (its
    contact force and moment, and the tendon spans of joint i+1 pulling on its
    top holes) are known; joint i's angle is the root of the moment about
    joint i's contact line (its x axis through the contact point, which moves
    with the angle) of everything acting on disk i -- a 1-D root found by
    safeguarded regula falsi in the contact range -- and the force and moment
    balances give the contact loads.  Independent of :func:`decoupled_angles`
    (virtual work); for two equal circles it is the paper's Eq. 12.

    Returns ``joint_angles, forces, moments, solvable`` as :func:`recursion`
    (``solvable`` False where a joint's balance has no root in its contact range).
    """
    m = manipulator
    T = np.asarray(tensions, dtype=float)
    batch = T.shape[:-1]
    T = T.reshape(-1, m.n_tendons)
    B = T.shape[0]
    n = m.n_joints
    X = m.crossing
    th = m.joint_orientations
    L = m.disk_lengths
    hx, hy = _frames(m)
    depth = m.face_depths
    phi = np.full((B, n), np.nan)
    f_cb = np.zeros((B, n, 3))
    M_cb = np.zeros((B, n, 3))
    solvable = np.ones((B, n), dtype=bool)

    def bottom(i, x, rows):
        """Force (sum T f) and moment about disk i's origin of its bottom spans, and the contact point, at angle x."""
        col = i - 1
        B = rows.size
        js = m.joint_shapes[col]
        sel = np.flatnonzero(X[:, col])
        yk = hy[sel, col]
        (v0, v1), _, c, dc, p = js.span_vectors(yk, depth[sel, col, 0], depth[sel, col, 1], x)
        cp, sp = np.cos(x)[:, None], np.sin(x)[:, None]
        g = np.hypot(v0, v1)
        a0, a1 = -v0 / g, -v1 / g  # toward the lower hole, lower frame
        fy, fz = cp * a0 + sp * a1, -sp * a0 + cp * a1  # in disk i's frame
        Ts = T[rows][:, sel]
        F = np.stack([np.zeros(B), (Ts * fy).sum(-1), (Ts * fz).sum(-1)], axis=-1)
        rx, ry, rz = hx[sel, col], yk, depth[sel, col, 1] - L[i] / 2
        N = np.stack([(Ts * (ry * fz - rz * fy)).sum(-1), (Ts * (rz * 0 - rx * fz)).sum(-1),
                      (Ts * (rx * fy)).sum(-1)], axis=-1)
        r_cb = np.stack([np.zeros(B), p[:, 0], p[:, 1] - L[i] / 2], axis=-1)
        return F, N, r_cb

    for i in range(n, 0, -1):
        col = i - 1
        F_top = np.zeros((B, 3))
        N_top = np.zeros((B, 3))
        if i < n:
            dth = th[i] - th[col]
            p1 = phi[:, i]
            js = m.joint_shapes[i]
            sel = np.flatnonzero(X[:, i])
            (v0, v1), _, c, dc, p = js.span_vectors(m.lateral_offsets[sel, i], depth[sel, i, 0], depth[sel, i, 1], p1)
            g = np.hypot(v0, v1)
            u = _to_paper(dth, np.stack([v0 / g, v1 / g], axis=-1))  # (B, m_sel, 3) toward the upper hole
            Ts = T[:, sel]
            r_tt = np.stack([hx[sel, col], hy[sel, col], L[col + 1] / 2 - depth[sel, i, 0]], axis=-1)
            f_tt = Ts[..., None] * u
            # contact of joint i+1 on disk i: minus what disk i+1 receives, turned into disk i's frame
            f_ct = _rz_rx(dth, p1, -f_cb[:, i, :])
            M_ct = _rz_rx(dth, p1, -M_cb[:, i, :])
            r_ct = _to_paper(dth, c) + np.array([0.0, 0.0, L[col + 1] / 2])
            F_top = f_tt.sum(axis=1) + f_ct
            N_top = np.cross(r_tt, f_tt).sum(axis=1) + np.cross(r_ct, f_ct) + M_ct

        def E(x, rows, i=i, F_top=F_top, N_top=N_top):
            Fb, Nb, r_cb = bottom(i, x, rows)
            Ft, Nt = F_top[rows] + Fb, N_top[rows] + Nb
            return (Nt - np.cross(r_cb, Ft))[:, 0], Ft, Nt, r_cb

        def falsi(rows, a, b):
            lo = np.broadcast_to(np.asarray(a, float), rows.shape).copy()
            hi = np.broadcast_to(np.asarray(b, float), rows.shape).copy()
            e_lo, e_hi = E(lo, rows)[0], E(hi, rows)[0]
            x = 0.5 * (lo + hi)
            active = np.ones(rows.size, dtype=bool)
            side = np.zeros(rows.size)
            for _ in range(max_iter):
                if not active.any():
                    break
                with np.errstate(divide="ignore", invalid="ignore"):
                    xn = (lo * e_hi - hi * e_lo) / (e_hi - e_lo)
                xn = np.where(np.isfinite(xn) & (xn > lo) & (xn < hi), xn, 0.5 * (lo + hi))
                en = E(xn, rows)[0]
                same_lo = np.sign(en) == np.sign(e_lo)
                lo_new = np.where(same_lo, xn, lo)
                hi_new = np.where(same_lo, hi, xn)
                e_lo_new = np.where(same_lo, en, np.where(side == -1, e_lo / 2, e_lo))  # Illinois
                e_hi_new = np.where(same_lo, np.where(side == 1, e_hi / 2, e_hi), en)
                side = np.where(same_lo, 1, -1)
                conv = (np.abs(xn - x) <= tol * (1 + np.abs(xn))) | (en == 0) | (hi_new - lo_new <= 1e-15)
                x = np.where(active, xn, x)
                lo, hi = np.where(active, lo_new, lo), np.where(active, hi_new, hi)
                e_lo, e_hi = np.where(active, e_lo_new, e_lo), np.where(active, e_hi_new, e_hi)
                active &= ~conv
            return x

        span = m.contact_range[col] * (1 - 1e-9)
        # scan the range for sign changes of the moment; where there are several balances keep the one
        # where the tendons' potential sum T g (span lengths only) is lowest: the stable state
        everyone = np.arange(B)

        def scan(rows, grid):
            Es = np.stack([E(grid[:, q], rows)[0] for q in range(grid.shape[1])], axis=1)
            return np.isfinite(Es[:, :-1]) & np.isfinite(Es[:, 1:]) & (Es[:, :-1] * Es[:, 1:] <= 0) & (
                (Es[:, :-1] != 0) | (Es[:, 1:] != 0))

        sel = np.flatnonzero(X[:, col])
        x = _lowest_minimum(m.joint_shapes[col], hy[sel, col], T[:, sel], span, scan, falsi)
        ok = np.isfinite(x)
        solvable[:, col] = ok
        x = np.where(ok, x, 0.0)
        _, Ft, Nt, r_cb = E(x, everyone)
        phi[:, col] = np.where(ok, x, np.nan)
        f_cb[:, col, :] = -Ft
        Mc = -(Nt - np.cross(r_cb, Ft))
        Mc[:, 0] = 0.0  # what the root imposed
        M_cb[:, col, :] = Mc
    return (phi.reshape(batch + (n,)), f_cb.reshape(batch + (n, 3)), M_cb.reshape(batch + (n, 3)),
            solvable.reshape(batch + (n,)))


def recursion(manipulator, tensions):
    """The paper's tip-to-base recursion (Eqs. 1-12), vectorised over the batch.

    For each disk i from the distal one down, the loads from the disk above
    (Eqs. 3, 4 corrected, 6, 9, 10) are known; Eq. (12)
    ``alpha sin(phi_i/2) + beta cos(phi_i/2) + delta = 0`` gives phi_i, and
    Eqs. (7), (8), (11) the bottom contact force and moment.

    Parameters
    ----------
    manipulator : Manipulator
    tensions : array_like, shape (..., n_tendons)
        N, assumed valid.

    Returns
    -------
    joint_angles : ndarray, shape (..., n_joints)
        rad.
    forces, moments : ndarray, shape (..., n_joints, 3)
        Contact force (N) and pure moment (N m) on disk k from disk k-1, in
        disk k's paper frame.
    solvable : ndarray of bool, shape (..., n_joints)
        Whether ``|delta| <= sqrt(alpha^2 + beta^2)`` held at each joint.
    """
    T = np.asarray(tensions, dtype=float)
    batch = T.shape[:-1]
    n = manipulator.n_joints
    X = manipulator.crossing
    th = manipulator.joint_orientations
    r = manipulator.curve_radii
    L = manipulator.disk_lengths
    tau = manipulator.tendon_angles
    d = manipulator.tendon_offsets
    phi = np.empty(batch + (n,))
    f_cb = np.empty(batch + (n, 3))
    M_cb = np.empty(batch + (n, 3))
    solvable = np.ones(batch + (n,), dtype=bool)
    for i in range(n, 0, -1):  # disk i, bottom joint i at column i-1
        col = i - 1
        Li, ri = L[i], r[col]
        F = np.zeros(batch + (3,))
        N = np.zeros(batch + (3,))
        if i < n:  # loads from the disk above through joint i+1
            dth = th[i] - th[col]  # theta_{i+1,i}
            r1 = r[i]
            p1 = phi[..., i]
            s1, c1 = np.sin(p1 / 2), np.cos(p1 / 2)
            u_t = np.stack([s1 * np.sin(dth), -s1 * np.cos(dth), c1], axis=-1)  # Eq. (3) direction
            top = X[:, i]
            Ttop = T[..., top]
            # Eq. (4), corrected: the hole's height uses its offset perpendicular to joint i+1's axis
            tx = d[top] * np.cos(tau[top] - th[col])
            ty = d[top] * np.sin(tau[top] - th[col])
            yp = d[top] * np.sin(tau[top] - th[i])
            tz = np.sqrt(r1 * r1 - yp * yp) + Li / 2 - r1
            P = np.stack([Ttop @ tx, Ttop @ ty, Ttop @ tz], axis=-1)  # sum_j T_j r_tt,j
            Tsum = Ttop.sum(axis=-1)
            f_tt = Tsum[..., None] * u_t
            f_ct = _rz_rx(dth, p1, -f_cb[..., i, :])  # Eq. (9)
            M_ct = _rz_rx(dth, p1, -M_cb[..., i, :])  # Eq. (10)
            r_ct = np.stack([r1 * s1 * np.sin(dth), -r1 * s1 * np.cos(dth),
                             r1 * c1 + Li / 2 - r1], axis=-1)  # Eq. (6)
            F = f_tt + f_ct
            N = np.cross(P, u_t) + np.cross(r_ct, f_ct) + M_ct
        bot = X[:, col]
        Tbot = T[..., bot]
        bx = d[bot] * np.cos(tau[bot] - th[col])
        by = d[bot] * np.sin(tau[bot] - th[col])
        bz = -np.sqrt(ri * ri - by * by) + ri - Li / 2  # Eq. (2)
        Tb = Tbot.sum(axis=-1)
        Sy, Sz = Tbot @ by, Tbot @ bz
        # Eq. (12)
        alpha = ri * F[..., 2] + (Li / 2 - ri) * Tb + Sz
        beta = -ri * F[..., 1] - Sy
        delta = F[..., 1] * (ri - Li / 2) + N[..., 0]
        R = np.hypot(alpha, beta)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = -delta / R
        ok = np.abs(ratio) <= 1.0 + 1e-12
        solvable[..., col] = ok
        a = np.arcsin(np.clip(ratio, -1.0, 1.0))
        g = np.arctan2(beta, alpha)
        x1 = np.angle(np.exp(1j * (a - g)))
        x2 = np.angle(np.exp(1j * (np.pi - a - g)))
        # of the two roots, the one with cos(phi/2) > 0 is the stable equilibrium (|phi| < pi)
        half = np.where(np.cos(x1) >= np.cos(x2), x1, x2)
        phi[..., col] = 2 * half
        s, c = np.sin(half), np.cos(half)
        u_b = np.stack([np.zeros_like(s), -s, -c], axis=-1)  # Eq. (1) direction
        f_tb = Tb[..., None] * u_b
        f_cb[..., col, :] = -F - f_tb  # Eq. (11)
        Pb = np.stack([Tbot @ bx, Sy, Sz], axis=-1)
        r_cb = np.stack([np.zeros_like(s), -ri * s, -ri * c + ri - Li / 2], axis=-1)  # Eq. (5)
        M = -(np.cross(Pb, u_b) + np.cross(r_cb, f_cb[..., col, :]) + N)  # Eq. (8)
        M[..., 0] = 0.0  # (M_cb)_x = 0 is what Eq. (12) imposed
        M_cb[..., col, :] = M
    return phi, f_cb, M_cb, solvable


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """The static equilibrium of a manipulator under tensions (and loads), batch-first.

    Attributes
    ----------
    manipulator : Manipulator
    tensions : ndarray, shape (..., n_tendons)
        N, as given (NaN in flagged rows; the given ones are in ``input_tensions``).
    joint_angles : ndarray, shape (..., n_joints)
        rad, right-handed about each joint's rolling axis (NaN in flagged rows).
    status : ndarray of int8, shape (...)
        0 where the row is valid; otherwise a :class:`vnlkit.Status` code.
    method : str
        ``"closed_form"``, ``"recursion"`` or ``"loaded"``.
    converged, iterations, residual :
        Solver information: all True / 0 / 0.0 for the load-free direct
        methods; for loaded solves see :func:`vnlkit.solve`.

    The heavy outputs (:attr:`disk_poses`, :attr:`contact_forces`, ...) are
    computed when first read; so are the trust checks (:attr:`clearance`,
    :attr:`collides`, :attr:`contact_normal_forces`, :attr:`contact_separates`,
    :attr:`required_contact_friction`, :attr:`feasible`).

    A flagged row (``status != 0``) holds NaN in every float output and
    False in every bool output; ``converged``, ``iterations`` and
    ``residual`` describe the solver's attempt and keep their values
    (``docs/conventions.md``).
    """

    manipulator: object
    tensions: np.ndarray
    joint_angles: np.ndarray
    status: np.ndarray
    method: str = "closed_form"
    loads: object = None
    converged: np.ndarray | bool = True
    iterations: np.ndarray | int = 0
    residual: np.ndarray | float = 0.0
    _contacts: object = field(default=None, repr=False)
    input_tensions: np.ndarray | None = field(default=None, repr=False)
    _extra: dict | None = field(default=None, repr=False)  # friction: span tensions, coefficients, sliding

    def __repr__(self) -> str:
        m = self.manipulator
        shape = self.status.shape
        if shape:
            head = f"batch {shape}, {int(np.count_nonzero(self.status == 0))} of {self.status.size} rows valid"
        else:
            head = "valid" if self.valid else f"invalid ({STATUS_MESSAGES.get(int(self.status), self.status)})"
            if self.valid:
                head += ", joint angles (deg) " + np.array2string(np.degrees(self.joint_angles), precision=3)
        extra = ""
        if self.method == "loaded":
            extra = f", converged {np.all(self.converged)}, residual <= {np.nanmax(self.residual):.1e} N m"
        return f"Equilibrium({m.name or 'manipulator'}, {self.method}, {head}{extra})"

    @property
    def valid(self) -> np.ndarray:
        """``(...)`` bool: the row's inputs were good and its answer is trustworthy."""
        return self.status == Status.OK

    @property
    def shape(self) -> tuple:
        """The batch shape."""
        return self.status.shape

    @cached_property
    def in_contact_range(self) -> np.ndarray:
        """``(..., n_joints)`` bool: ``|phi_k| <=`` the joint's contact-range bound."""
        with np.errstate(invalid="ignore"):
            return np.abs(self.joint_angles) <= self.manipulator.contact_range

    @cached_property
    def tip_pose(self) -> np.ndarray:
        """``world_T_tip``, ``(..., 4, 4)``, m."""
        return self._nan_flagged(kin.tip_pose(self.manipulator, self.joint_angles))

    @cached_property
    def disk_poses(self) -> np.ndarray:
        """``world_T_disk`` for every disk, ``(..., n_disks, 4, 4)``, m."""
        return self._nan_flagged(kin.disk_poses(self.manipulator, self.joint_angles))

    def _contact(self):
        if self._contacts is None:
            return contact_loads(self.manipulator, self.tensions, self.joint_angles)
        if callable(self._contacts):
            return self._contacts()
        return self._contacts

    @cached_property
    def contact_forces(self) -> np.ndarray:
        """``(..., n_joints, 3)`` N: force on disk k from disk k-1, in disk k's paper frame."""
        return self._nan_flagged(self._contact()[0])

    @cached_property
    def contact_moments(self) -> np.ndarray:
        """``(..., n_joints, 3)`` N m: pure contact moment on disk k, about the contact line's centre."""
        return self._nan_flagged(self._contact()[1])

    @cached_property
    def hole_positions(self) -> np.ndarray:
        """World positions of the hole exits, ``(..., n_tendons, n_joints, 2, 3)``; see :func:`vnlkit.hole_positions`."""
        return self._nan_flagged(kin.hole_positions(self.manipulator, self.joint_angles))

    @cached_property
    def tendon_lengths(self) -> np.ndarray:
        """``(..., n_tendons)`` m, base bottom face to knot."""
        return self._nan_flagged(kin.tendon_lengths(self.manipulator, self.joint_angles))

    @cached_property
    def tendon_length_changes(self) -> np.ndarray:
        """``(..., n_tendons)`` m, relative to straight; negative when pulled in."""
        return self._nan_flagged(kin.tendon_length_changes(self.manipulator, self.joint_angles))

    @cached_property
    def span_tensions(self) -> np.ndarray:
        """``(..., n_tendons, n_joints)`` N: tendon j's tension in its span at joint k (0 where it does not cross).

        Without friction every span carries the tendon's tension; with it, the
        capstan losses from the actuator (docs/model.md, section 8).
        """
        if self._extra is not None and "span_tensions" in self._extra:
            return self._extra["span_tensions"]
        return np.where(self.manipulator.crossing, np.asarray(self.tensions, float)[..., None], 0.0)

    @property
    def friction(self):
        """``(n_tendons,)`` capstan coefficients used, or None for a frictionless solve."""
        return None if self._extra is None else self._extra.get("friction")

    @property
    def slip(self):
        """:func:`vnlkit.solve_path` only: ``(n_steps, n_tendons, n_joints, 2)`` int8 state of every hole edge
        (lower, upper) of every joint: +1 sliding toward the actuator, -1 away, 0 stuck."""
        return self._path_info("slip")

    @property
    def actuator_work(self):
        """:func:`vnlkit.solve_path` only: ``(n_steps,)`` J, the actuators' work from the start (cumulative)."""
        return self._path_info("actuator_work")

    @property
    def dissipation(self):
        """:func:`vnlkit.solve_path` only: ``(n_steps,)`` J, the friction work at the holes (cumulative)."""
        return self._path_info("dissipation")

    def _path_info(self, name):
        if self._extra is None or "path" not in self._extra:
            raise AttributeError(f"`{name}` belongs to vnlkit.solve_path results")
        return getattr(self._extra["path"], name)

    @property
    def sliding(self):
        """``(..., n_tendons)`` sliding direction of every tendon (+1 toward its actuator, -1 away), or None."""
        return None if self._extra is None else self._extra.get("sliding")

    @cached_property
    def _stability(self):
        from ._loads import is_zero, stability

        loads = None if self.loads is None or is_zero(self.loads) else self.loads
        return stability(self.manipulator, np.nan_to_num(self.tensions), self.joint_angles, loads)

    @property
    def stable(self) -> np.ndarray:
        """``(...)`` bool: the Hessian of the total potential is positive definite (a stable equilibrium)."""
        return self._stability[0]

    @property
    def min_eigenvalue(self) -> np.ndarray:
        """``(...)`` N m/rad: the Hessian's smallest eigenvalue (symmetric part, see :mod:`vnlkit.loads`)."""
        return self._stability[1]

    # -------------------------------------------------------------- trust: collision and contact feasibility
    @cached_property
    def _collision(self):
        from ._feasibility import collision

        return collision(self.manipulator, np.where(self.valid[..., None], self.joint_angles, np.nan))

    @property
    def clearance(self) -> np.ndarray:
        """``(...)`` m: smallest distance between the solids of non-adjacent disks (``<= 0``: minus the depth of the
        deepest overlap; ``inf`` without such pairs; NaN in flagged rows).  See :mod:`vnlkit._feasibility`."""
        return self._collision[0]

    @property
    def collides(self) -> np.ndarray:
        """``(...)`` bool: two non-adjacent disks overlap or touch (``clearance <= 0``)."""
        return self._collision[1]

    @cached_property
    def _contact_split(self):
        from ._feasibility import contact_feasibility

        return contact_feasibility(self.manipulator, self.contact_forces, self.joint_angles)

    @property
    def contact_normal_forces(self) -> np.ndarray:
        """``(..., n_joints)`` N: contact force on disk k along the faces' common normal (positive: compression)."""
        return self._contact_split[0]

    @property
    def contact_tangential_forces(self) -> np.ndarray:
        """``(..., n_joints)`` N: in-plane tangential contact force, along ``x cross n`` of disk k's paper frame."""
        return self._contact_split[1]

    @property
    def contact_separates(self) -> np.ndarray:
        """``(..., n_joints)`` bool: the contact would have to pull (negative normal force): the disks lift off."""
        with np.errstate(invalid="ignore"):
            return self._contact_split[0] < 0

    @property
    def required_contact_friction(self) -> np.ndarray:
        """``(..., n_joints)``: ``|tangential| / normal``, the friction coefficient needed to roll without slip
        (``inf`` where the contact separates, NaN in flagged rows)."""
        return self._contact_split[2]

    @property
    def feasible(self) -> np.ndarray:
        """``(...)`` bool: valid, every joint in its contact range, no self-collision, no contact separating."""
        return (self.valid & self.in_contact_range.all(axis=-1) & ~self.collides
                & ~self.contact_separates.any(axis=-1))

    def _nan_flagged(self, arr):
        """``arr`` (batch axes first) with NaN in the flagged rows (the rule of docs/conventions.md)."""
        bad = self.status != Status.OK
        if np.any(bad):
            arr = np.array(arr, dtype=float)
            arr[bad] = np.nan
        return arr

    def _flag_rows(self) -> None:
        """The flagged-row rule (docs/conventions.md): a row whose status is not OK holds NaN in every float
        output; its given tensions stay in ``input_tensions``."""
        bad = self.status != Status.OK
        if not np.any(bad):
            return
        phi = self.joint_angles
        if phi.flags.writeable:
            phi[bad] = np.nan  # in place: a lazy output's closure (the loaded contacts) shares the array
        else:
            phi = np.array(phi, dtype=float)
            phi[bad] = np.nan
            object.__setattr__(self, "joint_angles", phi)
        T = np.array(self.tensions, dtype=float)  # a copy: it may be the caller's array
        T[bad] = np.nan
        object.__setattr__(self, "tensions", T)
        for key in ("tip_pose",):
            if key in self.__dict__:
                arr = np.array(self.__dict__[key], dtype=float)
                arr[bad] = np.nan
                self.__dict__[key] = arr
        if isinstance(self._contacts, tuple):
            f, M = (np.array(a, dtype=float) for a in self._contacts)
            f[bad] = np.nan
            M[bad] = np.nan
            object.__setattr__(self, "_contacts", (f, M))

    def errors(self) -> list[tuple[tuple, str]]:
        """``[(index, message), ...]`` for every rejected row of the batch."""
        out = []
        for idx in zip(*np.nonzero(self.status)) if self.status.ndim else ([()] if self.status else []):
            code = int(self.status[idx])
            if code in (Status.NONFINITE_TENSION, Status.NEGATIVE_TENSION, Status.SLACK_JOINT,
                        Status.TENSION_OUT_OF_RANGE):
                raw = self.tensions if self.input_tensions is None else self.input_tensions
                msg = describe_row(self.manipulator, raw[idx], code)
            else:
                msg = STATUS_MESSAGES.get(code, f"status {code}")
            out.append((tuple(int(i) for i in idx), msg))
        return out

    def _repr_html_(self) -> str:
        """Notebook display: status, joint angles and tip position per row (see :mod:`vnlkit._display`)."""
        from ._display import result_html

        return result_html(self)


def solve(manipulator, tensions, *, loads=None, method: str = "auto", kernel: str = "auto",
          friction=None, sliding=None, **options) -> Equilibrium:
    """Static equilibrium of a manipulator under tendon tensions (and optional external loads).

    Parameters
    ----------
    manipulator : Manipulator or str
        A manipulator, or anything :func:`vnlkit.load` accepts.
    tensions : array_like, shape (..., n_tendons)
        N, in the manipulator's tendon order, each >= 0.
    loads : Loads, optional
        External loads (gravity, tip force and moment, point forces).  By
        default the manipulator file's ``[loads]`` table, if it had one;
        ``vnlkit.Loads()`` forces none.
    method : {"auto", "closed_form", "recursion", "loaded"}
        Without loads ``"auto"`` is the closed form; ``"recursion"`` runs the
        paper's tip-to-base recursion instead (same angles to 1e-12 rad).
        With non-zero loads the coupled Newton solver is used.
    kernel : {"auto", "numba", "numpy"}
        The compiled kernels (optional extra ``fast``; ``"auto"`` uses them
        when numba is installed) or the numpy paths, for the closed form and
        the loaded solver.  Both give the same numbers to 1e-12; numpy starts
        faster (no compilation or cache load), numba runs faster.
    friction : float or array_like, shape (n_tendons,), optional
        The capstan coefficient of every tendon at its hole edges; overrides the
        manipulator's ``tendon_friction`` (a file's ``friction``).  Zero (or none
        given anywhere) is the frictionless model, exactly.
    sliding : array_like, shape (..., n_tendons), optional
        With friction: the branch, per tendon +1 (sliding toward its actuator,
        ``t_jk = T_j exp(-mu_j beta_jk)``) or -1 (away, ``exp(+mu_j beta_jk)``).
        ``None``: each tendon's direction from the sign of its frictionless
        length change (monotone loading from straight).  ``.span_tensions``
        gives the tensions along every tendon (docs/model.md, section 8).
    **options
        Options of the loaded solver (``tol``, ``max_iter``, ``ramp_steps``).

    Returns
    -------
    Equilibrium
        ``.joint_angles`` ``(..., n_joints)`` rad, ``.tip_pose`` ``(..., 4, 4)``,
        ``.contact_forces`` / ``.contact_moments`` ``(..., n_joints, 3)``,
        ``.disk_poses`` ``(..., n_disks, 4, 4)``, ``.status`` / ``.valid``.

    Raises
    ------
    ShapeError
        The last axis of ``tensions`` is not ``n_tendons`` long.
    TensionError
        A single row (1-D tensions) is negative, non-finite or leaves a joint
        slack.  In a batch such rows are flagged in ``.status`` instead.

    Examples
    --------
    >>> import vnlkit
    >>> res = vnlkit.solve("paper-1", [2.0, 1.0])
    >>> np.round(np.degrees(res.joint_angles[:3]), 2)
    array([-26.93, -26.93, -26.93])
    >>> batch = vnlkit.solve("paper-1", [[2.0, 1.0], [1.0, 1.0], [-1.0, 1.0]])
    >>> batch.status.tolist(), batch.tip_pose.shape
    ([0, 0, 2], (3, 4, 4))
    """
    m = manipulator if type(manipulator) is Manipulator else _io.load(manipulator)
    if friction is not None or m.tendon_friction is not None:
        from . import _friction

        mu = _friction.friction_coefficients(m, friction)
        if mu is not None:
            return _friction.solve_friction(m, tensions, mu, sliding, loads=loads, method=method, kernel=kernel,
                                            **options)
    if loads is None:
        loads = m.loads
    no_load = loads is None or _loads.is_zero(loads)
    if kernel not in ("auto", "numba", "numpy"):
        raise ValueError(f"Expected `kernel` to be one of 'auto', 'numba', 'numpy', got {kernel!r}")
    if kernel == "numba" and not _kernels.AVAILABLE:
        raise ImportError("kernel='numba' needs numba: pip install 'vnlkit[fast]'")
    if (method in ("auto", "closed_form") and no_load and not options and kernel != "numpy"
            and _kernels.AVAILABLE and m.equal_circles):
        return _solve_kernel(m, tensions, loads)
    from . import _kernels_faces

    if (method in ("auto", "closed_form") and no_load and not options and kernel != "numpy"
            and _kernels.AVAILABLE and _kernels_faces.supported(m)):  # general faces, compiled
        return _kernels_faces.solve(m, tensions, loads)
    raw = as_real_array(tensions, "tensions")
    T, status = check_tensions(m, raw)
    raise_for_single(m, raw, T, status)
    if method not in ("auto", "closed_form", "recursion", "loaded"):
        raise ValueError(f"Expected `method` to be one of 'auto', 'closed_form', 'recursion', 'loaded', got {method!r}")
    if method in ("closed_form", "recursion") and not no_load:
        raise ValueError(f"method={method!r} is load-free (the paper's model); with loads use 'auto' or 'loaded', "
                         f"or pass loads=vnlkit.Loads() to solve without them")
    if method == "loaded" or (method == "auto" and not no_load):
        result = _loads.solve_loaded(m, T, status, loads, kernel=kernel, **options)
    elif options:
        raise TypeError(f"options {sorted(options)} apply only to loaded solves")
    elif method == "recursion" and not m.equal_circles:
        phi, f, M, solvable = general_recursion(m, T)
        status = status.copy()
        status[(status == 0) & ~solvable.all(axis=-1)] = Status.OUT_OF_CONTACT_RANGE
        result = Equilibrium(m, T, phi, status, method="recursion", loads=loads, _contacts=(f, M))
    elif method == "recursion":
        phi, f, M, solvable = recursion(m, T)
        status = status.copy()
        status[(status == 0) & ~solvable.all(axis=-1)] = Status.NOT_SOLVABLE
        result = Equilibrium(m, T, phi, status, method="recursion", loads=loads, _contacts=(f, M))
    elif not m.equal_circles:
        phi, in_range = decoupled_angles(m, T, kernel=kernel)
        status = status.copy()
        status[(status == 0) & ~in_range] = Status.OUT_OF_CONTACT_RANGE
        result = Equilibrium(m, T, phi, status, method="decoupled", loads=loads)
    else:
        phi = closed_form_angles(m, T, kernel="numpy")
        # tensions so small (subnormal) that a joint's sums underflow to 0: slack, as the compiled kernel says
        status = np.where((status == 0) & ~np.isfinite(phi).all(axis=-1), np.int8(Status.SLACK_JOINT), status)
        status = np.asarray(status, dtype=np.int8)
        if raw.ndim == 1 and status != 0:
            raise TensionError(describe_row(m, raw, int(status)))
        result = Equilibrium(m, T, phi, status, method="closed_form", loads=loads)
    if result.method not in ("closed_form", "decoupled"):
        # (the load-free closed form never leaves the range: r|sin(phi/2)| <= max|y| < d < c, see the docs)
        with np.errstate(invalid="ignore"):
            out_of_range = ~(np.abs(result.joint_angles) <= m.contact_range).all(axis=-1)
        st = result.status
        st[(st == 0) & out_of_range] = Status.OUT_OF_CONTACT_RANGE
    if np.any(result.status != 0):
        object.__setattr__(result, "input_tensions", raw)
    result._flag_rows()
    return result


def _solve_kernel(m, tensions, loads) -> Equilibrium:
    """The closed form through the compiled kernel: angles, tip pose and status in one pass."""
    raw = as_real_array(tensions, "tensions")
    n_t = m.n_tendons
    if raw.ndim == 0 or raw.shape[-1] != n_t:
        check_tensions(m, raw)  # raises the ShapeError
    batch = raw.shape[:-1]
    T2 = np.ascontiguousarray(raw.reshape(-1, n_t))
    phi, pose, status, bad = _kernels.closed_form_batch(m, T2)
    T = raw
    if bad:
        if not batch:
            raise TensionError(describe_row(m, raw, int(status[0])))
        T = raw.copy()
        T[status.reshape(batch) != 0] = np.nan
    # a plain instance dict (fields without a value here take the dataclass defaults): the hot path of
    # single calls, where building the frozen dataclass field by field would cost as much as the solve
    res = object.__new__(Equilibrium)
    res.__dict__.update(manipulator=m, tensions=T, joint_angles=phi.reshape(batch + (m.n_joints,)),
                        status=status.reshape(batch), method="closed_form", loads=loads,
                        input_tensions=raw if bad else None, tip_pose=pose.reshape(batch + (4, 4)))
    if bad:
        res._flag_rows()
    return res
