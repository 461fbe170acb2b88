"""External loads (gravity, tip wrench, point forces), the coupled solver, and stability.

With loads the joints couple.  The equilibrium solves, for every joint k,

.. math:: G_k(\\phi) = \\sum_j T_j r_k \\sin(\\psi_{jk} + \\phi_k/2) - Q_k(\\phi) = 0

where the first term is :math:`\\partial V_T / \\partial \\phi_k` (tendon work
``V_T = sum_j T_j l_j``) and :math:`Q_k = u_k \\cdot (\\sum_p (p - c_k) \\times f_p + M)`
is the generalised load force: the moment of every load above joint k about
its contact line (axis ``u_k`` through the contact centre ``c_k``, the
instantaneous axis of rolling without slip).  Newton's method with the
analytic Jacobian ``K = dG/dphi`` runs from the load-free closed form while
the load is ramped from zero (continuation), so the solver follows the branch
the manipulator reaches as the loads grow.  ``K`` is the Hessian of the total
potential (exactly so for forces; a world-fixed moment adds a non-symmetric
part, of which stability uses the symmetric part).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _faces, _kernels
from . import _kinematics as kin
from ._errors import ShapeError, SolveError
from ._tensions import Status

__all__ = ["Loads", "PointForce", "solve_loaded", "generalized_forces"]


#: The largest load vnlkit takes (per component): beyond, the numbers mean nothing physically and the
#: potential's terms overflow.  m/s^2, N, N m, m.
LOAD_LIMITS = {"gravity": 1e6, "tip_force": 1e9, "tip_moment": 1e9, "force": 1e9, "point": 1e3}


def _vec3(v, name):
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"Expected `{name}` to be 3 numbers, got {v!r}") from None
    if a.shape != (3,):
        raise ShapeError(f"Expected `{name}` to have shape (3,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SolveError(f"`{name}` must be finite, got {a.tolist()}")
    limit = LOAD_LIMITS.get(name, 1e9)
    if np.any(np.abs(a) > limit):
        raise SolveError(f"`{name}` {a.tolist()} is beyond vnlkit's limit of {limit:g} per component")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class PointForce:
    """A force fixed in the world frame, applied at a point fixed to one disk.

    Parameters
    ----------
    disk : int
        The disk it acts on (1..n; a force on the fixed base has no effect).
    force : array_like, shape (3,)
        N, world frame.
    point : array_like, shape (3,)
        m, in the disk's frame (origin at the disk's mid-length on its axis,
        world-aligned when straight).
    """

    disk: int
    force: tuple
    point: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "force", _vec3(self.force, "force"))
        object.__setattr__(self, "point", _vec3(self.point, "point"))
        if isinstance(self.disk, bool) or not isinstance(self.disk, (int, np.integer)) or self.disk < 0:
            raise ShapeError(f"Expected `disk` to be a disk index >= 0, got {self.disk!r}")
        object.__setattr__(self, "disk", int(self.disk))


@dataclass(frozen=True)
class Loads:
    """External loads, SI, world frame.

    Parameters
    ----------
    gravity : array_like, shape (3,)
        m/s^2, e.g. ``(0, 0, -9.81)`` for an upright manipulator.  Acts on each
        moving disk's mass (:attr:`Manipulator.masses`: given, or density x volume)
        at its mid-length on its axis.
    tip_force : array_like, shape (3,)
        N, at the tip frame's origin (the centre of the distal disk's top face).
    tip_moment : array_like, shape (3,)
        N m, on the distal disk.
    point_forces : sequence of PointForce
        Further forces at points fixed to disks.

    Examples
    --------
    >>> import vnlkit
    >>> res = vnlkit.solve("paper-1", [1.0, 1.0], loads=Loads(tip_force=(0.0, 0.01, 0.0)))
    >>> bool(res.converged), bool(res.joint_angles[0] < 0)   # the tip moves toward +y: a negative phi
    (True, True)
    """

    gravity: tuple = (0.0, 0.0, 0.0)
    tip_force: tuple = (0.0, 0.0, 0.0)
    tip_moment: tuple = (0.0, 0.0, 0.0)
    point_forces: tuple = field(default=())

    def __post_init__(self):
        for name in ("gravity", "tip_force", "tip_moment"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))
        pf = tuple(self.point_forces)
        for q, p in enumerate(pf):
            if not isinstance(p, PointForce):
                raise ShapeError(f"Expected `point_forces[{q}]` to be a PointForce, got {type(p).__name__}")
        object.__setattr__(self, "point_forces", pf)

    def toml_lines(self) -> list[str]:
        """This load as a ``[loads]`` TOML table (for :func:`vnlkit.save`)."""
        def vec(v):
            return "[" + ", ".join(repr(float(x)) for x in v) + "]"
        lines = ["[loads]", f"gravity_m_s2 = {vec(self.gravity)}", f"tip_force_N = {vec(self.tip_force)}",
                 f"tip_moment_Nm = {vec(self.tip_moment)}"]
        for p in self.point_forces:
            lines += ["", "[[loads.point_forces]]", f"disk = {p.disk}", f"force_N = {vec(p.force)}",
                      f"point_mm = {vec(np.asarray(p.point) * 1e3)}"]
        return lines + [""]


def is_zero(loads) -> bool:
    """True when a Loads applies nothing."""
    return (not any(loads.gravity) and not any(loads.tip_force) and not any(loads.tip_moment)
            and not any(any(p.force) for p in loads.point_forces if p.disk > 0))


def _point_loads(manipulator, loads):
    """Loads as arrays: bodies ``(P,)``, local points ``(P, 3)``, forces ``(P, 3)``; moments per body ``(n_disks, 3)``."""
    n = manipulator.n_joints
    bodies, points, forces = [], [], []
    g = np.asarray(loads.gravity)
    if np.any(g):
        masses = manipulator.masses
        for i in range(1, n + 1):
            bodies.append(i)
            points.append((0.0, 0.0, 0.0))
            forces.append(masses[i] * g)
    if any(loads.tip_force):
        bodies.append(n)
        points.append((0.0, 0.0, manipulator.disk_lengths[n] / 2))
        forces.append(loads.tip_force)
    for q, p in enumerate(loads.point_forces):
        if p.disk > n:
            raise ShapeError(f"point_forces[{q}].disk: must be a disk in 0..{n}, got {p.disk}")
        if p.disk > 0 and any(p.force):
            bodies.append(p.disk)
            points.append(p.point)
            forces.append(p.force)
    moments = np.zeros((n + 1, 3))
    moments[n] = loads.tip_moment
    return (np.asarray(bodies, dtype=int), np.asarray(points, float).reshape(-1, 3),
            np.asarray(forces, float).reshape(-1, 3), moments)


def _suffix(a, axis):
    """Sums over bodies ``>= k`` along ``axis`` (bodies 0..n), returned for k = 1..n."""
    rev = np.flip(np.cumsum(np.flip(a, axis=axis), axis=axis), axis=axis)
    return np.take(rev, np.arange(1, a.shape[axis]), axis=axis)


def _tendon_terms(manipulator, T, phi):
    """``dV_T/dphi`` ``(..., n)`` and its derivative (diagonal) ``(..., n)``."""
    if not manipulator.equal_circles:
        _, g1, g2 = _faces.span_terms(manipulator, phi)
        return np.einsum("...j,...jk->...k", T, g1), np.einsum("...j,...jk->...k", T, g2)
    r = manipulator.curve_radii
    psi = manipulator.span_angles  # (m, n)
    arg = psi + phi[..., None, :] / 2
    X = manipulator.crossing
    g = np.einsum("...j,...jk->...k", T, np.where(X, r * np.sin(arg), 0.0))
    k = np.einsum("...j,...jk->...k", T, np.where(X, r / 2 * np.cos(arg), 0.0))
    return g, k


def generalized_forces(manipulator, loads, joint_angles, jacobian: bool = True):
    """Generalised load forces ``Q`` ``(..., n)`` (N m) and, optionally, ``dQ/dphi`` ``(..., n, n)``.

    ``Q_k`` is the moment of every load on disks ``k..n`` about joint k's
    contact line; the derivative is analytic (see the module notes).  Also
    returns, per joint, the world force ``F_k`` and the moment about the
    contact centre ``W_k`` of the loads above it (for the contact loads).
    """
    phi = np.asarray(joint_angles, float)
    batch = phi.shape[:-1]
    n = manipulator.n_joints
    bodies, local, forces, moments = _point_loads(manipulator, loads)
    Rs, ps, _, _, u, c, dc = kin._contact_frames(manipulator, phi)
    L = manipulator.disk_lengths
    centres = ps + Rs[..., :, :, 2] * (L[:, None] / 2)  # disk-frame origins (..., n+1, 3)
    nb = n + 1
    Fb = np.zeros(batch + (nb, 3))
    Ab = np.zeros(batch + (nb, 3))
    Sb = np.zeros(batch + (nb, 3, 3))
    if bodies.size:
        pw = np.einsum("...pab,pb->...pa", Rs[..., bodies, :, :], local) + centres[..., bodies, :]
        f = np.broadcast_to(forces, pw.shape)
        onehot = np.zeros((bodies.size, nb))
        onehot[np.arange(bodies.size), bodies] = 1.0
        Fb = np.einsum("pb,...pa->...ba", onehot, f)
        Ab = np.einsum("pb,...pa->...ba", onehot, np.cross(pw, f))
        Sb = np.einsum("pb,...pa,...pc->...bac", onehot, pw, f)
    Mb = np.broadcast_to(moments, batch + (nb, 3))
    F = _suffix(Fb, -2)  # (..., n, 3): loads on disks >= k
    A = _suffix(Ab, -2)
    S = _suffix(Sb, -3)
    M = _suffix(Mb, -2)
    W = A - np.cross(c, F) + M  # moment about each contact centre
    Q = np.einsum("...ka,...ka->...k", u, W)
    if not jacobian:
        return Q, None, F, W
    trS = np.einsum("...kaa->...k", S)
    cF = np.einsum("...ka,...ka->...k", c, F)

    def V(s_idx_S, s_F, s_tr, s_cF, axis, centre):
        # S u - c (u.F) - u (tr S - c.F), with S, F from the point set and (axis, centre) given
        return (np.einsum("...ab,...b->...a", s_idx_S, axis) - centre * np.sum(axis * s_F, -1)[..., None]
                - axis * (s_tr - s_cF)[..., None])

    D = np.zeros(batch + (n, n))
    # l < k: joint l turns joint k's axis and everything above it
    Sk = S[..., :, None, :, :]
    Fk = F[..., :, None, :]
    ul = u[..., None, :, :]
    ck = c[..., :, None, :]
    uk = u[..., :, None, :]
    Vkl = V(Sk, Fk, trS[..., :, None], cF[..., :, None], ul, ck)
    low = np.einsum("...kla,...kla->...kl", np.cross(ul, uk), np.broadcast_to(W[..., :, None, :], Vkl.shape)) \
        + np.einsum("...ka,...kla->...kl", u, Vkl)
    # l > k: only the loads above joint l move, about joint l's line
    Vl = V(S, F, trS, cF, u, c)  # (..., n, 3), index l
    high = np.einsum("...ka,...la->...kl", u, Vl)
    diag = np.einsum("...ka,...ka->...k", u, Vl) - np.einsum("...ka,...ka->...k", u, np.cross(dc, F))
    kk, ll = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    D = np.where(ll < kk, low, high)
    D[..., np.arange(n), np.arange(n)] = diag
    return Q, D, F, W


def _point_loads_cached(manipulator, loads):
    cache = manipulator.__dict__.setdefault("_kernel_cache", {})
    key = ("points", loads)
    if key not in cache:
        b, loc, f, mo = _point_loads(manipulator, loads)
        cache[key] = (np.ascontiguousarray(b, dtype=np.int64), np.ascontiguousarray(loc), np.ascontiguousarray(f),
                      np.ascontiguousarray(mo))
    return cache[key]


def _residual(manipulator, T, phi, loads, scale, jacobian=True, kernel="auto"):
    if kernel != "numpy" and _kernels.AVAILABLE and jacobian and phi.ndim == 2 and manipulator.equal_circles:
        return _kernels.loaded_terms(manipulator, np.ascontiguousarray(T, dtype=float),
                                     np.ascontiguousarray(phi, dtype=float),
                                     _point_loads_cached(manipulator, loads),
                                     np.ascontiguousarray(np.broadcast_to(scale, phi.shape[:1]), dtype=float))
    g, kT = _tendon_terms(manipulator, T, phi)
    Q, D, _, _ = generalized_forces(manipulator, loads, phi, jacobian=jacobian)
    G = g - scale[..., None] * Q
    if not jacobian:
        return G, None
    K = -scale[..., None, None] * D
    n = manipulator.n_joints
    K[..., np.arange(n), np.arange(n)] += kT
    return G, K


def _newton(manipulator, T, phi0, loads, scale, active, tol, max_iter, max_step, kernel="auto"):
    """Newton on ``G = 0``; where ``K`` is not positive definite, shifted to descend the potential.

    The shift ``K + mu I`` (``mu`` just above ``-lambda_min`` of K's symmetric part)
    makes every step a descent step, so the iteration heads for a stable
    equilibrium rather than a saddle; near a stable one ``mu = 0`` and the
    convergence is quadratic.  Returns ``(phi, converged, iterations, residual, stable)``.
    """
    phi = phi0.copy()
    iters = np.zeros(phi.shape[:-1], dtype=np.int64)
    conv = np.zeros(phi.shape[:-1], dtype=bool)
    n = phi.shape[-1]
    eye = np.eye(n)
    for _ in range(max_iter + 1):
        G, K = _residual(manipulator, T, phi, loads, scale, kernel=kernel)
        res = np.max(np.abs(G), axis=-1)
        Ks = 0.5 * (K + np.swapaxes(K, -1, -2))
        lam_min = np.linalg.eigvalsh(Ks)[..., 0]
        conv = active & (res < tol)
        todo = active & ~conv & np.isfinite(res)
        if not todo.any():
            break
        idx = np.nonzero(todo)
        size = np.abs(np.diagonal(Ks[idx], axis1=-2, axis2=-1)).mean(axis=-1)
        mu = np.where(lam_min[idx] > 1e-9 * size, 0.0, 1e-3 * size - lam_min[idx])
        dx = -np.linalg.solve(K[idx] + mu[:, None, None] * eye, G[idx][..., None])[..., 0]
        big = np.max(np.abs(dx), axis=-1, keepdims=True)
        dx = dx * np.minimum(1.0, max_step / np.maximum(big, 1e-300))
        phi[idx] += dx
        iters[idx] += 1
    return phi, conv, iters, res, lam_min > 0


def _descend(manipulator, T, phi0, loads, scale, tol, *, max_iter=150, stall=40, max_step=0.5,
             bound=2 * np.pi, kernel="auto"):
    """Globalised Newton: a trust region on the total potential, for rows the continuation gives up on.

    Each step is ``p = -(K + mu I)^-1 G``, capped at ``max_step`` rad, with
    ``mu >= 0`` large enough that ``K``'s symmetric part plus ``mu I`` is
    positive definite (so ``p`` descends) and adapted as a trust region: the
    step is accepted when the actual decrease of the potential is at least a
    tenth of the decrease the quadratic model predicts,
    ``-(G.p + p.Ks.p / 2)``; ``mu`` grows fourfold on a rejection and shrinks
    on a good step (``mu -> 0``: Newton, quadratic convergence).  The actual
    decrease is the work of ``G`` along the step, by Simpson's rule on ``G`` at
    the step's start, middle and end (exact to the step's fifth order, and free
    of the cancellation a difference of two potentials would suffer near the
    minimum).  For forces that is the potential's change; a world-fixed moment
    is not conservative, and there it is the work along the straight step in
    joint space.  At a saddle (``G = 0``, ``K`` indefinite) the step goes along
    the most negative curvature.  Rows stop converged only with ``max|G| < tol``
    and ``K``'s symmetric part positive definite; a row whose step would leave
    ``|phi| <= bound`` stops there, and so does one whose ``max|G|`` has not
    reached a new low in ``stall`` iterations (or after ``max_iter``).

    Returns ``(phi, converged, iterations, residual, left_bound)`` per row.
    """
    m = manipulator
    phi = np.array(phi0, dtype=float)
    rows, n = phi.shape
    G, K = _residual(m, T, phi, loads, scale, kernel=kernel)
    mu = np.zeros(rows)
    iters = np.zeros(rows, dtype=np.int64)
    dead = np.zeros(rows, dtype=bool)
    left = np.zeros(rows, dtype=bool)
    best = np.full(rows, np.inf)
    since = np.zeros(rows, dtype=np.int64)
    # per joint, the size of the moments in G_k (N m): the round-off of the work along a step is about
    # eps sum_k |p_k| s_k, below which the ratio of actual to predicted decrease means nothing
    tendon = (np.abs(T) @ m.crossing) * float(np.max(m.disk_radii))
    s = tendon + np.abs(G) + np.abs(np.diagonal(K, 0, -2, -1))
    for it in range(max_iter + 1):
        res = np.max(np.abs(G), axis=-1)
        Ks = 0.5 * (K + np.swapaxes(K, -1, -2))
        # Jacobi scaling: joints held by newtons and joints held by nanonewtons both see O(1) curvature
        D = np.abs(np.diagonal(Ks, 0, -2, -1)) + 1e-6 * tendon
        d = 1.0 / np.sqrt(np.maximum(D, 1e-300))
        w, vec = np.linalg.eigh(d[:, :, None] * Ks * d[:, None, :])
        conv = (res < tol) & (w[:, 0] > 0) & (np.linalg.eigvalsh(Ks)[:, 0] > 0)
        since = np.where(res < best, 0, since + 1)
        best = np.minimum(best, res)
        dead |= since > stall
        live = ~conv & ~dead & np.isfinite(res)
        if not live.any() or it == max_iter:
            break
        I = np.flatnonzero(live)
        wI, GI, KI, KsI, DI = w[I], G[I], K[I], Ks[I], D[I]
        floor = np.where(wI[:, 0] > 1e-9, 0.0, 1e-3 - wI[:, 0])
        mue = np.maximum(mu[I], floor)
        A_ = KI.copy()
        A_[:, np.arange(n), np.arange(n)] += mue[:, None] * DI
        p = -np.linalg.solve(A_, GI[..., None])[..., 0]
        # at a saddle (G = 0, not stable) go down the most negative curvature
        saddle = (res[I] < tol) & (wI[:, 0] <= 0)
        if saddle.any():
            v = vec[I][:, :, 0] * d[I]
            v /= np.max(np.abs(v), axis=-1, keepdims=True)
            sgn = np.where(np.sum(GI * v, axis=-1) > 0, -1.0, 1.0)
            p[saddle] = (0.1 * sgn[:, None] * v)[saddle]
        big = np.max(np.abs(p), axis=-1)
        p *= np.minimum(1.0, max_step / np.maximum(big, 1e-300))[:, None]
        big = np.max(np.abs(p), axis=-1)
        pred = -(np.sum(GI * p, axis=-1) + 0.5 * np.einsum("ra,rab,rb->r", p, KsI, p))
        x1 = phi[I] + p
        Gm, _ = _residual(m, T[I], phi[I] + p / 2, loads, scale[I], kernel=kernel)
        G1, K1 = _residual(m, T[I], x1, loads, scale[I], kernel=kernel)
        ared = -np.sum((GI + 4 * Gm + G1) * p, axis=-1) / 6
        res1 = np.max(np.abs(G1), axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(pred > 0, ared / pred, -np.inf)
        tiny = np.abs(pred) <= 1e-13 * np.sum(np.abs(p) * s[I], axis=-1)  # round-off: judge by |G| alone
        inside = np.max(np.abs(x1), axis=-1) <= bound
        accept = np.isfinite(res1) & inside & np.isfinite(ared) & ((ratio > 0.1) | (tiny & (res1 < res[I])))
        left[I[~inside]] = True
        dead[I[~inside]] = True
        mu[I] = np.where(accept, np.where(ratio > 0.75, mue / 4, mue), np.maximum(4 * mue, 1e-6))
        mu[I[mu[I] < 1e-12]] = 0.0
        A = I[accept]
        phi[A], G[A], K[A] = x1[accept], G1[accept], K1[accept]
        dead[I[~accept & (big < 1e-15)]] = True  # no step left to try
        iters[I] += 1
    return phi, conv, iters, res, left


def solve_loaded(manipulator, T, status, loads, *, tol: float = 1e-12, max_iter: int = 30,
                 ramp_steps: int = 1, max_jump: float = 0.35, min_step: float = 1.0 / 1024, max_snaps: int = 8,
                 kernel: str = "auto"):
    """Coupled equilibrium under tensions and loads (see :func:`vnlkit.solve`).

    Newton on all joint angles with the analytic Jacobian, from the load-free
    closed form (always stable), the load ramped from 0 to 1 in ``ramp_steps``
    equal steps at first.  A step is halved (down to ``min_step``) when it does
    not converge within ``max_iter`` iterations, moves a joint by more than
    ``max_jump`` rad, or lands on an unstable equilibrium from a stable one:
    the solver follows the stable branch the manipulator reaches as the loads
    grow.  Only where no stable continuation exists (e.g. a perfectly
    symmetric buckling load) is an unstable equilibrium returned, flagged by
    ``.stable``.  Converged rows have ``max |G| < tol`` N m.

    Where the step cannot shrink further (the stable branch ends at a fold:
    the manipulator snaps through), a globalised trust-region descent of the
    potential (:func:`_descend`) runs from the last state at the next load
    step, and the continuation resumes from the stable equilibrium it finds
    (at most ``max_snaps`` times a row).  A row the continuation still gives
    up on gets the descent at the full load, from its last state and from the
    load-free state; the first stable equilibrium found (``max|G| < tol``,
    ``K``'s symmetric part positive definite) is the answer.  Only if none is
    found is the row ``NOT_CONVERGED``; ``result.reason`` (``(...)`` str,
    ``""`` elsewhere) says why, and a single row raises :class:`SolveError`
    with it.
    """
    from ._statics import Equilibrium, closed_form_angles

    T_in = np.asarray(T, float)
    shape = T_in.shape[:-1]
    T = T_in.reshape(-1, T_in.shape[-1])
    batch = T.shape[:-1]
    status = np.asarray(status).reshape(-1).copy()
    active = status == Status.OK
    phi = np.where(active[..., None],
                   closed_form_angles(manipulator, np.where(active[..., None], T, 1.0), kernel=kernel), np.nan)
    phi_free = phi.copy()
    Tsafe = np.where(active[..., None], T, 0.0)
    lam = np.zeros(batch)
    step = np.full(batch, 1.0 / max(1, int(ramp_steps)))
    total_iters = np.zeros(batch, dtype=np.int64)
    failed = np.zeros(batch, dtype=bool)
    snaps = np.zeros(batch, dtype=np.int64)
    stable = np.ones(batch, dtype=bool)  # tensions alone: every joint has positive stiffness
    while True:
        todo = active & ~failed & (lam < 1.0)
        if not todo.any():
            break
        target = np.where(todo, np.minimum(1.0, lam + step), lam)
        x, conv, it, res, st = _newton(manipulator, Tsafe, np.where(todo[..., None], phi, 0.0), loads, target, todo,
                                       tol, max_iter, max_step=0.25, kernel=kernel)
        total_iters += np.where(todo, it, 0)
        jump = np.max(np.abs(x - np.where(todo[..., None], phi, 0.0)), axis=-1)
        # stay on the stable branch; accept an unstable state only once the step cannot shrink further
        keeps_branch = st | ~stable | (step <= min_step)
        ok = todo & conv & (jump <= max_jump) & keeps_branch
        stable[ok] = st[ok]
        phi[ok] = x[ok]
        lam[ok] = target[ok]
        bad = todo & ~ok
        step[bad] /= 2
        stuck = bad & (step < min_step)
        step[ok] = np.minimum(2 * step[ok], 1.0)
        # the branch ends here: snap through to the stable equilibrium the potential descends to, and go on
        S = np.flatnonzero(stuck & (snaps < max_snaps))
        if S.size:
            xs, cs, its, _, _ = _descend(manipulator, Tsafe[S], phi[S], loads, target[S], tol, kernel=kernel)
            total_iters[S] += its
            snaps[S] += 1
            got = S[cs]
            phi[got], lam[got], stable[got], step[got] = xs[cs], target[got], True, 4 * min_step
            stuck[got] = False
        failed |= stuck
    reason = np.full(batch, "", dtype=object)
    F = np.flatnonzero(active & failed)
    if F.size:
        # last resort: the descent at the full load, from the last continuation state, then from the load-free one
        one = np.ones(F.size)
        tries = [_descend(manipulator, Tsafe[F], start, loads, one, tol, kernel=kernel) for start in (phi[F], phi_free[F])]
        found = np.zeros(F.size, dtype=bool)
        for xs, cs, its, _, _ in tries:
            total_iters[F] += its
            use = cs & ~found
            phi[F[use]] = xs[use]
            found |= use
        failed[F[found]] = False
        lam[F[found]] = 1.0
        stable[F[found]] = True
        lost = ~found
        if lost.any():
            best = np.where((tries[1][3] < tries[0][3])[:, None], tries[1][0], tries[0][0])
            reason[F[lost]] = _no_equilibrium_reasons(
                manipulator, Tsafe[F[lost]], loads, lam[F[lost]], best[lost],
                np.minimum(tries[0][3], tries[1][3])[lost], tries[0][4][lost] | tries[1][4][lost], tol, kernel)
    G, _ = _residual(manipulator, Tsafe, np.where(active[..., None], phi, 0.0), loads, np.ones(batch), kernel=kernel)
    residual = np.where(active, np.max(np.abs(G), axis=-1), np.nan)
    converged = active & ~failed
    status[active & failed] = Status.NOT_CONVERGED
    phi[~converged] = np.nan
    if shape == () and int(status[0]) == Status.NOT_CONVERGED:
        raise SolveError(f"the loaded solve did not converge: {reason[0]}")
    n = manipulator.n_joints
    phi = phi.reshape(shape + (n,))
    T_out = T.reshape(shape + (T.shape[-1],))
    converged = converged.reshape(shape)

    def contacts():
        return loaded_contacts(manipulator, np.where(converged[..., None], T_out, np.nan), phi, loads)

    result = Equilibrium(manipulator, T_out, phi, status.reshape(shape), method="loaded", loads=loads,
                         converged=converged, iterations=total_iters.reshape(shape),
                         residual=residual.reshape(shape), _contacts=contacts)
    object.__setattr__(result, "reason", reason.reshape(shape) if shape else str(reason[0]))
    return result


def tendon_capacity(manipulator, T, samples: int = 1441):
    """The largest tendon moment about every joint over ``|phi_k| <= 2 pi``, ``(..., n)`` N m.

    ``max |sum_j T_j dg_jk/dphi_k|``, sampled (the tendon term of ``G_k``
    depends on ``phi_k`` alone); for two equal circles it is the amplitude
    ``r_k |sum_j T_j exp(i psi_jk)|``, reached within the samples to 1e-6.
    """
    T = np.asarray(T, float)
    grid = np.linspace(-2 * np.pi, 2 * np.pi, samples)
    phi = np.broadcast_to(grid[:, None], (samples, manipulator.n_joints))
    g, _ = _tendon_terms(manipulator, T[..., None, :], phi)
    return np.nanmax(np.abs(g), axis=-2)


def _no_equilibrium_reasons(manipulator, T, loads, lam, phi, res, left, tol, kernel="auto"):
    """One true sentence per row on why no stable equilibrium was found (rows of ``T``, ``phi``)."""
    Q, _, _, _ = generalized_forces(manipulator, loads, phi, jacobian=False)
    cap = tendon_capacity(manipulator, T)
    # is the descent's best state next to an equilibrium that is not stable?  (plain Newton from there)
    rows = T.shape[0]
    x, conv, _, _, _ = _newton(manipulator, T, phi, loads, np.ones(rows), np.ones(rows, dtype=bool), tol, 30, 0.25,
                               kernel=kernel)
    _, Kx = _residual(manipulator, T, x, loads, np.ones(rows), kernel=kernel)
    ev = np.linalg.eigvalsh(0.5 * (Kx + np.swapaxes(Kx, -1, -2)))[:, 0]
    out = []
    for i in range(rows):
        text = (f"no stable equilibrium found: the continuation held the stable branch to {lam[i]:.1%} of the "
                f"load; a trust-region descent of the potential at the full load, from there and from the "
                f"load-free state, ")
        if left[i]:
            text += "ran past |phi| = 360 deg (the loads do more work than the tendons can store)"
        elif conv[i] and ev[i] <= 0:
            text += (f"stopped at max|G| = {res[i]:.3g} N m, next to an equilibrium that is not stable (smallest "
                     f"eigenvalue of K's symmetric part {ev[i]:.3g} N m/rad)")
        else:
            text += f"stopped at max|G| = {res[i]:.3g} N m"
        over = np.abs(Q[i]) - cap[i]
        k = int(np.argmax(over))
        if over[k] > 0:
            text += (f"; the load exceeds what the tendons can hold: at the last state tried its moment about "
                     f"joint {k + 1} is {abs(Q[i, k]):.3g} N m, the tendons crossing it make at most "
                     f"{cap[i, k]:.3g} N m at any angle")
        out.append(text)
    return out


def loaded_contacts(manipulator, T, phi, loads):
    """Contact force and pure moment of every joint in the loaded state (disk k's paper frame)."""
    from ._statics import contact_loads

    f0, m0 = contact_loads(manipulator, T, phi)
    _, _, F, W = generalized_forces(manipulator, loads, np.nan_to_num(phi), jacobian=False)
    Rs, _, _ = kin._chain(manipulator, np.nan_to_num(phi), keep_all=True)[:3]
    th = manipulator.joint_orientations
    # paper frame of disk k = disk frame rotated by theta_k about z
    ct, st = np.cos(th), np.sin(th)
    Rz = np.zeros((th.size, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = ct, -st, st, ct, 1.0
    Rp = Rs[..., 1:, :, :] @ Rz  # world_R_paper(k)
    F_loc = np.einsum("...kba,...kb->...ka", Rp, F)
    W_loc = np.einsum("...kba,...kb->...ka", Rp, W)
    forces = f0 - F_loc
    moments = m0 - W_loc
    moments[..., 0] = 0.0
    nanrow = ~np.isfinite(phi).all(axis=-1)
    forces[nanrow] = np.nan
    moments[nanrow] = np.nan
    return forces, moments


def stiffness_matrix(manipulator, T, phi, loads=None):
    """``K = dG/dphi`` ``(..., n, n)`` N m/rad at the given angles (the potential's Hessian)."""
    T = np.asarray(T, float)
    phi = np.asarray(phi, float)
    if loads is None:
        _, kT = _tendon_terms(manipulator, T, phi)
        K = np.zeros(phi.shape + (phi.shape[-1],))
        K[..., np.arange(phi.shape[-1]), np.arange(phi.shape[-1])] = kT
        return K
    _, K = _residual(manipulator, T, phi, loads, np.ones(phi.shape[:-1]))
    return K


def stability(manipulator, T, phi, loads=None):
    """``(stable (...), smallest eigenvalue (...) N m/rad)`` from the symmetric part of ``K``."""
    K = stiffness_matrix(manipulator, T, np.nan_to_num(phi), loads)
    ev = np.linalg.eigvalsh(0.5 * (K + np.swapaxes(K, -1, -2)))[..., 0]
    ev = np.where(np.isfinite(phi).all(axis=-1), ev, np.nan)
    with np.errstate(invalid="ignore"):
        return ev > 0, ev
