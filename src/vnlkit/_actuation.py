"""Displacement actuation: elastic tendons driven by actuator displacements, slack, motor-space inverse.

A motor sets a tendon's *displacement* ``delta_j`` (m, + = pulled in: pulley
angle x radius), not its tension.  Tendon j is elastic, of axial stiffness
``k_j`` (N/m, the whole tendon from its actuator to its knot) and pretension
``T0_j`` (N, its tension with the manipulator straight and zero displacement).
Its tension is

.. math:: T_j = \\max\\big(0,\\ T0_j + k_j (\\delta_j + \\Delta l_j(\\phi))\\big)

with ``Delta l_j`` the change of its path length inside the manipulator from the
straight pose (:func:`vnlkit.tendon_length_changes`; a tendon cannot push, so a
negative bracket is a slack tendon at 0 N).  The equilibrium is a stationary
point of the total potential

.. math:: U(\\phi) = \\sum_j \\frac{k_j}{2} \\max(0, T0_j/k_j + \\delta_j + \\Delta l_j(\\phi))^2 + U_{loads}(\\phi),

``dU/dphi_k = sum_j T_j dg_jk/dphi_k - Q_k`` (the tension model's joint balance,
with tensions that now depend on every joint the tendon crosses: the joints
couple even without loads) and Hessian
``sum_j T_j d2(Delta l_j) + sum_{taut j} k_j (d Delta l_j)(d Delta l_j)^T - dQ/dphi``.
Newton with that Hessian from the straight pose, with continuation in the
displacements (and loads), on the stable branch.  The derivation is in
``docs/model.md``, section 7.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _faces, _kernels_friction
from . import _kinematics as kin
from ._errors import ShapeError, SolveError, VnlkitError, as_real_array
from ._equilibrium import Equilibrium
from ._statics import contact_loads
from ._tensions import STATUS_MESSAGES, Status

__all__ = ["ActuationError", "DisplacementEquilibrium", "ActuatorSolution", "solve_displacements",
           "displacements_for_angles", "displacements_for_tip", "elastic_tensions"]


class ActuationError(VnlkitError):
    """Displacement-actuation input that cannot be solved: a tendon without a stiffness, non-finite displacements."""


# ---------------------------------------------------------------------------------------------- parameters
def _elastic(m, stiffnesses=None, pretensions=None):
    """``(k (n_tendons,) N/m, T0 (n_tendons,) N)``: the manipulator's, or the given ones; every tendon needs a k."""
    if stiffnesses is None and pretensions is None:  # the manipulator's own: checked once
        cache = m.__dict__.setdefault("_kernel_cache", {})
        if "elastic" not in cache:
            cache["elastic"] = _check_elastic(m, None, None)
        return cache["elastic"]
    return _check_elastic(m, stiffnesses, pretensions)


def _check_elastic(m, stiffnesses, pretensions):
    nt = m.n_tendons
    given = stiffnesses is not None
    k = as_real_array(stiffnesses, "stiffnesses") if given else m.tendon_stiffnesses
    if k is None:
        raise ActuationError(
            f"tendons[0] has no stiffness (the manipulator {m.name or ''} gives none): a displacement solve needs "
            f"every tendon's `stiffness_N_per_mm` in the file (or `stiffnesses=` in N/m, --stiffness-N-per-mm)".replace("  ", " "))
    if k.shape != (nt,):
        raise ShapeError(f"Expected `stiffnesses` to have shape ({nt},) (one per tendon), got {k.shape}")
    for j, v in enumerate(k):
        if np.isnan(v) and not given:
            raise ActuationError(f"tendons[{j}] has no stiffness: a displacement solve needs every tendon's "
                                 f"`stiffness_N_per_mm` in the file (or `stiffnesses=` in N/m, --stiffness-N-per-mm)")
        if not (np.isfinite(v) and v > 0):
            raise ActuationError(f"tendons[{j}]: stiffness must be positive and finite, got {v} N/m")
    T0 = as_real_array(pretensions, "pretensions") if pretensions is not None else m.tendon_pretensions
    if T0 is None:
        T0 = np.zeros(nt)
    if T0.shape != (nt,):
        raise ShapeError(f"Expected `pretensions` to have shape ({nt},) (one per tendon), got {T0.shape}")
    for j, v in enumerate(T0):
        if not (np.isfinite(v) and v >= 0):
            raise ActuationError(f"tendons[{j}]: pretension must be non-negative and finite, got {v} N")
    return k, T0


def _setup(manipulator, loads):
    """The manipulator and its loads (the file's by default; None when they apply nothing), as the inverse does."""
    from ._inverse import _setup as setup

    return setup(manipulator, loads)


def _straight_spans(m):
    cache = m.__dict__.setdefault("_kernel_cache", {})
    if "spans0" not in cache:
        cache["spans0"] = _faces.span_terms(m, np.zeros(m.n_joints))[0]
    return cache["spans0"]


def length_changes(m, phi):
    """``Delta l_j(phi)`` ``(..., n_tendons)`` m from :func:`vnlkit.span_terms` (the model's own path)."""
    g = _faces.span_terms(m, phi)[0]
    return (g - _straight_spans(m)).sum(axis=-1)


def elastic_tensions(manipulator, displacements, joint_angles, *, stiffnesses=None, pretensions=None):
    """Tendon tensions at given displacements and joint angles, ``(..., n_tendons)`` N (0 where slack).

    ``T_j = max(0, T0_j + k_j (delta_j + Delta l_j(phi)))`` -- the constitutive law of
    :func:`solve_displacements`, for any (not necessarily equilibrium) angles.
    """
    from ._io import load

    m = load(manipulator)
    k, T0 = _elastic(m, stiffnesses, pretensions)
    e = T0 / k + as_real_array(displacements, "displacements") + length_changes(
        m, as_real_array(joint_angles, "joint_angles"))
    return k * np.maximum(e, 0.0)


