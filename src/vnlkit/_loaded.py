"""The coupled solver with external loads: continuation in the load, Newton, and a trust-region fallback.

The model it solves (``G(phi) = 0`` with Jacobian ``K``) is ``_loads``; the
method is derived in docs/model.md ("Loads").
"""

from __future__ import annotations

import numpy as np

from . import _kernels, _kernels_loaded
from ._equilibrium import Equilibrium
from ._errors import SolveError, as_real_array
from ._loads import _point_loads_cached, _residual, generalized_forces, loaded_contacts, tendon_capacity
from ._statics import closed_form_angles
from ._tensions import Status

__all__ = ["solve_loaded", "solve_loaded_compiled"]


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
        conv = (res < tol) & (w[:, 0] > 0)  # (the scaled Ks is congruent to Ks: the same signs of eigenvalues)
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
        # at a saddle (G = 0, not stable: a live row with max|G| < tol) go down the most negative curvature
        saddle = res[I] < tol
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
                 kernel: str = "auto", continued=None):
    """Coupled equilibrium under tensions and loads (see :func:`vnlkit.solve`).

    ``continued``: the compiled continuation of every row, already run by :func:`solve_loaded_compiled`
    (which hands it over where it cannot finish a row), so that it is not run twice.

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
    T_in = np.asarray(T, float)
    shape = T_in.shape[:-1]
    T = T_in.reshape(-1, T_in.shape[-1])
    batch = T.shape[:-1]
    status = np.asarray(status).reshape(-1).copy()
    active = status == Status.OK
    use_kernel = kernel != "numpy" and _kernels_loaded.AVAILABLE and manipulator.equal_circles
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
    residual = None

    def snap(stuck, target):
        # the branch ends here: snap through to the stable equilibrium the potential descends to, and go on
        S = np.flatnonzero(stuck & (snaps < max_snaps))
        if S.size:
            xs, cs, its, _, _ = _descend(manipulator, Tsafe[S], phi[S], loads, target[S], tol, kernel=kernel)
            total_iters[S] += its
            snaps[S] += 1
            got = S[cs]
            phi[got], lam[got], stable[got], step[got] = xs[cs], target[got], True, 4 * min_step
            stuck[got] = False
        failed[stuck] = True

    A = np.flatnonzero(active)
    if use_kernel and A.size:
        # the continuation compiled, row by row (same algorithm); rows whose branch ends come back here
        if continued is None or A.size != batch[0]:
            continued = _kernels_loaded.continuation(
                manipulator, Tsafe[A], phi[A], _point_loads_cached(manipulator, loads), tol=tol, max_iter=max_iter,
                ramp_steps=ramp_steps, max_jump=max_jump, min_step=min_step)
        x, lam[A], step[A], stable[A], total_iters[A], state, res_k, _ = continued
        phi[A] = x
        residual = np.full(batch, np.nan)
        residual[A] = res_k
        ended = np.zeros(batch, dtype=bool)
        ended[A[state == 1]] = True
        snap(ended, np.minimum(1.0, lam + 2 * step))  # the load step that failed (its step was halved since)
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
        snap(stuck, target)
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
    redo = active if residual is None else active & ~np.isfinite(residual)  # the kernel's rows have theirs
    if residual is None:
        residual = np.full(batch, np.nan)
    if redo.any():
        G, _ = _residual(manipulator, Tsafe[redo], phi[redo], loads, np.ones(int(redo.sum())), kernel=kernel)
        residual[redo] = np.max(np.abs(G), axis=-1)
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


def solve_loaded_compiled(manipulator, tensions, loads, *, tol: float = 1e-12, max_iter: int = 30,
                          ramp_steps: int = 1, max_jump: float = 0.35, min_step: float = 1.0 / 1024,
                          max_snaps: int = 8):
    """The common case of :func:`solve_loaded` in one compiled pass: ``(result or None, continuation or None)``.

    It applies (equal circles, numba) when every row's tensions are valid and every row's continuation
    finishes in the kernel within the contact range: then the result is :func:`solve_loaded`'s (the same
    algorithm, tests/test_kernels_loaded.py) with its tip pose filled in.  Otherwise the result is None, and
    the caller runs the general path, which checks and flags the rows and finishes the snap-throughs; where
    the continuation was run, it is returned for that path's ``continued``.
    """
    m = manipulator
    raw = as_real_array(tensions, "tensions")
    nt = m.n_tendons
    if raw.ndim == 0 or raw.shape[-1] != nt:
        return None, None  # the general path raises the ShapeError
    shape = raw.shape[:-1]
    T = np.ascontiguousarray(raw.reshape(-1, nt))
    phi0, _, _, bad = _kernels.closed_form_batch(m, T)  # (its status is check_tensions': codes 1-4 and 7)
    if bad:
        return None, None
    continued = _kernels_loaded.continuation(
        m, T, phi0, _point_loads_cached(m, loads), tol=tol, max_iter=max_iter, ramp_steps=ramp_steps,
        max_jump=max_jump, min_step=min_step)
    phi, _, _, _, iters, state, resid, pose = continued
    if state.any() or not (np.abs(phi) <= m.contact_range).all():
        return None, continued
    phi = phi.reshape(shape + (m.n_joints,))
    out = object.__new__(Equilibrium)  # the hot path of single calls, as vnlkit._frictionless._solve_kernel
    out.__dict__.update(manipulator=m, tensions=raw, joint_angles=phi, status=np.zeros(shape, dtype=np.int8),
                        method="loaded", loads=loads, converged=np.ones(shape, dtype=bool),
                        iterations=iters.reshape(shape), residual=resid.reshape(shape),
                        _contacts=lambda: loaded_contacts(m, raw, phi, loads), input_tensions=None,
                        tip_pose=pose.reshape(shape + (4, 4)),
                        reason=np.full(shape, "", dtype=object) if shape else "")
    return out, continued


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
