"""Static equilibrium under tendon tensions: closed form and the paper's recursion.

Two independent implementations of the same model:

* :func:`closed_form_angles` -- virtual work.  Frictionless tendons at fixed
  tensions and rolling without slip are conservative, so the equilibrium makes
  ``V = sum_j T_j l_j`` stationary; the joints decouple and each has

  .. math:: \\tan\\frac{\\phi_k}{2} = -\\frac{\\sum_j T_j y_{jk}}{\\sum_j T_j \\sqrt{r_k^2 - y_{jk}^2}}

* :func:`recursion` -- the paper's tip-to-base force and moment balance of
  every disk (Eqs. 1-12, with Eq. 4 corrected as in NOTES.md), which also gives
  the contact force and pure contact moment at every joint.

This module is the load-free model only: arrays in, arrays out.  The result
type is :class:`vnlkit.Equilibrium` (``_equilibrium``), the loaded solver is
``_loaded``, and :func:`vnlkit.solve` (``_solve``) chooses among them.

Contact loads (both paths) are those exerted on disk k by disk k-1 at joint k,
in the paper's frame of disk k: origin at the disk's mid-length on its axis,
z along the axis, x along joint k's rolling axis.  The moment is the pure
moment about the centre of the contact line; its x component is zero.
"""

from __future__ import annotations

import numpy as np

from . import _kernels, _kernels_faces
from ._errors import ShapeError
from ._faces import SCAN_POINTS as _SCAN

__all__ = ["closed_form_angles", "decoupled_angles", "recursion", "general_recursion", "contact_loads",
           "span_forces"]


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
    if T.ndim == 0 or T.shape[-1] != manipulator.n_tendons:
        raise ShapeError(f"Expected `tensions` to have shape (..., {manipulator.n_tendons}), got {T.shape}")
    T2 = np.ascontiguousarray(T.reshape(-1, T.shape[-1]))
    if kernel != "numpy" and _kernels.AVAILABLE:
        phi = _kernels.closed_form_batch(manipulator, T2)[0]
    else:  # numpy, in cache-sized chunks of rows (vnlkit._batch_numpy)
        from . import _batch_numpy

        phi = _batch_numpy.closed_form_batch(manipulator, T2, pose=False)[0]
    return phi.reshape(T.shape[:-1] + (manipulator.n_joints,))


def _joint_moment(js, y, T, phi):
    """Joint moment ``F = sum_j T_j dg_j/dphi`` and stiffness ``sum_j T_j d2g_j/dphi2`` at one joint, ``(B,)``."""
    _, g1, g2 = js.spans(y, phi)
    return np.einsum("bj,bj->b", T, g1), np.einsum("bj,bj->b", T, g2)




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
    X = manipulator.crossing
    hx, _ = _frames(manipulator)
    Tb = T @ X.astype(float)  # (..., n): the tension across joint k
    Px = T @ np.where(X, hx, 0.0)  # (..., n): sum_j T_j x_jk, the holes' offsets along the rolling axis
    s, c = np.sin(phi / 2), np.cos(phi / 2)
    zero = np.zeros_like(s)
    # Eq. (1): every span at joint k pulls disk k along u = (0, -sin(phi/2), -cos(phi/2))
    forces = np.stack([zero, Tb * s, Tb * c], axis=-1)
    # Eqs. (2), (5): M = -sum_j T_j (r_tb,j - r_cb) x u.  The y, z parts of both points lie in the joint's plane
    # with u, so they make moments along x only, which the joint's balance makes zero; the holes' x offsets
    # give M = -(Px, 0, 0) x u = (0, Px u_z, -Px u_y)
    moments = np.stack([zero, -Px * c, Px * s], axis=-1)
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
    f, r_tb, _ = span_forces(manipulator, phi)
    fT = T[..., :, None, None] * f  # (..., m, n, 3), in the joint's y-z plane (x = 0)
    forces = -fT.sum(axis=-3)
    # -sum_j (r_tb - r_cb) x f: as for circles only the arms' x parts (the holes' offsets along the rolling
    # axis; the contact point has none) make moments off the x axis, the x moment being zero by the balance
    ax = r_tb[..., 0]
    zero = np.zeros(forces.shape[:-1])
    moments = np.stack([zero, (ax * fT[..., 2]).sum(axis=-2), -(ax * fT[..., 1]).sum(axis=-2)], axis=-1)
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
            # an end of the cell that is a balance is the root (the secant step would land on it, be refused as
            # outside the open cell and give the midpoint, which the first step test then took for converged:
            # equal tensions on a symmetric pair balance exactly at the scan's middle point, phi = 0)
            x = np.where(e_lo == 0, lo, np.where(e_hi == 0, hi, np.nan))
            active = np.isnan(x)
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