# ---------------------------------------------------------------------------------------------- the model
class _Model:
    """Energy, gradient and Hessian of ``U`` for rows of ``c = T0/k + delta`` ``(B, m)`` and load scales ``(B,)``."""

    def __init__(self, m, k, loads):
        from ._loads import _point_loads

        self.m, self.k, self.loads = m, k, loads
        self.g0 = _straight_spans(m)
        self.potential = True
        if loads is not None:
            self.bodies, self.local, self.forces, moments = _point_loads(m, loads)
            self.potential = not np.any(moments)  # a world-fixed moment has no potential

    def evaluate(self, phi, c, s, hessian=True):
        """``U (B,), G (B, n), H (B, n, n) or None, T (B, m), taut (B, m)``."""
        m, k = self.m, self.k
        g, g1, g2 = _faces.span_terms(m, phi)
        e = c + (g - self.g0).sum(axis=-1)
        taut = e > 0
        T = np.where(taut, k * e, 0.0)
        U = 0.5 * np.sum(np.where(taut, k * e * e, 0.0), axis=-1)
        G = np.einsum("bj,bjk->bk", T, g1)
        # the round-off floor of G: each tension is k (c + sum g - sum g0), good to a few ulps of its terms
        ulp = 8 * np.finfo(float).eps * np.where(taut, k * (np.abs(c) + (g + self.g0).sum(axis=-1)) + T, 0.0)
        self.floor = np.einsum("bj,bjk->b", ulp, np.abs(g1))
        H = None
        if hessian:
            n = m.n_joints
            H = np.einsum("bj,bjk,bjl->bkl", np.where(taut, k, 0.0), g1, g1)
            H[:, np.arange(n), np.arange(n)] += np.einsum("bj,bjk->bk", T, g2)
        if self.loads is not None:
            from ._loads import generalized_forces

            Q, D, _, _ = generalized_forces(m, self.loads, phi, jacobian=hessian)
            G = G - s[:, None] * Q
            if hessian:
                H = H - s[:, None, None] * D
            if self.potential and self.bodies.size:
                P = kin.disk_poses(m, phi)[:, self.bodies]  # (B, P, 4, 4)
                pw = np.einsum("bpij,pj->bpi", P[..., :3, :3], self.local) + P[..., :3, 3]
                U = U - s * np.einsum("bpi,pi->b", pw, self.forces)
        return U, G, H, T, taut

    def slack_joints(self, taut):
        """``(B, n)`` bool: every tendon crossing the joint is slack."""
        return ~(taut @ self.m.crossing)  # (bool matmul: any taut tendon crossing)

    def min_eig(self, H, taut):
        """Smallest eigenvalue of the symmetric part; without loads a slack joint's empty row is left out."""
        Hs = 0.5 * (H + np.swapaxes(H, -1, -2))
        if self.loads is None:
            b, kk = np.nonzero(self.slack_joints(taut))
            if b.size:  # an empty (decoupled) row: not a direction of the potential; leave it out
                big = np.abs(Hs).max(axis=(-1, -2))
                Hs = Hs.copy()
                Hs[b, kk, kk] = np.where(big[b] > 0, big[b], 1.0)
        return np.linalg.eigvalsh(Hs)[..., 0]


def _newton(model, phi0, c, s, tol, max_iter, max_step):
    """Newton on ``G = 0`` for every row; shifted to descend ``U`` where ``H`` is not positive definite, with an
    Armijo line search on ``U`` (when the loads have a potential).  Returns ``phi, converged, iterations,
    min_eigenvalue`` (of the symmetric part of ``H`` at the last point)."""
    phi = phi0.copy()
    B, n = phi.shape
    iters = np.zeros(B, dtype=np.int64)
    conv = np.zeros(B, dtype=bool)
    lam = np.full(B, np.nan)
    todo = np.ones(B, dtype=bool)
    eye = np.eye(n)
    for it in range(max_iter + 1):
        rows = np.flatnonzero(todo)
        if rows.size == 0:
            break
        U, G, H, _, taut = model.evaluate(phi[rows], c[rows], s[rows])
        r = np.max(np.abs(G), axis=1)
        tol_r = np.maximum(tol, model.floor)
        lam[rows] = model.min_eig(H, taut)
        done = (r < tol_r) | ~np.isfinite(r)
        conv[rows[done]] = r[done] < tol_r[done]
        todo[rows[done]] = False
        if it == max_iter:
            break
        keep = ~done
        rows, U, G, H = rows[keep], U[keep], G[keep], H[keep]
        if rows.size == 0:
            break
        Hs = 0.5 * (H + np.swapaxes(H, -1, -2))
        size = np.maximum(np.abs(np.diagonal(Hs, axis1=-2, axis2=-1)).mean(axis=1), 1e-300)
        lm = np.linalg.eigvalsh(Hs)[..., 0]
        mu = np.where(lm > 1e-9 * size, 0.0, 1e-3 * size - lm)
        dx = -np.linalg.solve(H + mu[:, None, None] * eye, G[..., None])[..., 0]
        big = np.max(np.abs(dx), axis=1, keepdims=True)
        dx = dx * np.minimum(1.0, max_step / np.maximum(big, 1e-300))
        t = np.ones(rows.size)
        if model.potential:
            slope = np.einsum("bk,bk->b", G, dx)
            pend = np.arange(rows.size)
            for _ in range(30):
                Ut = model.evaluate(phi[rows[pend]] + t[pend, None] * dx[pend], c[rows[pend]], s[rows[pend]],
                                    hessian=False)[0]
                ok = Ut <= U[pend] + 1e-4 * t[pend] * slope[pend] + 1e-13 * np.abs(U[pend]) + 1e-300
                pend = pend[~ok]
                if pend.size == 0:
                    break
                t[pend] /= 2
        phi[rows] += t[:, None] * dx
        iters[rows] += 1
    return phi, conv, iters, lam


def _continuation(model, c0, dc, loads_on, *, tol, max_iter, ramp_steps, max_jump, min_step):
    """From straight: the pretension state (``c0``, no load), then ``c0 + lam dc`` and the loads ramped to 1."""
    B, n = c0.shape[0], model.m.n_joints
    phi, conv0, it0, lam0 = _newton(model, np.zeros((B, n)), c0, np.zeros(B), tol, 4 * max_iter, 0.25)
    total = it0.copy()
    failed = ~conv0
    stable = np.where(np.isfinite(lam0), lam0 > 0, True)
    lam = np.zeros(B)
    step = np.full(B, 1.0 / max(1, int(ramp_steps)))
    need = np.any(dc != 0, axis=1) | loads_on
    lam[~need] = 1.0
    while True:
        todo = ~failed & (lam < 1.0)
        rows = np.flatnonzero(todo)
        if rows.size == 0:
            break
        target = np.minimum(1.0, lam[rows] + step[rows])
        x, conv, it, lm = _newton(model, phi[rows], c0[rows] + target[:, None] * dc[rows],
                                     target if loads_on else np.zeros_like(target),
                                     tol, max_iter, 0.25)
        total[rows] += it
        jump = np.max(np.abs(x - phi[rows]), axis=1)
        st = lm > 0
        keeps = st | ~stable[rows] | (step[rows] <= min_step)
        ok = conv & (jump <= max_jump) & keeps
        good, bad = rows[ok], rows[~ok]
        stable[good] = st[ok]
        phi[good] = x[ok]
        lam[good] = target[ok]
        step[good] = np.minimum(2 * step[good], 1.0)
        step[bad] /= 2
        failed[bad[step[bad] < min_step]] = True
    return phi, ~failed, total


