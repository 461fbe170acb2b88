"""Tendon friction: capstan losses at the hole edges, the sliding branches, and quasi-static paths.

A tendon runs parallel to the axis inside each disk and straight across each
gap, so it bends only at the edges of its holes: leaving disk k-1 (the *lower*
edge of joint k) and entering disk k (the *upper* edge).  At an edge where it
turns by ``b`` the capstan law bounds the ratio of the tensions on either side:

.. math:: e^{-\\mu b} \\le t_{\\text{distal}} / t_{\\text{proximal}} \\le e^{\\mu b}

and where the tendon slides it sits at the bound, the tension falling in the
direction of sliding.  The two edges of one disk's hole slide together (the
piece between them keeps its length), so each disk i < end disk is one capstan
of turn ``b_ji = a_U(joint i) + a_L(joint i+1)``; the span of tendon j at joint
k carries

.. math:: t_{jk} = T_j \\exp\\Big(\\sum_{i<k} \\ell_{ji}\\Big), \\qquad |\\ell_{ji}| \\le \\mu_j b_{ji}

(``T_j`` the actuator tension).  Everything above joint k is loaded by the
span-k tensions and the contact only (the edge forces are internal to it), so
joint k balances ``sum_j t_jk dg_jk/dphi_k = Q_k``.  On a *sliding branch*
(every edge of tendon j sliding one way, ``s_j = +1`` toward its actuator)
``t_jk = T_j exp(-s_j mu_j beta_jk)``, ``beta_jk`` the turn between the actuator
and the span.  Derivations and checks: docs/model.md, section 8.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _faces, _kernels_friction, _loads
from ._equilibrium import Equilibrium
from ._errors import ShapeError, SolveError, TensionError, as_real_array
from ._frictionless import solve_frictionless
from ._statics import span_forces
from ._tensions import Status, check_tensions, describe_row, raise_for_single

__all__ = ["edge_turns", "span_turns", "branch_span_tensions", "solve_friction", "solve_path",
           "friction_coefficients"]


def friction_coefficients(manipulator, friction=None):
    """The capstan coefficient of every tendon, ``(n_tendons,)``, or None when there is no friction.

    ``friction`` (a number, or one per tendon) overrides the manipulator's
    ``tendon_friction``; zero everywhere counts as no friction.
    """
    m = manipulator
    if type(friction) is float and friction >= 0.0 and friction < np.inf:  # the common case, quickly
        return np.full(m.n_tendons, friction) if friction > 0 else None
    if friction is None:
        mu = m.tendon_friction
        if mu is None:
            return None
    else:
        mu = np.asarray(friction, dtype=float)
        if mu.ndim == 0:
            mu = np.full(m.n_tendons, float(mu))
        if mu.shape != (m.n_tendons,):
            raise ShapeError(f"Expected `friction` to be a number or have shape ({m.n_tendons},) (one per tendon), "
                             f"got {mu.shape}")
        bad = np.flatnonzero(~(np.isfinite(mu) & (mu >= 0)))
        if bad.size:
            raise SolveError(f"friction[{bad[0]}]: must be non-negative and finite, got {mu[bad[0]]}")
    mu = np.asarray(mu, dtype=float)
    return mu if np.any(mu > 0) else None


# ------------------------------------------------------------------------------------------- geometry
def _plane_spans(manipulator, phi):
    """Span vectors in each joint's plane: ``v`` (lower hole -> upper hole) and ``w`` (upper hole from the
    contact, in the lower apex frame), ``(..., n_tendons, n_joints, 2)`` each; zero where a tendon does not cross."""
    m = manipulator
    y = m.lateral_offsets
    depth = m.face_depths
    shape = phi.shape[:-1] + (m.n_tendons, m.n_joints, 2)
    v = np.zeros(shape)
    w = np.zeros(shape)
    for k, js in enumerate(m.joint_shapes):
        sel = np.flatnonzero(m.crossing[:, k])
        pk = phi[..., k]
        # (a zero-length span, the holes meeting at the contact, lies along its limit direction -(w + J dc))
        (v0, v1), (w0, w1), *_ = js.span_vectors(y[sel, k], depth[sel, k, 0], depth[sel, k, 1], pk)
        v[..., sel, k, 0], v[..., sel, k, 1] = v0, v1
        w[..., sel, k, 0], w[..., sel, k, 1] = w0, w1
    return v, w


def edge_turns(manipulator, joint_angles):
    """Turn of every tendon at both hole edges of every joint it crosses, and its rate.

    In joint k's plane the lower disk's axis is ``(0, 1)``, the upper one's
    ``R(phi) (0, 1)`` and the span runs along ``v``, at the signed angle
    ``theta = atan2(-v_y, v_z)`` from the lower axis.  Leaving disk k-1 the
    tendon turns by ``|theta|`` (the *lower* edge), entering disk k by
    ``|phi - theta|`` (the *upper* edge).  Since the upper disk turns about
    the contact line, ``dv/dphi = J w`` and ``dtheta/dphi = v.w / |v|^2``.
    Two equal circles: ``theta = phi/2``, both turns ``|phi|/2``.

    Parameters
    ----------
    manipulator : Manipulator
    joint_angles : array_like, shape (..., n_joints)
        rad.

    Returns
    -------
    turns, rates : ndarray, shape (..., n_tendons, n_joints, 2)
        rad and rad/rad (``d turn / d phi_k``); ``[..., 0]`` the lower edge,
        ``[..., 1]`` the upper one; zero where a tendon does not cross.

    Examples
    --------
    >>> import vnlkit
    >>> A, _ = vnlkit.edge_turns(vnlkit.load("paper-1"), np.full(9, 0.2))
    >>> A[0, :2].tolist()          # two equal circles: |phi|/2 at both edges
    [[0.1, 0.1], [0.1, 0.1]]
    """
    m = manipulator
    phi = np.asarray(joint_angles, dtype=float)
    X = m.crossing
    if m.equal_circles:
        half = np.broadcast_to((np.abs(phi) / 2)[..., None, :, None], phi.shape[:-1] + X.shape + (2,))
        rate = np.broadcast_to((np.sign(phi) / 2)[..., None, :, None], half.shape)
        return half * X[..., None], rate * X[..., None]
    v, w = _plane_spans(m, phi)
    th = np.arctan2(-v[..., 0], v[..., 1])
    g2 = np.sum(v * v, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        dth = np.where(g2 > 0, np.sum(v * w, axis=-1) / np.where(g2 > 0, g2, 1.0), 0.5)
    up = phi[..., None, :] - th
    turns = np.stack([np.abs(th), np.abs(up)], axis=-1) * X[..., None]
    rates = np.stack([np.sign(th) * dth, np.sign(up) * (1.0 - dth)], axis=-1) * X[..., None]
    return turns, rates


def span_turns(manipulator, joint_angles):
    """``beta_jk``: the total turn of tendon j between its actuator and its span at joint k, ``(..., m, n)`` rad.

    The lower and upper edges of joints ``1 .. k-1`` and the lower edge of joint
    k (for equal circles ``sum_{i<k} |phi_i| + |phi_k|/2``); zero where the
    tendon does not cross.
    """
    A, _ = edge_turns(manipulator, joint_angles)
    return _beta(A) * manipulator.crossing


def _beta(A):
    whole = A[..., 0] + A[..., 1]
    return np.cumsum(whole, axis=-1) - A[..., 1]


def _disk_turns(A, dA):
    """Capstan of disk i (0..n-1) per tendon: its turn ``b`` ``(..., m, n)`` and the rates ``db/dphi_{i-1}``
    (its bottom edge, joint i) and ``db/dphi_i`` (its top edge, joint i+1)."""
    b = A[..., 0].copy()
    b[..., 1:] += A[..., :-1, 1]
    d_bottom = np.zeros_like(b)
    d_bottom[..., 1:] = dA[..., :-1, 1]
    return b, d_bottom, dA[..., 0]


def branch_span_tensions(manipulator, tensions, joint_angles, friction, sliding):
    """Span tensions on a sliding branch, ``t_jk = T_j exp(-s_j mu_j beta_jk)``, ``(..., m, n)`` N (0 off the tendon)."""
    m = manipulator
    T = np.asarray(tensions, dtype=float)
    mu = np.broadcast_to(np.asarray(friction, float), (m.n_tendons,))
    s = np.broadcast_to(np.asarray(sliding, float), T.shape)
    beta = span_turns(m, joint_angles)
    return np.where(m.crossing, T[..., None] * np.exp(-(s * mu)[..., None] * beta), 0.0)


# ---------------------------------------------------------------------------------------- the balance
def _span_balance(m, phi, loads):
    """Per-joint pieces shared by every residual: ``g'``, ``g''`` (..., m, n) and the loads' ``Q``, ``dQ/dphi``."""
    _, g1, g2 = _faces.span_terms(m, phi)
    if loads is None:
        return g1, g2, None, None
    Q, D, _, _ = _loads.generalized_forces(m, loads, phi)
    return g1, g2, Q, D


def _branch_residual(m, T, ms, phi, loads):
    """``G_k = sum_j t_jk g'_jk - Q_k`` on a sliding branch and its Jacobian, for rows ``(B, n)``.

    ``ms = s * mu`` ``(B, m)``.  ``dt_jk/dphi_l = -ms_j t_jk dbeta_jk/dphi_l``, with ``beta_jk`` depending on the
    angles of joints ``1..k`` (lower-triangular).
    """
    n = m.n_joints
    A, dA = edge_turns(m, phi)
    beta = _beta(A)
    t = np.where(m.crossing, T[..., None] * np.exp(-ms[..., None] * beta), 0.0)
    g1, g2, Q, D = _span_balance(m, phi, loads)
    G = np.einsum("bjk,bjk->bk", t, g1)
    c = -ms[..., None] * t * g1  # (B, m, n)
    J = np.einsum("bjk,bjl->bkl", c, dA[..., 0] + dA[..., 1]) * np.tri(n, n, -1, dtype=bool)
    J[:, np.arange(n), np.arange(n)] += np.einsum("bjk,bjk->bk", t, g2) + np.einsum("bjk,bjk->bk", c, dA[..., 0])
    if Q is not None:
        G = G - Q
        J = J - D
    return G, J, t


def _newton(fun, phi0, tol, max_iter=60, max_step=0.2, stall=1e3):
    """Damped Newton on ``G(phi) = 0`` per row: ``fun(rows, phi) -> (G, J)``; backtracking on ``max |G|``.

    ``G`` may have kinks (the turns' ``|.|``, the capstans' clipping): a row whose line search finds no
    decrease stops there, converged if its residual is within ``stall x tol`` (a root on a kink, where
    round-off leaves Newton hopping across it).  Returns ``phi, converged, iterations, residual``.

    Each iteration: ``dx`` solves ``J dx = -G`` (least squares where ``J`` is singular), scaled so that no
    component moves more than ``max_step``; trials ``x + lam dx`` with ``lam = 1, 1/4, 1/16, ...`` (12 of
    them) until ``max |G|`` falls -- or, for the full step in the first ``max_iter // 2`` iterations, stays
    below 10 times its value (crossing a kink); a row with no accepted trial is stuck.  The state of least
    residual visited is returned, converged if that residual is ``<= tol``, or ``<= stall x tol`` for a stuck
    row or one out of iterations.
    """
    phi = phi0.copy()
    B = phi.shape[0]
    rows = np.arange(B)
    G, J = fun(rows, phi)
    res = np.max(np.abs(G), axis=-1)
    iters = np.zeros(B, dtype=np.int64)
    tol = np.broadcast_to(tol, (B,))
    stuck = np.zeros(B, dtype=bool)
    best, best_res = phi.copy(), res.copy()
    for it in range(max_iter):
        todo = np.flatnonzero(np.isfinite(res) & (res > tol) & ~stuck)
        if not todo.size:
            break
        try:
            dx = -np.linalg.solve(J[todo], G[todo][..., None])[..., 0]
        except np.linalg.LinAlgError:
            dx = -np.stack([np.linalg.lstsq(J[r], G[r], rcond=None)[0] for r in todo])
        big = np.max(np.abs(dx), axis=-1, keepdims=True)
        dx *= np.minimum(1.0, max_step / np.maximum(big, 1e-300))
        lam = np.ones(todo.size)
        pending = np.arange(todo.size)
        for _ in range(12):
            x = phi[todo[pending]] + lam[pending, None] * dx[pending]
            Gn, Jn = fun(todo[pending], x)
            rn = np.max(np.abs(Gn), axis=-1)
            # non-monotone: a full step may raise the residual a little (crossing a kink) early on
            slack = 10.0 if it < max_iter // 2 else 1.0
            better = np.isfinite(rn) & ((rn < res[todo[pending]]) | ((lam[pending] == 1) & (rn < slack * res[todo[pending]])))
            acc = todo[pending[better]]
            phi[acc], G[acc], J[acc], res[acc] = x[better], Gn[better], Jn[better], rn[better]
            imp = acc[res[acc] < best_res[acc]]
            best[imp], best_res[imp] = phi[imp], res[imp]
            pending = pending[~better]
            if not pending.size:
                break
            lam[pending] /= 4
        stuck[todo[pending]] = True
        iters[todo] += 1
    return best, (best_res <= tol) | (best_res <= stall * tol) & (stuck | (iters >= max_iter)), iters, best_res


def _tol(T, m):
    return 1e-13 * np.maximum(np.nansum(np.abs(T), axis=-1), 1e-300) * float(np.max(m.tendon_offsets))


def solve_friction(m, tensions, friction, sliding=None, *, loads=None, method="auto", kernel="auto", tol=None,
                   max_iter: int = 60, **options):
    """The equilibrium on a sliding branch (see :func:`vnlkit.solve`'s ``friction`` and ``sliding``)."""
    if method not in ("auto", "loaded"):
        raise ValueError(f"method={method!r} is frictionless; with friction use method='auto'")
    if not (type(friction) is np.ndarray and friction.shape == (m.n_tendons,) and friction.dtype == float):
        friction = friction_coefficients(m, friction)  # (vnlkit.solve passes them checked)
    mu = friction
    if kernel not in ("auto", "numba", "numpy"):
        raise ValueError(f"Expected `kernel` to be one of 'auto', 'numba', 'numpy', got {kernel!r}")
    if loads is None:
        loads = m.loads
    use_loads = None if loads is None or _loads.is_zero(loads) else loads
    if use_loads is None and kernel != "numpy" and tol is None and not options and _kernels_friction.supported(m):
        return _solve_branch_kernel(m, tensions, mu, sliding, loads)
    raw = as_real_array(tensions, "tensions")
    T, status = check_tensions(m, raw)
    raise_for_single(m, raw, T, status)
    # the frictionless equilibrium: the starting point, and (sliding=None) the directions of monotone loading
    base = solve_frictionless(m, raw, loads=use_loads if use_loads is not None else _loads.Loads(), kernel=kernel,
                              **options)
    batch = T.shape[:-1]
    n, nt = m.n_joints, m.n_tendons
    T2 = T.reshape(-1, nt)
    status2 = np.asarray(base.status).reshape(-1).copy()
    ok = status2 == Status.OK
    if sliding is None:
        dl = np.nan_to_num(base.tendon_length_changes).reshape(-1, nt)
        s = np.where(dl <= 0, 1.0, -1.0)
    else:
        s = _sliding_array(sliding, T.shape)
    phi0 = np.nan_to_num(np.asarray(base.joint_angles).reshape(-1, n))
    Ts = np.where(ok[:, None], T2, 0.0)
    ms = s * mu
    tol_r = _tol(Ts, m) if tol is None else np.full(Ts.shape[0], float(tol))
    phi = phi0.copy()
    conv = ~ok
    iters = np.zeros(Ts.shape[0], dtype=np.int64)
    res = np.zeros(Ts.shape[0])
    # continuation in mu where the direct Newton step from the frictionless answer fails
    for steps in (1, 4, 16):
        rows = np.flatnonzero(~conv)
        if not rows.size:
            break
        x = phi0[rows].copy()
        good = np.ones(rows.size, dtype=bool)
        for q in range(1, steps + 1):
            frac = q / steps

            def fun(r, p, rows=rows, frac=frac):
                G, J, _ = _branch_residual(m, Ts[rows[r]], frac * ms[rows[r]], p, use_loads)
                return G, J

            x, c, it, rr = _newton(fun, x, tol_r[rows], max_iter=max_iter)
            iters[rows] += it
            good &= c
        done = good
        phi[rows[done]] = x[done]
        res[rows] = rr
        conv[rows[done]] = True
    failed = ok & ~conv
    status2[failed] = Status.NOT_CONVERGED
    if not batch and failed.any():
        raise SolveError(f"the friction solve did not converge (residual {float(res[0]):.3g} N m after "
                         f"{int(iters[0])} Newton iterations)")
    good = status2 == Status.OK
    phi[~good] = np.nan
    if use_loads is not None:
        # (without loads the span tensions are positive weights like the tensions: the balance keeps the contact
        # inside the cone of the crossing holes, as in the frictionless case, docs/conventions.md)
        with np.errstate(invalid="ignore"):
            out = ~(np.abs(phi) <= m.contact_range).all(axis=-1)
        status2[good & out] = Status.OUT_OF_CONTACT_RANGE
    G, J, t = _branch_residual(m, Ts, ms, np.nan_to_num(phi), use_loads)
    t = np.where(good[:, None, None], t, np.nan)
    J = np.where(good[:, None, None], J, np.nan)
    residual = np.where(ok, np.max(np.abs(G), axis=-1), np.nan)
    shape_n = batch + (n,)
    t_out = t.reshape(batch + (nt, n))
    phi_out = phi.reshape(shape_n)
    sl = s.reshape(batch + (nt,))
    extra = dict(span_tensions=t_out, friction=mu, sliding=sl, stiffness=J.reshape(batch + (n, n)))

    def contacts():
        return span_contact_loads(m, t_out, phi_out, use_loads)

    result = Equilibrium(m, T, phi_out, status2.reshape(batch), method="friction", loads=loads,
                         converged=good.reshape(batch) if batch else bool(good[0]),
                         iterations=iters.reshape(batch) if batch else int(iters[0]),
                         residual=residual.reshape(batch) if batch else float(residual[0]),
                         _contacts=contacts, _extra=extra)
    Kn = np.nan_to_num(J)
    ev = np.linalg.eigvalsh(0.5 * (Kn + np.swapaxes(Kn, -1, -2)))[..., 0]
    ev = np.where(good, ev, np.nan)
    with np.errstate(invalid="ignore"):
        result.__dict__["_stability"] = ((ev > 0).reshape(batch), ev.reshape(batch))
    if np.any(np.asarray(status2) != 0):
        object.__setattr__(result, "input_tensions", raw)
    return result


def _sliding_array(sliding, shape):
    """Validate ``sliding`` (+1 / -1, broadcast to the tensions' shape) and return it ``(B, n_tendons)``."""
    s_in = np.asarray(sliding, dtype=float)
    if s_in.shape == shape:
        s = s_in.reshape(-1, shape[-1])
    else:
        try:
            s = np.broadcast_to(s_in, shape).reshape(-1, shape[-1])
        except ValueError:
            raise ShapeError(f"Expected `sliding` to broadcast to the tensions' shape {shape}, "
                             f"got {s_in.shape}") from None
    if not (np.abs(s) == 1.0).all():
        raise SolveError(f"`sliding` must be +1 (toward the actuator) or -1 (away) per tendon, "
                         f"got {np.unique(s_in).tolist()}")
    return np.array(s)


_CLASSES = {}


def _branch_class():
    """:class:`~vnlkit.Equilibrium` whose stability comes from the branch's own Jacobian (computed when read)."""
    if "branch" not in _CLASSES:
        from functools import cached_property

        class BranchEquilibrium(Equilibrium):
            """An equilibrium on a sliding branch of tendon friction (``vnlkit.solve(..., friction=...)``)."""

            @cached_property
            def _stability(self):
                K = np.asarray(self._extra["stiffness"])
                ok = np.isfinite(K).all(axis=(-1, -2))
                Kn = np.nan_to_num(K)
                ev = np.linalg.eigvalsh(0.5 * (Kn + np.swapaxes(Kn, -1, -2)))[..., 0]
                ev = np.where(ok, ev, np.nan)
                with np.errstate(invalid="ignore"):
                    return ev > 0, ev

        BranchEquilibrium.__name__ = BranchEquilibrium.__qualname__ = "Equilibrium"
        _CLASSES["branch"] = BranchEquilibrium
    return _CLASSES["branch"]


def _solve_branch_kernel(m, tensions, mu, sliding, loads):
    """A sliding branch without loads through the compiled kernel (the joints base to tip, 1-D each; the tension
    checks of :func:`~vnlkit._tensions.check_tensions` in the kernel too)."""
    raw = as_real_array(tensions, "tensions")
    n, nt = m.n_joints, m.n_tendons
    if raw.ndim == 0 or raw.shape[-1] != nt:
        check_tensions(m, raw)  # raises the ShapeError
    batch = raw.shape[:-1]
    ms = None if sliding is None else _sliding_array(sliding, raw.shape) * mu
    phi, pose, t, J, s, st = _kernels_friction.branch_batch(m, raw.reshape(-1, nt), mu, ms)
    if not batch:  # one row: as few steps around the kernel as possible
        code = int(st[0])
        if code:
            raise TensionError(describe_row(m, raw, code))
        t1, phi1 = t[0], phi[0]
        res = object.__new__(_CLASSES.get("branch") or _branch_class())
        res.__dict__.update(manipulator=m, tensions=raw, joint_angles=phi1, status=st.reshape(()),
                            method="friction", loads=loads, converged=True, iterations=0, residual=0.0,
                            _contacts=lambda: span_contact_loads(m, t1, phi1, None),
                            _extra=dict(span_tensions=t1, friction=mu, sliding=s[0], stiffness=J[0]),
                            tip_pose=pose[0])
        return res
    bad = st != 0  # (a batch from here on)
    any_bad = bool(bad.any())
    T = raw
    if any_bad:
        T = raw.copy()
        T[bad.reshape(batch)] = np.nan
    status = st.reshape(batch)
    t_out = t.reshape(batch + (nt, n))
    phi_out = phi.reshape(batch + (n,))
    extra = dict(span_tensions=t_out, friction=mu, sliding=s.reshape(batch + (nt,)),
                 stiffness=J.reshape(batch + (n, n)))
    cls = _branch_class()

    def contacts():
        return span_contact_loads(m, t_out, phi_out, None)

    res = object.__new__(cls)
    # a plain instance dict (fields not set take the dataclass defaults), as the frictionless kernel does
    res.__dict__.update(manipulator=m, tensions=T, joint_angles=phi_out, status=status, method="friction",
                        loads=loads, converged=~bad.reshape(batch), iterations=np.zeros(batch, dtype=np.int64),
                        residual=np.where(bad, np.nan, 0.0).reshape(batch),
                        _contacts=contacts, _extra=extra, input_tensions=raw if any_bad else None,
                        tip_pose=pose.reshape(batch + (4, 4)))
    return res


def span_contact_loads(m, span_tensions, joint_angles, loads=None):
    """Contact force and pure moment at every joint from the span tensions (disk k's paper frame).

    The balance of everything above joint k: the spans at joint k, each pulling
    with its own tension ``t_jk`` along its own direction, the loads above, and
    the contact.  Returns ``forces, moments`` ``(..., n_joints, 3)``.
    """
    phi = np.asarray(joint_angles, dtype=float)
    t = np.asarray(span_tensions, dtype=float)
    f, r_tb, r_cb = span_forces(m, np.nan_to_num(phi))
    fT = np.nan_to_num(t)[..., None] * f
    forces = -fT.sum(axis=-3)
    moments = -np.cross(r_tb - r_cb[..., None, :, :], fT).sum(axis=-3)
    if loads is not None:
        lf, lm = _loads.loaded_contacts(m, np.zeros(phi.shape[:-1] + (m.n_tendons,)), np.nan_to_num(phi), loads)
        forces = forces + lf
        moments = moments + lm
    moments[..., 0] = 0.0  # zero by the joint's balance (sum_j t_jk g'_jk = Q_k); drop round-off
    bad = ~np.isfinite(phi).all(axis=-1)
    forces[bad] = np.nan
    moments[bad] = np.nan
    return forces, moments


# ------------------------------------------------------------------------------------------- paths
def _distal(m, g):
    """``D_ji = sum_{k > i} g_jk``: tendon j's span length beyond disk i (i = 0..n-1), ``(..., m, n)``."""
    return np.flip(np.cumsum(np.flip(g, axis=-1), axis=-1), axis=-1)


class _PathStep:
    """The balance of one path step: ``G(phi) = 0`` with every capstan's log ratio from its return mapping

    ``l_ji = clip(l_ji^prev + (D_ji(phi) - D_ji^prev) / eta, -mu_j b_ji(phi), mu_j b_ji(phi))``

    (``D_ji`` the tendon's length beyond disk i: its decrease is the tendon's slide through disk i toward
    the actuator).  Clipped low: sliding toward the actuator; high: away; between: stuck.
    """

    def __init__(self, m, mu, loads, eta, stiffnesses=None):
        self.m, self.mu, self.loads, self.eta = m, mu, loads, eta
        n = m.n_joints
        self.upper = np.triu(np.ones((n, n)))  # [i, l]: l >= i
        # elastic tendons: the step's input ``T`` is then ``c = T0/k + delta`` and the actuator tension
        # ``max(0, k (c + dl(phi)))`` (docs/model.md, section 8, "Displacement paths")
        self.k = None if stiffnesses is None else np.asarray(stiffnesses, float)
        self.g0 = _faces.span_terms(m, np.zeros(n))[0]

    def actuator(self, T, g):
        """Actuator tensions ``(m,)`` and, for elastic tendons, ``k`` where taut (else None)."""
        if self.k is None:
            return T, None
        e = T + (g - self.g0).sum(axis=-1)
        taut = e > 0
        return np.where(taut, self.k * e, 0.0), np.where(taut, self.k, 0.0)

    def terms(self, phi, T, ell_p, D_p):
        """The return mapping at ``phi``: span tensions, log ratios, slip states, distal lengths, actuator tensions."""
        m, mu = self.m, self.mu
        X = m.crossing
        A, dA = edge_turns(m, phi)
        b = _disk_turns(A, dA)[0]
        g, g1, _ = _faces.span_terms(m, phi)
        D = _distal(m, g)
        u = ell_p + (D - D_p) / self.eta
        lo, hi = -mu[:, None] * b, mu[:, None] * b
        ell = np.where(X, np.clip(u, lo, hi), 0.0)
        # sliding where the trial ratio passes a bound by more than round-off (a slide of ~1e-15 eta / 1e-6 m)
        state = np.where(X, np.where(u < lo - 1e-9, 1, np.where(u > hi + 1e-9, -1, 0)), 0).astype(np.int8)
        Ta, _ = self.actuator(T, g)
        t = Ta[:, None] * np.where(X, np.exp(np.cumsum(ell, axis=-1)), 0.0)
        return dict(g1=g1, D=D, ell=ell, state=state, t=t, Tact=Ta)

    def residual(self, phi, T, ell_p, D_p):
        """The joints' balance ``G (n,)`` at the return-mapped ratios, and the step's terms (the state read out
        after a solve; the Newton system is :meth:`system`)."""
        m = self.m
        q = self.terms(phi, T, ell_p, D_p)
        G = np.einsum("jk,jk->k", q["t"], q["g1"])
        if self.loads is not None:
            G = G - _loads.generalized_forces(m, self.loads, phi, jacobian=False)[0]
        return G, q

    def system(self, z, T, ell_p, D_p, scale):
        """The step as a mixed complementarity problem in ``z = (phi, l)``, scaled, and its Jacobian.

        Rows: the joints' balance ``G / scale``, and per capstan ``l - mid(lo, l - c F, hi)`` with
        ``F = eta (l - l_prev) - (D - D_prev)`` (zero where the hole sticks; ``c = 1 / max offset``).
        The same solution as the return mapping, with a Newton system that stays well scaled across stick
        and slip (semismooth Newton, the generalised Jacobian of ``mid``).
        """
        m, mu, eta = self.m, self.mu, self.eta
        n, nt = m.n_joints, m.n_tendons
        X = m.crossing
        phi, ell = z[:n], z[n:].reshape(nt, n)
        A, dA = edge_turns(m, phi)
        b, d_bot, d_top = _disk_turns(A, dA)
        g, g1, g2 = _faces.span_terms(m, phi)
        D = _distal(m, g)
        c = 1.0 / float(np.max(m.tendon_offsets))
        F = eta * (ell - ell_p) - (D - D_p)
        lo, hi = -mu[:, None] * b, mu[:, None] * b
        trial = ell - c * F
        at_lo, at_hi = X & (trial <= lo), X & (trial >= hi) & ~(trial <= lo)
        inner = X & ~at_lo & ~at_hi
        R = np.where(inner, c * F, np.where(at_lo, ell - lo, np.where(at_hi, ell - hi, ell)))
        Ta, kt = self.actuator(T, g)
        ratio = np.where(X, np.exp(np.cumsum(np.where(X, ell, 0.0), axis=-1)), 0.0)
        t = Ta[:, None] * ratio
        G = np.einsum("jk,jk->k", t, g1)
        Jz = np.zeros((n + nt * n, n + nt * n))
        idx = np.arange(n)
        # balance rows
        Jz[idx, idx] = np.einsum("jk,jk->k", t, g2)
        if kt is not None:
            Jz[:n, :n] += np.einsum("jk,jl->kl", ratio * g1 * kt[:, None], g1)
        tg = t * g1  # d G_k / d l_ji = t_jk g'_jk for i <= k
        Jz[:n, n:] = (tg.T[:, :, None] * self.upper.T[:, None, :]).reshape(n, nt * n)
        if self.loads is not None:
            Q, DQ, _, _ = _loads.generalized_forces(m, self.loads, phi)
            G = G - Q
            Jz[:n, :n] -= DQ
        Jz[:n] /= scale
        # capstan rows
        rows = n + np.arange(nt * n).reshape(nt, n)
        dRdl = np.where(inner, c * eta, 1.0)
        Jz[rows.ravel(), rows.ravel()] = dRdl.ravel()
        # inner: -c dD_ji/dphi_l = -c g'_jl (l >= i); at a bound: -+ mu db_ji/dphi (joints i-1 and i)
        dphi = np.where(inner[..., None], -c * g1[:, None, :] * self.upper[None], 0.0)
        sg = np.where(at_lo, 1.0, np.where(at_hi, -1.0, 0.0)) * mu[:, None]  # R = l + mu b or l - mu b
        dphi[:, idx, idx] += sg * d_top
        dphi[:, idx[1:], idx[:-1]] += (sg * d_bot)[:, 1:]
        Jz[n:, :n] = dphi.reshape(nt * n, n)
        return np.concatenate([G / scale, R.ravel()]), Jz


@dataclass(frozen=True, eq=False)
class _PathInfo:
    """What :func:`solve_path` adds to the stacked :class:`~vnlkit.Equilibrium` (see its docstring)."""

    slip: np.ndarray
    actuator_work: np.ndarray
    dissipation: np.ndarray
    log_ratios: np.ndarray
    elastic_energy: np.ndarray | None = None


def solve_path(manipulator, tensions=None, displacements=None, *, loads=None, friction=None,
               stick_compliance: float = 1e-6, tol=None, max_iter: int = 60, max_split: int = 8,
               stiffnesses=None, pretensions=None, kernel: str = "auto", _elastic=None):
    """The quasi-static path solver behind :func:`vnlkit.solve_path` (which see; displacements go through it).

    Examples
    --------
    >>> import vnlkit
    >>> up = np.linspace(1.0, 3.0, 11)
    >>> T = np.stack([np.r_[up, up[::-1]], np.ones(22)], axis=-1)   # pull tendon 0 up to 3 N and back
    >>> res = solve_path("paper-1", T, friction=0.1)
    >>> res.joint_angles.shape, res.slip.shape
    ((22, 9), (22, 2, 9, 2))
    """
    from ._io import load
    from ._tensions import describe_row
    from ._errors import TensionError

    m = load(manipulator)
    if kernel not in ("auto", "numpy"):
        raise ValueError(f"Expected `kernel` to be 'auto' or 'numpy', got {kernel!r}")
    if (tensions is None) == (displacements is None):
        raise ShapeError("solve_path needs either `tensions` or `displacements` (n_steps, n_tendons), not "
                         + ("both" if tensions is not None else "neither"))
    elastic = displacements is not None
    n, nt = m.n_joints, m.n_tendons
    name = "displacements" if elastic else "tensions"
    raw = as_real_array(displacements if elastic else tensions, name)
    if raw.ndim != 2 or raw.shape[-1] != nt:
        raise ShapeError(f"Expected `{name}` to have shape (n_steps, {nt}), got {raw.shape}")
    if elastic:
        # (displacement actuation lives above this module: vnlkit.solve_path, in _actuation, checks the
        # displacements and passes the tendons' k and T0, a frictionless restart and the result type)
        if _elastic is None:
            return _elastic_path()(m, tensions, displacements, loads=loads, friction=friction,
                                   stick_compliance=stick_compliance, tol=tol, max_iter=max_iter,
                                   max_split=max_split, stiffnesses=stiffnesses, pretensions=pretensions,
                                   kernel=kernel)
        k_el, T0 = _elastic["k"], _elastic["T0"]
        In_all = T0 / k_el + raw  # the step input: c = T0/k + delta
    else:
        k_el = None
        In_all, status = check_tensions(m, raw)
        bad = np.flatnonzero(status)
        if bad.size:
            raise TensionError(f"tensions[{bad[0]}]: {describe_row(m, raw[bad[0]], int(status[bad[0]]))}")
    if not (np.isfinite(stick_compliance) and stick_compliance > 0):
        raise SolveError(f"`stick_compliance` must be positive, got {stick_compliance}")
    mu = friction_coefficients(m, friction)
    mu = np.zeros(nt) if mu is None else mu
    if loads is None:
        loads = m.loads
    use_loads = None if loads is None or _loads.is_zero(loads) else loads
    N = In_all.shape[0]
    eta = float(stick_compliance)
    step = _PathStep(m, mu, use_loads, eta, k_el)
    fast = kernel != "numpy" and use_loads is None and _kernels_friction.supported(m)
    X = m.crossing
    phi = np.zeros(n)
    D_p = _distal(m, step.g0)
    ell_p = np.zeros((nt, n))
    In_p = In_all[0]
    out_phi = np.empty((N, n))
    out_t = np.empty((N, nt, n))
    out_ell = np.empty((N, nt, n))
    out_T = np.empty((N, nt))
    slip = np.zeros((N, nt, n, 2), dtype=np.int8)
    iters = np.zeros(N, dtype=np.int64)
    resid = np.zeros(N)
    work = np.zeros(N)
    diss = np.zeros(N)
    energy = np.zeros(N)
    T_p = step.actuator(In_p, step.g0)[0]  # the actuator tensions of the straight start
    t_p = np.where(X, T_p[:, None], 0.0)
    W = E = 0.0
    off = float(np.max(m.tendon_offsets))

    def scale_of(In, x):
        if not elastic:
            return float(np.sum(In)) * off
        g = _faces.span_terms(m, x)[0]
        return max(float(np.sum(step.actuator(In, g)[0])), float(np.sum(T0)), 1e-12) * off

    def attempt(In, phi0, ell0, D0, compiled):
        """``(x, converged, iterations, residual, terms)``: the compiled step, or the numpy MCP."""
        scale = scale_of(In, phi0)
        tl = 1e-12 if tol is None else float(tol) / scale
        if compiled:
            x, ok, it, rr, tc, ell, state, D, Tact = _kernels_friction.path_step(
                m, phi0, None if elastic else In, mu, eta, ell0, D0, tl, max_iter,
                k_el, In if elastic else None, scale)
            return x, ok, it, rr, dict(t=tc, ell=ell, state=state, D=D, Tact=Tact)

        def fun(r, z):
            Rz, Jz = step.system(z[0], In, ell0, D0, scale)
            return Rz[None], Jz[None]

        z0 = np.concatenate([phi0, ell0.ravel()])
        z, c, it, rr = _newton(fun, z0[None], np.array([tl]), max_iter=max_iter)
        x = z[0, :n]
        G, q = step.residual(x, In, ell0, D0)
        return x, bool(c[0]), int(it[0]), float(np.max(np.abs(G))), q

    def restart(In):
        if not elastic:
            return np.nan_to_num(_frictionless(m, In, use_loads))
        return np.nan_to_num(_elastic["restart"](m, In - T0 / k_el, use_loads))

    for s_ in range(N):
        In = In_all[s_]
        # advance from the previous state to the input, splitting the step where Newton fails
        todo = [(In_p, In)] if s_ else [(In, In)]
        total_it, r_last = 0, 0.0
        depth = 0
        while todo:
            Ia, Ib = todo.pop(0)
            ok = False
            # the last state, then a fresh start from the frictionless shape; compiled first, then the reference
            for compiled, guess in ([(True, 0), (True, 1)] if fast else []) + [(False, 0), (False, 1)]:
                p0 = phi if guess == 0 else restart(Ib)
                x, ok, it, rr, q = attempt(Ib, p0, ell_p, D_p, compiled)
                total_it += it
                if ok:
                    break
            if ok and elastic:
                taut_j = q["Tact"] > 0
                loose = np.flatnonzero(~(taut_j.astype(float) @ X.astype(float) > 0))
                if loose.size:
                    raise SolveError(f"solve_path: at step {s_} joint {loose[0] + 1} is slack: every tendon "
                                     f"crossing it ({np.flatnonzero(X[:, loose[0]]).tolist()}) carries 0 N, so "
                                     f"its angle is undefined")
            if not ok:
                depth += 1
                if depth > max_split or s_ == 0:
                    raise SolveError(f"solve_path: step {s_} did not converge (residual {rr:.3g} N m)")
                mid = 0.5 * (Ia + Ib)
                todo = [(Ia, mid), (mid, Ib)] + todo
                continue
            Tb = q["Tact"]
            Ta = T_p
            # energy over the (sub)step: actuators' work and friction work, trapezoidal
            Tfull_new = np.concatenate([Tb[:, None], q["t"]], axis=-1)  # t_{j,0} = T_j, then spans 1..n
            Tfull_old = np.concatenate([Ta[:, None] if s_ else Tb[:, None], t_p], axis=-1)
            tm = 0.5 * (Tfull_new + Tfull_old)
            dD = q["D"] - D_p
            if s_:  # counted from step 0 (reaching it from straight is not quasi-static unless it is straight)
                if elastic:  # the actuators pull the cable in by d delta = d c
                    W += float(np.sum(0.5 * (Ta + Tb) * (Ib - Ia)))
                else:
                    W += float(-np.sum(0.5 * (Ta + Tb) * dD[:, 0]))
                E += float(np.sum(np.where(X, (tm[:, :-1] - tm[:, 1:]) * -dD, 0.0)))
            phi, ell_p, D_p, t_p, T_p = x, q["ell"], q["D"], q["t"], Tb
            state = q["state"]
            r_last = rr
        out_phi[s_], out_t[s_], out_ell[s_], out_T[s_] = phi, t_p, ell_p, T_p
        slip[s_, :, :, 0] = state
        slip[s_, :, :-1, 1] = np.where(X[:, 1:], state[:, 1:], 0)
        iters[s_], resid[s_], work[s_], diss[s_] = total_it, r_last, W, E
        if elastic:
            energy[s_] = float(np.sum(0.5 * T_p * T_p / k_el))
        In_p = In
    status = np.zeros(N, dtype=np.int8)
    with np.errstate(invalid="ignore"):
        status[~(np.abs(out_phi) <= m.contact_range).all(axis=-1)] = Status.OUT_OF_CONTACT_RANGE
    info = _PathInfo(slip=slip, actuator_work=work, dissipation=diss, log_ratios=out_ell,
                     elastic_energy=energy if elastic else None)
    extra = dict(span_tensions=out_t, friction=mu, sliding=None, path=info)

    def contacts():
        return span_contact_loads(m, out_t, out_phi, use_loads)

    common = dict(method="path", loads=loads, converged=np.ones(N, dtype=bool), iterations=iters, residual=resid,
                  _contacts=contacts, _extra=extra)
    if elastic:
        return _elastic["result"](m, out_T, out_phi, status, displacements=raw, slack=out_T <= 0,
                                  stiffnesses=k_el, pretensions=T0, _slack_joints=np.zeros((N, n), bool), **common)
    return Equilibrium(m, In_all, out_phi, status, **common)


def _elastic_path():
    """The public :func:`vnlkit.solve_path` (which handles displacements), found at call time."""
    import importlib

    return importlib.import_module("vnlkit").solve_path


def _frictionless(m, T, loads):
    return solve_frictionless(m, T, loads=loads if loads is not None else _loads.Loads()).joint_angles