# ---------------------------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class DisplacementEquilibrium(Equilibrium):
    """The equilibrium under actuator displacements: an :class:`~vnlkit.Equilibrium` with the solved tensions.

    Extra attributes
    ----------------
    displacements : ndarray, shape (..., n_tendons)
        m, as given (+ = pulled in).
    slack : ndarray of bool, shape (..., n_tendons)
        The tendon went slack (``T0 + k (delta + Delta l) <= 0``): it carries 0 N.
    stiffnesses, pretensions : ndarray, shape (n_tendons,)
        N/m and N, the tendons' ``k`` and ``T0`` used.

    ``.tensions`` are the solved tensions (N, 0 where slack, NaN in rejected rows);
    ``.stable`` / ``.min_eigenvalue`` come from :attr:`tendon_stiffness_matrix`, the Hessian of the elastic
    potential (with the ``k a a^T`` terms of the taut tendons; with friction the symmetric part of the
    sliding branch's tangent stiffness).
    """

    displacements: np.ndarray | None = None
    slack: np.ndarray | None = None
    stiffnesses: np.ndarray | None = None
    pretensions: np.ndarray | None = None
    _slack_joints: np.ndarray | None = field(default=None, repr=False)

    @cached_property
    def _stability(self):
        m = self.manipulator
        phi = np.asarray(self.joint_angles, float)
        shape = phi.shape[:-1]
        ph = np.nan_to_num(phi.reshape(-1, m.n_joints))
        loads = self.loads
        from ._loads import is_zero

        loads = None if loads is None or is_zero(loads) else loads
        model = _Model(m, self.stiffnesses, loads)
        c = self.pretensions / self.stiffnesses + np.nan_to_num(self.displacements.reshape(-1, m.n_tendons))
        _, _, H, _, taut = model.evaluate(ph, c, np.ones(ph.shape[0]))
        ev = model.min_eig(H, taut)
        ev = np.where(np.isfinite(phi.reshape(-1, m.n_joints)).all(axis=1), ev, np.nan).reshape(shape)
        with np.errstate(invalid="ignore"):
            return ev > 0, ev

    @property
    def elastic_energy(self) -> np.ndarray:
        """``(...)`` J: the energy the cables store, ``sum_j T_j^2 / (2 k_j)`` (NaN in rejected rows)."""
        T = np.asarray(self.tensions, float)
        return np.sum(T * T / (2.0 * self.stiffnesses), axis=-1)

    @cached_property
    def tendon_stiffness_matrix(self) -> np.ndarray:
        """``(..., n_joints, n_joints)`` N m/rad: the joint stiffness under displacement control (the potential's
        Hessian, ``sum_j T_j d2l_j + sum_taut k_j dl_j dl_j^T - dQ/dphi``; with friction the sliding branch's
        tangent stiffness ``dG/dphi``, not symmetric, docs/model.md section 7).  NaN in rows that are not OK
        (with friction) or not finite."""
        if self._extra is not None and "stiffness" in self._extra:  # with friction: the branch's, from the solve
            return self._extra["stiffness"]
        m = self.manipulator
        phi = np.asarray(self.joint_angles, float)
        from ._loads import is_zero

        loads = None if self.loads is None or is_zero(self.loads) else self.loads
        model = _Model(m, self.stiffnesses, loads)
        ph = phi.reshape(-1, m.n_joints)
        c = self.pretensions / self.stiffnesses + self.displacements.reshape(-1, m.n_tendons)
        H = model.evaluate(np.nan_to_num(ph), np.nan_to_num(c), np.ones(ph.shape[0]))[2]
        H[~np.isfinite(ph).all(axis=1)] = np.nan
        return H.reshape(phi.shape + (m.n_joints,))

    def errors(self) -> list[tuple[tuple, str]]:
        """``[(index, message), ...]`` for every rejected row of the batch."""
        out = []
        m = self.manipulator
        for idx in zip(*np.nonzero(self.status)) if self.status.ndim else ([()] if self.status else []):
            code = int(self.status[idx])
            if code == Status.NONFINITE_DISPLACEMENT:
                d = np.asarray(self.displacements)[idx]
                j = int(np.flatnonzero(~np.isfinite(d))[0])
                msg = f"displacements[{j}] is {d[j]}; displacements must be finite"
            elif code == Status.SLACK_JOINT and self._slack_joints is not None:
                msg = _slack_message(m, self._slack_joints[idx], self.slack[idx])
            else:
                msg = STATUS_MESSAGES[code]
            out.append((tuple(int(i) for i in idx), msg))
        return out


def _slack_message(m, slack_joints, slack):
    k = int(np.flatnonzero(slack_joints)[0]) + 1
    crossing = np.flatnonzero(m.crossing[:, k - 1]).tolist()
    gone = np.flatnonzero(slack).tolist()
    return (f"joint {k} is slack: every tendon crossing it ({crossing}) went slack (tendons {gone} carry 0 N), "
            f"so its angle is undefined (NaN)")


def _solve_kernel(m, raw, D, finite, k, T0, shape, given):
    """Without loads on equal circles: the convex potential's minimum through the compiled kernel.

    (The load-free balance is the tension model's at the solved tensions, so the angles stay in the contact
    range, section 2 of docs/model.md: no range check.)
    """
    from ._kernels_friction import displacement_batch

    nt, n = m.n_tendons, m.n_joints
    phi, pose, T, st, iters, residual = displacement_batch(m, T0 / k + D, k)
    if not finite.all():
        st[~finite] = Status.NONFINITE_DISPLACEMENT
    redo = np.flatnonzero(st == Status.NOT_CONVERGED)
    if redo.size:  # (a tendon on the verge of slack at the minimum can leave Newton hopping): the reference path
        ref = solve_displacements(m, D[redo], kernel="numpy", stiffnesses=k, pretensions=T0)
        phi[redo], T[redo], st[redo] = ref.joint_angles, ref.tensions, ref.status
        iters[redo], residual[redo] = ref.iterations, ref.residual
        pose[redo] = ref.tip_pose
    conv = (st == Status.OK) | (st == Status.SLACK_JOINT)
    slack = T <= 0  # (False where NaN)
    # the kernel leaves NaN exactly at the joints every crossing tendon leaves slack (and those above)
    slack_j = np.isnan(phi) & (st == Status.SLACK_JOINT)[:, None]
    phi_o = phi.reshape(shape + (n,))
    T_o = T.reshape(shape + (nt,))
    res = object.__new__(DisplacementEquilibrium)
    # a plain instance dict (fields not set take the dataclass defaults), as the tension kernel does
    res.__dict__.update(
        manipulator=m, tensions=T_o, joint_angles=phi_o, status=st.reshape(shape), method="displacement",
        loads=given, converged=conv.reshape(shape) if shape else bool(conv[0]),
        iterations=iters.reshape(shape) if shape else int(iters[0]),
        residual=residual.reshape(shape) if shape else float(residual[0]),
        _contacts=lambda: contact_loads(m, T_o, phi_o), displacements=raw, slack=slack.reshape(shape + (nt,)),
        stiffnesses=k, pretensions=T0, _slack_joints=slack_j.reshape(shape + (n,)), tip_pose=pose.reshape(shape + (4, 4)))
    return res


def _single_fast(m, delta):
    """One row on the compiled kernel with as few steps around it as possible; None where the general path
    must decide (non-finite input, a row the kernel hands to the reference)."""
    from ._kernels_friction import displacement_batch

    k, T0 = _elastic(m)
    n = m.n_joints
    phi, pose, T, st, iters, residual = displacement_batch(m, (T0 / k + delta)[None], k)
    code = int(st[0])
    if code not in (Status.OK, Status.SLACK_JOINT):
        return None
    T1, phi1 = T[0], phi[0]
    res = object.__new__(DisplacementEquilibrium)
    res.__dict__.update(
        manipulator=m, tensions=T1, joint_angles=phi1, status=st.reshape(()), method="displacement",
        loads=m.loads, converged=True, iterations=int(iters[0]), residual=float(residual[0]),
        _contacts=lambda: contact_loads(m, T1, phi1), displacements=delta, slack=T1 <= 0,
        stiffnesses=k, pretensions=T0, _slack_joints=np.isnan(phi1) if code else np.zeros(n, dtype=bool),
        tip_pose=pose[0])
    return res


def _round_off_slack(res):
    """A tendon whose solved tension is below the round-off of its own terms is slack (in place, no friction).

    ``T = k (c + dl)`` is good to a few ulps of ``k (|c| + l)`` (l the tendon's length in the manipulator);
    a minimum where every tendon crossing a joint ends at that floor is the flat valley of a joint all of whose
    tendons went slack, and its angle is undefined: the row becomes ``SLACK_JOINT`` as an exactly slack one.
    Floor: ``64 eps (T0 + k (|delta| + L))``, L the manipulator's length (3e-12 N for 2 N/mm, 1 mm, 0.1 m).
    """
    m = res.manipulator
    T = np.asarray(res.tensions)
    if T.size == 0:
        return res
    shape = T.shape[:-1]
    T2 = T.reshape(-1, m.n_tendons)
    st = np.asarray(res.status).reshape(-1)
    D = np.nan_to_num(np.asarray(res.displacements, dtype=float)).reshape(-1, m.n_tendons)
    floor = 64 * np.finfo(float).eps * (res.pretensions + res.stiffnesses * (np.abs(D) + float(np.sum(m.disk_lengths))))
    with np.errstate(invalid="ignore"):
        faint = (T2 > 0) & (T2 <= floor)
    if not faint.any():
        return res
    taut = (T2 > floor)
    slack_j = ~(taut @ m.crossing)
    hit = (st == Status.OK) & slack_j.any(axis=1)
    if not hit.any():
        return res
    rows = np.flatnonzero(hit)
    loaded = res.loads is not None and not _is_zero_loads(res.loads)
    phi = np.array(res.joint_angles, dtype=float).reshape(-1, m.n_joints)
    T_new = T2.copy()
    T_new[rows] = np.where(taut[rows], T2[rows], 0.0)
    if loaded:  # loads above a floppy joint make every joint undefined (as solve_displacements' numpy path)
        phi[rows] = np.nan
        T_new[rows] = np.nan
    else:
        phi[rows] = np.where(slack_j[rows], np.nan, phi[rows])
    st = st.copy()
    st[rows] = Status.SLACK_JOINT
    sl = np.array(res.slack).reshape(-1, m.n_tendons).copy()
    sl[rows] = ~taut[rows]
    sj = np.zeros_like(slack_j) if res._slack_joints is None else np.array(res._slack_joints).reshape(slack_j.shape)
    sj[rows] = slack_j[rows]
    d = res.__dict__
    d.update(tensions=T_new.reshape(T.shape), joint_angles=phi.reshape(shape + (m.n_joints,)),
             status=st.reshape(shape), slack=sl.reshape(T.shape), _slack_joints=sj.reshape(shape + (m.n_joints,)))
    for name in ("tip_pose", "disk_poses"):  # computed again from the new angles when read
        d.pop(name, None)
    T_o, phi_o = d["tensions"], d["joint_angles"]
    if loaded:
        from ._loads import loaded_contacts

        d["_contacts"] = lambda: loaded_contacts(m, T_o, phi_o, res.loads)
    else:
        d["_contacts"] = lambda: contact_loads(m, T_o, phi_o)
    return res


def _is_zero_loads(loads):
    from ._loads import is_zero

    return is_zero(loads)


def solve_displacements(manipulator, displacements, loads=None, *, stiffnesses=None, pretensions=None,
                        tol: float = 1e-13, max_iter: int = 40, ramp_steps: int = 1, max_jump: float = 0.35,
                        min_step: float = 1.0 / 1024, kernel: str = "auto", friction=None,
                        sliding=None) -> DisplacementEquilibrium:
    """Static equilibrium under actuator displacements of elastic tendons (and optional loads).

    Parameters
    ----------
    manipulator : Manipulator or str
        With every tendon's stiffness (``stiffness_N_per_mm`` in the file,
        :attr:`Manipulator.tendon_stiffnesses` N/m) and optional pretensions.
    displacements : array_like, shape (..., n_tendons)
        ``delta``, m: how far each actuator has pulled its tendon in (+) or paid
        it out (-) from the straight, pretensioned state.
    loads : Loads, optional
        External loads (coupled with the elastic tendons); by default the
        manipulator's own, ``vnlkit.Loads()`` for none.
    stiffnesses, pretensions : array_like, shape (n_tendons,), optional
        N/m and N, instead of the manipulator's.
    tol : float
        N m: converged rows have ``max |dU/dphi| < tol`` (or below the round-off floor of the tensions, for very
        stiff tendons).
    max_iter, ramp_steps, max_jump, min_step :
        Newton iterations per continuation step (40), initial steps of the ramp (1),
        largest accepted change of a joint angle per step (0.35 rad), smallest step (1/1024);
        with friction they also serve the frictionless start.
    kernel : {"auto", "numpy"}
        Without loads on equal circles ``"auto"`` runs the compiled kernel (the
        potential is convex there: Newton from straight, no continuation);
        ``"numpy"`` the reference path (the same numbers to 1e-12).
    friction : float or array_like, shape (n_tendons,), optional
        Capstan coefficients at the hole edges (default: the manipulator's
        ``tendon_friction``; zero or none is the frictionless solve, exactly).
        The equilibrium is then on a sliding branch (docs/model.md, section 7,
        "With friction"): ``.tensions`` are the actuator-side tensions
        ``max(0, T0 + k (delta + dl))`` and ``.span_tensions`` the capstan
        losses along each tendon.
    sliding : array_like, shape (..., n_tendons), optional
        With friction: +1 (the tendon slides toward its actuator at every
        hole) or -1 (away) per tendon; ``None`` takes each tendon's direction
        from the sign of its length change in the frictionless solution (a
        monotone drive from straight: a shortening path is drawn out toward
        the actuator).

    Returns
    -------
    DisplacementEquilibrium
        An :class:`~vnlkit.Equilibrium` (joint angles, tip pose, contact loads,
        status, stability, ...) with ``.tensions`` the solved tensions
        ``(..., n_tendons)`` N, ``.slack`` ``(..., n_tendons)`` bool and
        ``.displacements``.  A joint that every crossing tendon leaves slack has
        no defined angle: NaN there (and above it; everywhere under loads), status
        ``SLACK_JOINT``.  Rows with non-finite displacements get status
        ``NONFINITE_DISPLACEMENT``; the others are computed.

    Raises
    ------
    ActuationError
        A tendon has no stiffness (named), or a single (1-D) row of
        displacements is not finite.
    ShapeError
        The last axis of ``displacements`` is not ``n_tendons`` long.
    SolveError
        A single row did not converge.

    Examples
    --------
    >>> import vnlkit
    >>> m = vnlkit.load("paper-2").replace(tendon_stiffnesses=[2e3] * 4, tendon_pretensions=[1.0] * 4)
    >>> res = vnlkit.solve_displacements(m, [1e-3, -1e-3, -1e-3, -1e-3])   # mm: pull tendon 0, pay the rest out
    >>> np.round(np.degrees(res.joint_angles[:2]), 3).tolist(), np.round(res.tensions, 4).tolist()
    ([0.0, 3.989], [1.098, 0.0, 0.9965, 0.0])
    >>> res.slack.tolist(), int(res.status)
    ([False, True, False, True], 0)
    """
    from ._loads import loaded_contacts

    if kernel not in ("auto", "numpy"):
        raise ValueError(f"Expected `kernel` to be 'auto' or 'numpy', got {kernel!r}")
    m = _io_load(manipulator)
    if (friction is None and m.tendon_friction is None and loads is None and m.loads is None and kernel == "auto"
            and stiffnesses is None and pretensions is None and tol == 1e-13 and max_iter == 40
            and type(displacements) is np.ndarray and displacements.shape == (m.n_tendons,)
            and displacements.dtype == float and _kernels_friction.supported(m)):
        res = _single_fast(m, displacements)  # one row, the common case of a control loop: lean
        if res is not None:
            return _round_off_slack(res)
    if friction is not None or m.tendon_friction is not None:
        from ._friction import friction_coefficients

        mu = friction_coefficients(m, friction)
        if mu is not None:
            return _solve_friction(manipulator, displacements, loads, mu, sliding, stiffnesses=stiffnesses,
                                   pretensions=pretensions, tol=tol, max_iter=max_iter, ramp_steps=ramp_steps,
                                   max_jump=max_jump, min_step=min_step, kernel=kernel)
    given = loads
    m, loads = _setup(manipulator, loads)
    given = given if given is not None else m.loads  # what the result reports (the file's unless given)
    k, T0 = _elastic(m, stiffnesses, pretensions)
    raw = as_real_array(displacements, "displacements")
    nt, n = m.n_tendons, m.n_joints
    if raw.ndim == 0 or raw.shape[-1] != nt:
        raise ShapeError(f"Expected `displacements` to have shape (..., {nt}) (one per tendon of "
                         f"{m.name or 'the manipulator'}), got {raw.shape}")
    shape = raw.shape[:-1]
    D = raw.reshape(-1, nt)
    B = D.shape[0]
    finite = np.isfinite(D).all(axis=1)
    if not shape and not finite[0]:
        j = int(np.flatnonzero(~np.isfinite(D[0]))[0])
        raise ActuationError(f"displacements[{j}] is {D[0, j]}; displacements must be finite (m)")
    if (kernel != "numpy" and loads is None and tol == 1e-13 and max_iter == 40 and _kernels_friction.supported(m)):
        return _round_off_slack(_solve_kernel(m, raw, D, finite, k, T0, shape, given))
    status = np.where(finite, Status.OK, Status.NONFINITE_DISPLACEMENT).astype(np.int8)
    model = _Model(m, k, loads)
    Ds = np.where(finite[:, None], D, 0.0)
    c0 = np.broadcast_to(T0 / k, (B, nt)).copy()
    rows = np.flatnonzero(finite)
    phi = np.full((B, n), np.nan)
    conv = np.zeros(B, dtype=bool)
    iters = np.zeros(B, dtype=np.int64)
    if rows.size:
        p, cv, it = _continuation(model, c0[rows], Ds[rows], loads is not None, tol=tol, max_iter=max_iter,
                                  ramp_steps=ramp_steps, max_jump=max_jump, min_step=min_step)
        phi[rows], conv[rows], iters[rows] = p, cv, it
    c = c0 + Ds
    s1 = np.ones(B)
    # one more Newton step where it helps: converged rows from tol to the round-off floor
    ok = np.flatnonzero(conv)
    if ok.size:
        _, G, H, _, taut = model.evaluate(phi[ok], c[ok], s1[ok])
        full = ~model.slack_joints(taut).any(axis=1) & (model.min_eig(H, taut) > 0)
        ok, G, H = ok[full], G[full], H[full]
        if ok.size:
            x = phi[ok] - np.linalg.solve(H, G[..., None])[..., 0]
            G1 = model.evaluate(x, c[ok], s1[ok], hessian=False)[1]
            better = np.max(np.abs(G1), axis=1) < np.max(np.abs(G), axis=1)
            phi[ok[better]] = x[better]
    _, G, _, T, taut = model.evaluate(np.nan_to_num(phi), c, s1, hessian=False)
    residual = np.where(finite, np.max(np.abs(G), axis=1), np.nan)
    slack_j = model.slack_joints(taut) & finite[:, None]
    status[finite & ~conv] = Status.NOT_CONVERGED
    has_slack = finite & conv & slack_j.any(axis=1)
    status[has_slack] = Status.SLACK_JOINT
    if loads is None:
        phi[slack_j] = np.nan  # the joints every crossing tendon leaves slack (a suffix: the others are defined)
    else:
        phi[has_slack] = np.nan  # loads above a floppy joint make every joint below it undefined too
        T[has_slack] = np.nan
    bad = status != Status.OK
    hard = bad & ~has_slack
    phi[hard] = np.nan
    T[hard] = np.nan
    slack = ~taut
    slack[~finite] = False
    with np.errstate(invalid="ignore"):
        out_of_range = ~(np.abs(phi) <= m.contact_range).all(axis=1) & (status == Status.OK)
    status[out_of_range] = Status.OUT_OF_CONTACT_RANGE
    if not shape and int(status[0]) == Status.NOT_CONVERGED:
        raise SolveError(f"the displacement solve did not converge (residual {float(residual[0]):.3g} N m after "
                         f"{int(iters[0])} Newton iterations)")
    phi_o = phi.reshape(shape + (n,))
    T_o = T.reshape(shape + (nt,))
    conv_o = (conv & (status != Status.NOT_CONVERGED)).reshape(shape)

    def contacts():
        if loads is None:
            return contact_loads(m, T_o, phi_o)
        return loaded_contacts(m, T_o, phi_o, loads)

    return _round_off_slack(DisplacementEquilibrium(
        m, T_o, phi_o, status.reshape(shape), method="displacement", loads=given,
        converged=conv_o, iterations=iters.reshape(shape), residual=residual.reshape(shape), _contacts=contacts,
        displacements=raw, slack=slack.reshape(shape + (nt,)), stiffnesses=k, pretensions=T0,
        _slack_joints=slack_j.reshape(shape + (n,))))


def solve_path(manipulator, tensions=None, displacements=None, *, loads=None, friction=None,
               stick_compliance: float = 1e-6, tol=None, max_iter: int = 60, max_split: int = 8,
               stiffnesses=None, pretensions=None, kernel: str = "auto"):
    """A quasi-static history from straight, with every hole edge sticking or sliding as the motion says.

    The manipulator starts straight (every tension ratio 1); row s of
    ``tensions`` (or of ``displacements``) is the actuators' input at step s.
    Each step solves the joints' balance ``sum_j t_jk dg_jk/dphi_k = Q_k``
    together with the capstan complementarity at every disk's hole
    (docs/model.md, section 8): where the tendon slides through the hole
    toward its actuator the tension ratio sits at ``exp(-mu b)``, away from it
    at ``exp(+mu b)``, and where it does not slide the ratio lies between.
    Stick is regularised by a return mapping: a stuck hole's log tension
    ratio changes by one per ``stick_compliance`` (m) of slide, so a stuck
    shape creeps by about ``stick_compliance x`` the ratio change (a
    micrometre per unit by default).  A step that Newton's method cannot
    finish is split (inputs interpolated linearly) up to ``max_split`` times.

    With ``displacements`` the tendons are elastic (section 7): the actuator
    tension is ``max(0, T0_j + k_j (delta_j + dl_j(phi)))``, the cable's
    compliance lumped between the actuator and the base; a tendon can go
    slack (0 N, its capstans then carry nothing).

    Parameters
    ----------
    manipulator : Manipulator or str
    tensions : array_like, shape (n_steps, n_tendons), optional
        N, every row valid.
    displacements : array_like, shape (n_steps, n_tendons), optional
        m, + = pulled in (instead of ``tensions``); needs every tendon's stiffness.
    loads : Loads, optional
        Constant external loads (default: the manipulator's).
    friction : float or array_like, shape (n_tendons,), optional
        Capstan coefficients (default: the manipulator's ``tendon_friction``; none is frictionless).
    stick_compliance : float
        m, > 0.
    stiffnesses, pretensions : array_like, shape (n_tendons,), optional
        N/m and N, with ``displacements``, instead of the manipulator's.
    tol : float, optional
        N m: the joint-moment residual at which a step is done (default: ``1e-12`` times the sum of the
        actuator tensions times the largest tendon offset).
    max_iter : int
        Newton iterations of each attempt at a step (from the last state, then from the frictionless shape).
    max_split : int
        How many times one step may be split (each failed attempt splits it) before it raises
        :class:`SolveError`.
    kernel : {"auto", "numpy"}
        Without loads on equal circles ``"auto"`` solves each step with the compiled kernel (Newton on the
        angles, every capstan's ratio from its return mapping), falling back to the numpy reference (semismooth
        Newton on angles and ratios) on a step it does not finish.

    Returns
    -------
    Equilibrium
        Batch shape ``(n_steps,)``: ``.joint_angles`` ``(n_steps, n_joints)``, ``.tensions`` (the actuator
        tensions, solved with ``displacements``), ``.span_tensions`` ``(n_steps, n_tendons, n_joints)``,
        contact loads, poses, ..., and

        * ``.slip`` ``(n_steps, n_tendons, n_joints, 2)`` int8: the state of the lower ``[..., 0]`` and
          upper ``[..., 1]`` hole edge of every joint: +1 sliding toward the actuator, -1 away, 0 stuck
          (and 0 where the tendon does not cross; the hole of the knot's disk never slides);
        * ``.actuator_work`` ``(n_steps,)`` J: the actuators' work since step 0, cumulative
          (``-sum_j int T_j dl_j`` for tensions, ``sum_j int T_j d delta_j`` for displacements, trapezoidal
          in the steps);
        * ``.dissipation`` ``(n_steps,)`` J: the friction work at the holes since step 0, cumulative
          (``sum (t_proximal - t_distal) x slide``).  They differ by the loads' work ``int Q . dphi``
          and, with displacements, the change of the elastic energy (``.elastic_energy``): over a
          cycle the actuators' net work is the friction dissipation, >= 0.

        With ``displacements`` a :class:`~vnlkit.DisplacementEquilibrium` (``.slack``, ``.displacements``,
        ``.elastic_energy`` J per step).

    Raises
    ------
    TensionError
        A row of tensions is negative, non-finite or leaves a joint slack (the row is named).
    ActuationError
        Displacements without every tendon's stiffness, or not finite.
    SolveError
        A step did not converge even after splitting, or (displacements) leaves a joint slack: every tendon
        crossing it carries 0 N and its angle is undefined.

    Examples
    --------
    >>> import vnlkit
    >>> up = np.linspace(1.0, 3.0, 11)
    >>> T = np.stack([np.r_[up, up[::-1]], np.ones(22)], axis=-1)   # pull tendon 0 up to 3 N and back
    >>> res = vnlkit.solve_path("paper-1", T, friction=0.1)
    >>> res.joint_angles.shape, res.slip.shape
    ((22, 9), (22, 2, 9, 2))
    >>> bool(abs(res.joint_angles[-1]).max() < 1e-9), bool(res.dissipation[-1] > 0)   # straight again
    (True, True)
    >>> m = vnlkit.load("paper-1").replace(tendon_stiffnesses=[5e3, 5e3], tendon_pretensions=[1.0, 1.0])
    >>> d = np.linspace(0, 4e-4, 9)
    >>> res = vnlkit.solve_path(m, displacements=np.stack([np.r_[d, d[::-1]], np.zeros(18)], -1), friction=0.1)
    >>> bool(res.tensions[8, 0] > res.tensions[8, 1]), bool(res.dissipation[-1] > 0)
    (True, True)
    """
    from ._friction import solve_path as path

    opts = dict(loads=loads, friction=friction, stick_compliance=stick_compliance, tol=tol, max_iter=max_iter,
                max_split=max_split, kernel=kernel)
    if displacements is None or tensions is not None:
        return path(manipulator, tensions, displacements, **opts)  # (tensions, or both: refused there)
    m = _io_load(manipulator)
    k, T0 = _elastic(m, stiffnesses, pretensions)
    raw = as_real_array(displacements, "displacements")
    if raw.ndim == 2 and raw.shape[1] == m.n_tendons:
        bad = np.flatnonzero(~np.isfinite(raw).all(axis=1))
        if bad.size:
            j = int(np.flatnonzero(~np.isfinite(raw[bad[0]]))[0])
            raise ActuationError(f"displacements[{bad[0]}, {j}] is {raw[bad[0], j]}; displacements must be "
                                 f"finite (m)")

    def restart(m, delta, loads):
        from ._loads import Loads

        r = solve_displacements(m, delta[None], loads=loads if loads is not None else Loads(), stiffnesses=k,
                                pretensions=T0)
        return r.joint_angles[0]

    return path(m, None, raw, _elastic=dict(k=k, T0=T0, restart=restart, result=DisplacementEquilibrium), **opts)


def _io_load(manipulator):
    from ._io import load

    return load(manipulator)


def _solve_friction(manipulator, displacements, loads, mu, sliding, *, tol, max_iter, kernel, stiffnesses,
                    pretensions, **options):
    """Displacements with capstan friction on a sliding branch (docs/model.md, section 7, "With friction").

    ``G_k = sum_j t_jk g'_jk - Q_k = 0`` with ``t_jk = T_j(phi) exp(-s_j mu_j beta_jk(phi))`` and the actuator
    tension ``T_j(phi) = max(0, k_j (c_j + dl_j(phi)))``: Newton with the analytic (non-symmetric) Jacobian
    from the frictionless equilibrium, with continuation in ``mu`` where the direct step fails.
    """
    from . import _friction, _loads
    from ._friction import _branch_residual, _newton, _sliding_array, span_contact_loads

    base = solve_displacements(manipulator, displacements, loads, stiffnesses=stiffnesses, pretensions=pretensions,
                               tol=tol, max_iter=max_iter, kernel=kernel, friction=0.0, **options)
    m = base.manipulator
    k, T0 = base.stiffnesses, base.pretensions
    _, use_loads = _setup(m, loads)
    nt, n = m.n_tendons, m.n_joints
    raw = base.displacements  # (float: as_real_array)
    shape = raw.shape[:-1]
    D = raw.reshape(-1, nt)
    B = D.shape[0]
    st = np.asarray(base.status).reshape(-1).copy()
    phi0 = base.joint_angles.reshape(B, n)
    if sliding is None:
        dl = np.nan_to_num(length_changes(m, np.nan_to_num(phi0)))
        s = np.where(dl <= 0, 1.0, -1.0)
    else:
        s = _sliding_array(sliding, raw.shape)
    ms = s * mu
    c = T0 / k + np.nan_to_num(D)
    g0 = _straight_spans(m)
    X = m.crossing
    # a joint every crossing tendon leaves slack (the frictionless answer says which) carries nothing: held
    # at 0 with an identity row, and the slack set must not change
    floppy = np.isnan(phi0) & (st == Status.SLACK_JOINT)[:, None]
    todo = np.flatnonzero((st == Status.OK) | (st == Status.SLACK_JOINT))
    phi = np.where(floppy, 0.0, phi0)

    def tensions(rows, p):
        g = _faces.span_terms(m, p)[0]
        e = c[rows] + (g - g0).sum(axis=-1)
        return k * np.maximum(e, 0.0), k * (e > 0)

    def elastic_part(T, kt, t, p):
        """The Jacobian's ``dT/dphi`` part: each actuator tension follows its path length (``k dl``)."""
        _, g1, _ = _faces.span_terms(m, p)
        ratio = t / np.where(T[..., None] > 0, T[..., None], 1.0)  # (t is 0 where T is)
        return np.einsum("bjk,bjl->bkl", ratio * g1 * kt[..., None], g1)

    def fun_for(frac, rows_all):
        def fun(r, p):
            rows = rows_all[r]
            T, kt = tensions(rows, p)
            G, J, t = _branch_residual(m, T, frac * ms[rows], p, use_loads)
            J = J + elastic_part(T, kt, t, p)
            fl = floppy[rows]
            if fl.any():
                b, kk = np.nonzero(fl)
                G[b, kk] = 0.0
                J[b, kk, :] = 0.0
                J[b, kk, kk] = 1.0
            return G, J
        return fun

    scale = np.maximum(np.nansum(np.abs(base.tensions.reshape(B, nt)), axis=1), np.sum(T0))
    tol_r = np.maximum(1e-13 * scale * float(np.max(m.tendon_offsets)), tol)
    conv = np.zeros(B, dtype=bool)
    iters = np.zeros(B, dtype=np.int64)
    for steps in (1, 4, 16):
        rows = todo[~conv[todo]]
        if not rows.size:
            break
        x = phi[rows].copy()
        good = np.ones(rows.size, dtype=bool)
        for q in range(1, steps + 1):
            x, cv, it, _ = _newton(fun_for(q / steps, rows), x, tol_r[rows], max_iter=4 * max_iter)
            iters[rows] += it
            good &= cv
        phi[rows[good]] = x[good]
        conv[rows[good]] = True
    T, kt = tensions(np.arange(B), phi)
    taut = T > 0
    # the floppy joints stay floppy: none of their tendons was pulled taut
    slack_j = ~(taut @ X)
    changed = (slack_j != floppy).any(axis=1)
    failed = np.isin(np.arange(B), todo) & (~conv | changed)
    st[failed] = Status.NOT_CONVERGED
    if not shape and failed[0]:
        raise SolveError("the displacement solve with friction did not converge")
    ok_rows = (st == Status.OK) | (st == Status.SLACK_JOINT)
    G, J, t = _branch_residual(m, T, ms, phi, use_loads)
    J = J + elastic_part(T, kt, t, phi)  # the stiffness under displacement control (as the Newton's Jacobian)
    phi = np.where(floppy | ~ok_rows[:, None], np.nan, phi)
    if use_loads is not None:
        phi[st == Status.SLACK_JOINT] = np.nan
    T = np.where(ok_rows[:, None], T, np.nan)
    t = np.where(ok_rows[:, None, None], t, np.nan)
    J = np.where((st == Status.OK)[:, None, None], J, np.nan)
    residual = np.where(ok_rows, np.max(np.abs(np.where(floppy, 0.0, G)), axis=1), np.nan)
    if use_loads is not None:
        out = (st == Status.OK) & ~(np.abs(phi) <= m.contact_range).all(axis=1)  # (NaN compares False)
        st[out] = Status.OUT_OF_CONTACT_RANGE
    solved = np.isin(np.arange(B), todo) & ~failed  # (rows the frictionless solve did not finish are not)
    phi_o = phi.reshape(shape + (n,))
    T_o = T.reshape(shape + (nt,))
    t_o = t.reshape(shape + (nt, n))
    extra = dict(span_tensions=t_o, friction=mu, sliding=s.reshape(shape + (nt,)), stiffness=J.reshape(shape + (n, n)))
    res = DisplacementEquilibrium(
        m, T_o, phi_o, st.reshape(shape), method="displacement", loads=base.loads,
        converged=solved.reshape(shape) if shape else bool(solved[0]),
        iterations=iters.reshape(shape) if shape else int(iters[0]),
        residual=residual.reshape(shape) if shape else float(residual[0]),
        _contacts=lambda: span_contact_loads(m, t_o, phi_o, use_loads), _extra=extra, displacements=raw,
        slack=(~taut & np.isfinite(D).all(axis=1)[:, None]).reshape(shape + (nt,)), stiffnesses=k, pretensions=T0,
        _slack_joints=(floppy & ok_rows[:, None]).reshape(shape + (n,)))
    Kn = np.nan_to_num(J)
    ev = np.linalg.eigvalsh(0.5 * (Kn + np.swapaxes(Kn, -1, -2)))[..., 0]
    ev = np.where(st == Status.OK, ev, np.nan)
    res.__dict__["_stability"] = ((ev > 0).reshape(shape), ev.reshape(shape))  # (NaN compares False)
    del _friction, _loads
    return res


# ---------------------------------------------------------------------------------------------- inverse
@dataclass(frozen=True)
class ActuatorSolution:
    """Actuator displacements that hold a wanted shape (:func:`displacements_for_angles`, :func:`displacements_for_tip`).

    Attributes
    ----------
    displacements : ndarray, shape (n_tendons,)
        m, + = pulled in.
    tensions : ndarray, shape (n_tendons,)
        N, each ``>= min_tension``, in the held shape.
    joint_angles : ndarray, shape (n_joints,)
        rad, the held shape.
    tip_pose : ndarray, shape (4, 4)
        ``world_T_tip``, m.
    position_error, orientation_error : float
        m and rad from the target tip (0 for a joint-angle target).
    reachable : bool
    """

    displacements: np.ndarray
    tensions: np.ndarray
    joint_angles: np.ndarray
    tip_pose: np.ndarray
    position_error: float = 0.0
    orientation_error: float = 0.0
    reachable: bool = True


def _to_displacements(m, k, T0, T, phi):
    """``delta = (T - T0)/k - Delta l(phi)``: the displacements that give tensions T at angles phi (all taut)."""
    return (T - T0) / k - length_changes(m, phi)


def displacements_for_angles(manipulator, joint_angles, min_tension: float = 0.1, *, loads=None, stiffnesses=None,
                             pretensions=None) -> ActuatorSolution:
    """Actuator displacements that hold given joint angles with every tension ``>= min_tension``.

    The tensions are :func:`vnlkit.tensions_for_angles`' (least norm, every
    tension ``>= min_tension``, balancing ``loads``); the displacements follow
    from the constitutive law, ``delta_j = (T_j - T0_j)/k_j - Delta l_j(phi)``.
    Every joint is crossed by a taut tendon there (the tensions are refused
    otherwise), so :func:`solve_displacements` with these displacements
    returns the angles (the unique, stable equilibrium without loads).

    Parameters
    ----------
    joint_angles : array_like, shape (n_joints,)
        rad.
    min_tension : float
        N, lower bound on every tension (> 0 keeps every tendon taut).
    loads : Loads, optional
    stiffnesses, pretensions : array_like, shape (n_tendons,), optional
        N/m and N, instead of the manipulator's.

    Returns
    -------
    ActuatorSolution

    Raises
    ------
    InverseError
        The layout cannot hold the angles (see :func:`vnlkit.tensions_for_angles`), or
        ``min_tension=0`` leaves every tendon crossing a joint at 0 N (no
        displacement determines that joint).

    Examples
    --------
    >>> import vnlkit
    >>> m = vnlkit.load("paper-1").replace(tendon_stiffnesses=[2e3, 2e3], tendon_pretensions=[1.0, 1.0])
    >>> sol = vnlkit.displacements_for_angles(m, np.radians([-10.0] * 9), min_tension=0.5)
    >>> np.round(sol.displacements * 1e3, 4).tolist(), np.round(sol.tensions, 4).tolist()
    ([4.9764, -6.0746], [0.6387, 0.5])
    """
    from ._inverse import _angles, tensions_for_angles

    m, loads = _setup(manipulator, loads)
    k, T0 = _elastic(m, stiffnesses, pretensions)
    phi = _angles(m, joint_angles)
    from ._loads import Loads

    T = tensions_for_angles(m, phi, min_tension=min_tension, loads=loads if loads is not None else Loads())
    delta = _to_displacements(m, k, T0, T, phi)
    return ActuatorSolution(delta, T, phi, kin.tip_pose(m, phi))



def displacements_for_tip(manipulator, position, orientation=None, min_tension: float = 0.1, *, loads=None,
                          stiffnesses=None, pretensions=None, **options) -> ActuatorSolution:
    """Actuator displacements that put the tip at a position (and optionally an orientation).

    The tensions and the shape are :func:`vnlkit.tensions_for_tip`'s (every
    tension ``>= min_tension``; ``options`` go to it); the displacements follow
    from the constitutive law as in :func:`displacements_for_angles`.

    Parameters
    ----------
    position : array_like, shape (3,)
        m, world frame.
    orientation : array_like, shape (3, 3), optional
        Wanted ``world_R_tip``.
    min_tension : float
        N.

    Returns
    -------
    ActuatorSolution
        With the reached tip pose, its errors and ``reachable``.
    """
    from ._inverse import require_held_joints, tensions_for_tip
    from ._loads import Loads

    m, loads = _setup(manipulator, loads)
    k, T0 = _elastic(m, stiffnesses, pretensions)
    sol = tensions_for_tip(m, position, orientation, min_tension=min_tension,
                           loads=loads if loads is not None else Loads(), **options)
    require_held_joints(m, sol.tensions, min_tension)
    delta = _to_displacements(m, k, T0, sol.tensions, sol.joint_angles)
    return ActuatorSolution(delta, np.asarray(sol.tensions), np.asarray(sol.joint_angles), sol.tip_pose,
                            sol.position_error, sol.orientation_error, sol.reachable)
