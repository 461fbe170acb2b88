"""Inverse statics (tensions for a wanted shape or tip pose) and tip-force estimation.

For fixed joint angles the joint-moment balance is linear in the tensions:

.. math:: \\sum_j T_j\\, a_{jk}(\\phi_k) = Q_k(\\phi), \\qquad a_{jk} = r_k \\sin(\\psi_{jk} + \\phi_k/2)

(over the tendons crossing joint k; ``Q`` the loads' generalised forces), and
so is the tendon part of the joint stiffness,
``K_kk = sum_j T_j (r_k/2) cos(psi_jk + phi_k/2)``.  Tensions for given angles
are a quadratic programme; tensions for a tip pose a bounded nonlinear least
squares over the tensions; a tip wrench from a measured shape a linear least
squares on the same balance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _kinematics as kin
from ._errors import ShapeError, SolveError, as_real_array
from ._loads import Loads, generalized_forces, is_zero

__all__ = ["tensions_for_angles", "tensions_for_tip", "estimate_tip_force", "InverseError", "TipSolution",
           "TipForceEstimate"]


class InverseError(SolveError):
    """The tendon layout cannot hold the target; ``nearest_angles`` / ``tensions`` hold the closest it can."""

    def __init__(self, message, nearest_angles=None, tensions=None):
        super().__init__(message)
        self.nearest_angles = nearest_angles
        self.tensions = tensions


def _setup(manipulator, loads):
    from ._io import load

    m = load(manipulator)
    if loads is None:
        loads = m.loads
    if loads is not None and is_zero(loads):
        loads = None
    return m, loads


def moment_arms(manipulator, joint_angles):
    """``a_jk``: joint-k moment per newton of tendon j, ``(..., n_tendons, n_joints)``, m (0 where not crossed),
    and ``b_jk``, its rate (the joint stiffness per newton)."""
    if not manipulator.equal_circles:
        from ._faces import span_terms

        _, a, b = span_terms(manipulator, np.asarray(joint_angles, float))
        return a, b
    r = manipulator.curve_radii
    psi = manipulator.span_angles
    arg = psi + np.asarray(joint_angles, float)[..., None, :] / 2
    a = np.where(manipulator.crossing, r * np.sin(arg), 0.0)
    b = np.where(manipulator.crossing, r / 2 * np.cos(arg), 0.0)
    return a, b


def _angles(m, joint_angles):
    phi = as_real_array(joint_angles, "joint_angles")
    if phi.shape != (m.n_joints,):
        raise ShapeError(f"Expected `joint_angles` to have shape ({m.n_joints},), got {phi.shape}")
    if not np.all(np.isfinite(phi)):
        raise ShapeError(f"`joint_angles` must be finite, got {phi.tolist()}")
    return phi


def tensions_for_angles(manipulator, joint_angles, min_tension: float = 0.1, stiffness=None, loads=None,
                        *, tol: float = 1e-10) -> np.ndarray:
    """Tensions that hold the given joint angles, each ``>= min_tension``, of least norm.

    Solves ``min ||T||^2`` subject to ``A^T T = Q`` (the joint-moment balance,
    linear in ``T`` for fixed angles), ``T >= min_tension`` and, if
    ``stiffness`` is given, ``diag K(T) = stiffness``.

    Parameters
    ----------
    manipulator : Manipulator or str
    joint_angles : array_like, shape (n_joints,)
        rad.
    min_tension : float
        N, lower bound on every tension.
    stiffness : float or array_like, shape (n_joints,), optional
        Wanted joint stiffness ``K_kk``, N m/rad (the diagonal of
        :func:`vnlkit.joint_stiffness`; off-diagonal terms come from loads only).
    loads : Loads, optional
        External loads the tensions must also balance.
    tol : float
        N m (and N m/rad for stiffness rows): the largest misfit of the balance
        accepted as holding the target (the loaded solver's own tolerance).

    Returns
    -------
    ndarray, shape (n_tendons,)
        N.

    Raises
    ------
    InverseError
        The layout cannot hold the angles (or the stiffness) with tensions
        ``>= min_tension``; the error carries the nearest reachable angles.
        Also when the answer leaves every tendon crossing a joint at 0 N
        (``min_tension=0`` without loads gives ``T = 0``, which holds nothing).

    Notes
    -----
    The least-norm solve has two halves: SLSQP (``ftol=1e-15``, at most 500 iterations, the exact gradient and
    constraint Jacobian) on the balance reduced to its row space finds the active bounds (a tension within
    ``1e-9 max(1, max T)`` N of ``min_tension``); the other tensions are then the exact minimum-norm solution of
    the balance with those fixed at the bound, kept if none falls below it by more than 1e-12 N (else SLSQP's).

    Examples
    --------
    >>> import vnlkit
    >>> phi = np.radians([-20.0] * 9)
    >>> T = vnlkit.tensions_for_angles("paper-1", phi, min_tension=0.5)
    >>> bool(np.allclose(vnlkit.solve("paper-1", T).joint_angles, phi, atol=1e-12)), float(T.min())
    (True, 0.5)
    """
    from scipy import optimize

    m, loads = _setup(manipulator, loads)
    phi = _angles(m, joint_angles)
    if not (np.isfinite(min_tension) and min_tension >= 0):
        raise ValueError(f"Expected `min_tension` >= 0, got {min_tension}")
    a, b = moment_arms(m, phi)  # (m, n)
    Q = np.zeros(m.n_joints) if loads is None else generalized_forces(m, loads, phi, jacobian=False)[0]
    A_eq, rhs = a.T, Q
    if stiffness is not None:
        k = np.broadcast_to(np.asarray(stiffness, float), (m.n_joints,))
        if not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise ValueError(f"Expected `stiffness` > 0 and finite, got {np.asarray(stiffness).tolist()}")
        k_load = 0.0
        if loads is not None:
            _, D, _, _ = generalized_forces(m, loads, phi)
            k_load = -np.diag(D)
        A_eq = np.vstack([a.T, b.T])
        rhs = np.concatenate([Q, k - k_load])
    # moment arms are at most r (about the disk radius for other faces): the scaled rows are O(1)
    scale = float(m.curve_radii.max()) if m.equal_circles else float(m.disk_radii.max())
    A_s, rhs_s = A_eq / scale, rhs / scale
    lo = np.full(m.n_tendons, float(min_tension))
    T = _least_norm(A_s, rhs_s, lo, tol / scale)
    resid = np.abs(A_s @ T - rhs_s).max() * scale if T is not None else np.inf
    if T is None or resid > tol:
        # nearest reachable: the bounded least-squares balance, then the forward model with those tensions
        from ._solve import solve

        fit = optimize.lsq_linear(a.T / scale, Q / scale, bounds=(lo, np.inf), lsmr_tol="auto")
        if T is None:
            best = optimize.lsq_linear(A_s, rhs_s, bounds=(lo, np.inf), lsmr_tol="auto")
            resid = float(np.abs(A_s @ best.x - rhs_s).max() * scale)
        Tn = np.maximum(fit.x, lo)
        Tn = np.where(_at_bound(Tn, lo), lo, Tn)  # exactly (trf stays inside the bound)
        if not np.any(Tn > 0):  # every tension makes the misfit worse (a load the tendons push the wrong way)
            Tn = lo + 1.0
        try:
            near = solve(m, Tn, loads=loads if loads is not None else Loads()).joint_angles
            where = f"nearest reachable joint angles (deg): {np.round(np.degrees(near), 4).tolist()}"
        except SolveError:  # the loads exceed what the nearest tensions hold
            near = np.full(m.n_joints, np.nan)
            where = f"and no equilibrium under these loads at the nearest tensions ({np.round(Tn, 6).tolist()} N)"
        what = "angles" if stiffness is None else "angles and stiffness"
        raise InverseError(
            f"the tendon layout cannot hold these {what} with every tension >= {min_tension:g} N "
            f"(smallest residual of the balance {resid:.3g}); {where}", nearest_angles=near, tensions=Tn)
    require_held_joints(m, T, min_tension)
    return T


def require_held_joints(m, T, min_tension):
    """Refuse tensions that leave every tendon crossing some joint at 0 N (possible with ``min_tension=0``).

    Such a joint carries no contact force from the tendons: any angle balances it (without loads the balance
    is homogeneous, and its least-norm solution with ``min_tension=0`` is ``T = 0`` for every shape), so the
    tensions do not hold the angles, and no actuator displacement determines them."""
    held = (np.asarray(T) > 0).astype(float) @ m.crossing.astype(float) > 0
    if not held.all():
        joints = (np.flatnonzero(~held) + 1).tolist()
        raise InverseError(
            f"with min_tension={min_tension:g} N every tendon crossing joint(s) {joints} carries 0 N: the tensions "
            f"do not hold those joints (no contact force; any angle balances them); give min_tension > 0",
            tensions=np.asarray(T))


def _least_norm(A, b, lo, tol):
    """``argmin ||x||`` subject to ``A x = b``, ``x >= lo`` (small dense QP); None if infeasible.

    SLSQP finds the active bounds; the free tensions are then the exact
    minimum-norm solution of the equality constraints with those bounds fixed.
    The constraints are first reduced to the row space of ``A`` (singular values
    above 1e-12; the rows are O(1)); if that is infeasible, the directions whose
    singular value is below ``tol`` are dropped too and the answer is accepted
    if it meets the full constraints to ``tol`` (a direction ``A`` barely reaches
    cannot be resolved to within ``tol``, and demanding it exactly can make a
    holdable target infeasible: paper-1 bent 1e-11 rad off its -20 deg shape).
    """
    U, sv, Vt = np.linalg.svd(A, full_matrices=False)
    thresholds = [1e-12] + ([tol] if tol > 1e-12 and np.any((sv > 1e-12) & (sv <= tol)) else [])
    for threshold in thresholds:
        rank = int(np.sum(sv > threshold))
        x = _least_norm_on(sv[:rank, None] * Vt[:rank], U[:, :rank].T @ b, lo)
        if np.abs(A @ x - b).max() <= tol:
            return x
    return None


def _at_bound(x, lo):
    """Which of the tensions ``x >= lo`` lie at their bound: within ``1e-9 max(1, max x)`` N of it."""
    return x <= lo + 1e-9 * max(1.0, float(x.max()))


def _least_norm_on(A, b, lo):
    """The least-norm ``x >= lo`` with ``A x = b`` for independent rows ``A`` (SLSQP, then the exact free part)."""
    from scipy import optimize

    rank = A.shape[0]
    x0 = np.maximum(np.linalg.lstsq(A, b, rcond=None)[0], lo)
    res = optimize.minimize(lambda x: 0.5 * x @ x, x0, jac=lambda x: x, method="SLSQP",
                            bounds=[(v, None) for v in lo],
                            constraints=[{"type": "eq", "fun": lambda x: A @ x - b, "jac": lambda x: A}],
                            options={"ftol": 1e-15, "maxiter": 500})
    x = np.maximum(res.x, lo)
    active = _at_bound(x, lo)
    if rank:  # (every tension active: y is exactly the bounds, where SLSQP's answer is within the band of them)
        y = np.where(active, lo, 0.0)
        y[~active] = np.linalg.lstsq(A[:, ~active], b - A @ y, rcond=None)[0]
        if np.all(y >= lo - 1e-12):
            x = np.maximum(y, lo)
    return x


@dataclass(frozen=True)
class TipSolution:
    """Result of :func:`tensions_for_tip`.

    Attributes
    ----------
    tensions : ndarray, shape (n_tendons,)
        N.
    joint_angles : ndarray, shape (n_joints,)
        rad, the forward equilibrium under ``tensions``.
    tip_pose : ndarray, shape (4, 4)
        The reached ``world_T_tip``, m.
    position_error : float
        m, distance from the target position.
    orientation_error : float
        rad, angle to the target orientation (0 when none was asked).
    reachable : bool
        Both errors within the tolerances.
    nfev : int
        Forward solves used.
    """

    tensions: np.ndarray
    joint_angles: np.ndarray
    tip_pose: np.ndarray
    position_error: float
    orientation_error: float
    reachable: bool
    nfev: int


def tensions_for_tip(manipulator, position, orientation=None, min_tension: float = 0.1, loads=None, *,
                     max_tension: float = np.inf, starts: int = 12, position_tol: float = 1e-7,
                     orientation_tol: float = 1e-6, seed: int = 0, initial=None,
                     kernel: str = "auto") -> TipSolution:
    """Tensions that put the tip at a position (and optionally an orientation).

    Bounded nonlinear least squares over the tensions with the analytic
    Jacobian ``d tip / dT = J_tip K^{-1} A^T`` of the forward equilibrium, from
    several starts; the best is kept.  Equal circles without loads (the closed
    form) run a compiled bounded Levenberg-Marquardt (``vnlkit._kernels``,
    tens of microseconds); other faces, loads or ``kernel="numpy"`` run
    ``scipy.optimize.least_squares`` (trust-region reflective).

    Parameters
    ----------
    position : array_like, shape (3,)
        m, world frame.
    orientation : array_like, shape (3, 3), optional
        Wanted ``world_R_tip``.
    min_tension, max_tension : float
        N, bounds on every tension.
    loads : Loads, optional
    starts : int
        Starting points tried (uniform tensions first, then random ones) until one is well within the
        tolerances (Notes).
    position_tol, orientation_tol : float
        m and rad: what counts as reached.
    initial : TipSolution or array_like, shape (n_tendons,), optional
        N, a warm start (for a trajectory: the last target's solution; any
        result with ``.tensions``, such as :func:`vnlkit.displacements_for_tip`'s).  Tried
        first; the other starts follow only if it does not reach the target.
    kernel : {"auto", "numba", "numpy"}
        ``"numpy"``: the scipy solver even where the compiled one applies.

    Returns
    -------
    TipSolution

    Notes
    -----
    The search, exactly. A start whose own forward solve is flagged (NaN, e.g. past the contact range under a
    load) is skipped, as is one whose solve raises. scipy's path runs ``least_squares(method="trf",
    x_scale="jac", xtol=ftol=gtol=1e-15, max_nfev=200)`` from each start on the residual ``(p - p_target,
    L rotvec(R R_target^T))`` (L the straight length), keeps the fit of least cost (the first of equal ones) and
    stops at the first whose residual norm is below ``0.1 position_tol``. The compiled path starts each
    Levenberg-Marquardt run with damping ``1e-3`` (``1e-6`` from ``initial``), runs it to ``1e-3 g`` and stops at
    the first start whose residual is at most ``g = 0.1 min(position_tol, L orientation_tol)`` (``0.1
    position_tol`` without an orientation). ``reachable`` is then judged by the tolerances themselves.

    Examples
    --------
    >>> import vnlkit
    >>> target = vnlkit.solve("paper-6", [1, 2, 3, 1, 2, 1, 0.5, 1.0]).tip_pose[:3, 3]
    >>> sol = vnlkit.tensions_for_tip("paper-6", target)
    >>> bool(sol.reachable), bool(sol.position_error < 1e-7)
    (True, True)
    >>> step = vnlkit.tensions_for_tip("paper-6", target + [0.0, 0.0005, 0.0], initial=sol)  # warm start
    >>> bool(step.reachable)
    True
    """
    from . import _kernels

    m, loads = _setup(manipulator, loads)
    p_target = np.ascontiguousarray(as_real_array(position, "position"))
    if p_target.shape != (3,) or not np.isfinite(p_target).all():
        raise ShapeError(f"Expected `position` to be 3 finite numbers (m), got {np.asarray(position).tolist()}")
    if np.abs(p_target).max() > 10.0:  # vnlkit's largest length (LENGTH_RANGE): far beyond any reach
        raise ShapeError(f"Expected `position` within 10 m of the base (m), got {p_target.tolist()}")
    R_target = None
    if orientation is not None:
        R_target = as_real_array(orientation, "orientation")
        if R_target.shape != (3, 3):
            raise ShapeError(f"Expected `orientation` to have shape (3, 3), got {R_target.shape}")
        if not np.allclose(R_target @ R_target.T, np.eye(3), atol=1e-9) or np.linalg.det(R_target) < 0:
            raise ShapeError("`orientation` must be a rotation matrix")
    if kernel not in ("auto", "numba", "numpy"):
        raise ValueError(f"Expected `kernel` to be one of 'auto', 'numba', 'numpy', got {kernel!r}")
    if not (np.isfinite(min_tension) and min_tension >= 0):
        raise ValueError(f"Expected `min_tension` >= 0 and finite, got {min_tension}")
    if not max_tension > min_tension:
        raise ValueError(f"Expected `max_tension` > `min_tension` ({min_tension} N), got {max_tension}")
    lo = np.full(m.n_tendons, float(min_tension))
    hi = np.full(m.n_tendons, float(max_tension))
    x_init = None
    if initial is not None:
        x_init = as_real_array(getattr(initial, "tensions", initial), "initial")  # a solution, or tensions
        if x_init.shape != (m.n_tendons,) or not np.all(np.isfinite(x_init)):
            raise ShapeError(f"Expected `initial` to be {m.n_tendons} finite tensions (N), "
                             f"got {np.asarray(x_init).tolist()}")
        x_init = np.clip(x_init, lo, hi)
    base = max(1.0, 2 * min_tension)

    def start_points():
        if x_init is not None:
            yield x_init, True
        rng = None
        for s in range(max(1, starts)):
            if s == 1:
                rng = np.random.default_rng(seed)
            x0 = np.full(m.n_tendons, base) if s == 0 else base * rng.uniform(0.5, 3.0, m.n_tendons)
            yield np.clip(x0, lo, np.where(np.isfinite(hi), hi, np.inf)), False

    length = m.straight_length
    if kernel != "numpy" and _kernels.AVAILABLE and m.equal_circles and loads is None:
        return _tip_compiled(m, p_target, R_target, lo, hi, start_points(), position_tol, orientation_tol, length)
    return _tip_scipy(m, p_target, R_target, lo, hi, loads, start_points(), position_tol, orientation_tol, length)


def _rotation_angle(R):
    """The angle of a rotation matrix, rad (atan2 of its skew and symmetric parts: accurate near 0)."""
    s = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(np.arctan2(np.linalg.norm(s), 0.5 * (np.trace(R) - 1.0)))


def _tip_result(m, T, p_target, R_target, loads, position_tol, orientation_tol, nfev):
    from ._solve import solve

    res = solve(m, T, loads=loads if loads is not None else Loads())
    return _tip_finish(T, res.joint_angles, res.tip_pose, p_target, R_target, position_tol, orientation_tol,
                       nfev + 1)


def _tip_finish(T, phi, pose, p_target, R_target, position_tol, orientation_tol, nfev):
    d = pose[:3, 3] - p_target
    perr = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    oerr = 0.0 if R_target is None else _rotation_angle(pose[:3, :3] @ R_target.T)
    ok = perr <= position_tol and (R_target is None or oerr <= orientation_tol)
    return TipSolution(T, phi, pose, perr, oerr, bool(ok), nfev)


def _tip_compiled(m, p_target, R_target, lo, hi, points, position_tol, orientation_tol, length):
    """Equal circles, no loads: :func:`vnlkit._kernels.tip_inverse` from each start until one reaches."""
    from ._kernels import tip_inverse

    good = 0.1 * min(position_tol, orientation_tol * length if R_target is not None else np.inf)
    best, best_res, nfev = None, np.inf, 0
    for x0, warm in points:  # a warm start is near: little damping at first
        out = tip_inverse(m, x0, lo, hi, p_target, R_target, length, True, 1e-3 * good,
                          lam0=1e-6 if warm else 1e-3)
        nfev += out[2]
        if out[1] < best_res and out[5] == 0:
            best, best_res = out, out[1]
        if best_res <= good:
            break
    if best is None:
        raise SolveError("tensions_for_tip: no start converged")
    T, _, _, phi, pose, _ = best  # the forward solve at T as vnlkit.solve runs it (the same kernel)
    return _tip_finish(T, phi, pose, p_target, R_target, position_tol, orientation_tol, nfev + 1)


def _tip_scipy(m, p_target, R_target, lo, hi, loads, points, position_tol, orientation_tol, length):
    """Any faces and loads: ``scipy.optimize.least_squares`` (trf) from each start until one reaches."""
    from scipy import optimize
    from scipy.spatial.transform import Rotation

    from ._loads import stiffness_matrix
    from ._solve import solve

    solve_loads = loads if loads is not None else Loads()
    count = {"n": 0}

    def residual_and_jac(T):
        count["n"] += 1
        res = solve(m, T, loads=solve_loads)
        phi = res.joint_angles
        pose = res.tip_pose
        J = kin.tip_jacobian(m, phi)
        K = stiffness_matrix(m, T, phi, loads)
        a, _ = moment_arms(m, phi)
        dphi = -np.linalg.solve(K, a.T)  # d phi / d T
        rows = [pose[:3, 3] - p_target]
        jac = [J[:3] @ dphi]
        if R_target is not None:
            err = Rotation.from_matrix(pose[:3, :3] @ R_target.T).as_rotvec()
            rows.append(err * length)
            jac.append(J[3:] @ dphi * length)  # small-angle: d(rotvec) ~ d(omega)
        return np.concatenate(rows), np.vstack(jac)

    cache = {}

    def fun(T):
        key = T.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = residual_and_jac(T)
        return cache[key][0]

    def jac(T):
        fun(T)
        return cache[T.tobytes()][1]

    best = None
    for x0, _ in points:
        try:
            if not np.all(np.isfinite(fun(x0))):  # the start's own forward solve is flagged (NaN): skip it
                continue
            fit = optimize.least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                                         xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
        except (np.linalg.LinAlgError, SolveError):
            continue
        if best is None or fit.cost < best.cost:
            best = fit
        if np.sqrt(2 * best.cost) < 0.1 * position_tol:
            break
    if best is None:
        raise SolveError("tensions_for_tip: no start converged")
    T = best.x
    min_tension = lo[0]
    if loads is None:  # shape depends only on tension ratios: the smallest tensions that keep it
        T = T * (min_tension / T.min()) if min_tension > 0 else T
    return _tip_result(m, T, p_target, R_target, loads, position_tol, orientation_tol, count["n"])


@dataclass(frozen=True)
class TipForceEstimate:
    """Result of :func:`estimate_tip_force`.

    Attributes
    ----------
    force : ndarray, shape (3,)
        N, world frame, at the tip origin (the minimum-norm estimate:
        unobservable components are zero).
    moment : ndarray, shape (3,) or None
        N m, world frame (None when only a force was estimated).
    covariance : ndarray, shape (k, k)
        Of ``[force]`` or ``[force; moment]``, from the joint-moment noise.
    observable : ndarray, shape (k, r)
        Orthonormal basis (columns) of the wrench directions the shape reveals.
    unobservable : ndarray, shape (k, k - r)
        Wrench directions that make no joint moment (e.g. a force along every
        rolling axis): they cannot be seen.
    residual : float
        N m, the largest joint-moment misfit after the fit.
    """

    force: np.ndarray
    moment: np.ndarray | None
    covariance: np.ndarray
    observable: np.ndarray
    unobservable: np.ndarray
    residual: float


def estimate_tip_force(manipulator, tensions, joint_angles, *, moment: bool = True, loads=None,
                       moment_noise: float = 1e-6, rcond: float = 1e-9) -> TipForceEstimate:
    """The tip wrench that explains a measured shape under known tensions.

    Least squares on the joint-moment balance
    ``J^T w = sum_j T_j a_j(phi) - Q_known(phi)`` (``J`` the tip Jacobian;
    ``Q_known`` the generalised forces of known loads such as gravity).

    Parameters
    ----------
    tensions : array_like, shape (n_tendons,)
        N.
    joint_angles : array_like, shape (n_joints,)
        rad, measured.
    moment : bool
        Estimate a tip moment as well as the force.
    loads : Loads, optional
        Known loads (not the unknown tip wrench).
    moment_noise : float
        N m, standard deviation of each joint's moment balance (from angle and
        tension measurement errors); scales the covariance.

    Returns
    -------
    TipForceEstimate
    """
    m, loads = _setup(manipulator, loads)
    phi = _angles(m, joint_angles)
    T = as_real_array(tensions, "tensions")
    if T.shape != (m.n_tendons,) or not np.all(np.isfinite(T)) or np.any(T < 0):
        raise ShapeError(f"Expected `tensions` to be {m.n_tendons} finite numbers >= 0, got {T.tolist()}")
    a, _ = moment_arms(m, phi)
    g = T @ a
    if loads is not None:
        g = g - generalized_forces(m, loads, phi, jacobian=False)[0]
    J = kin.tip_jacobian(m, phi)
    Jw = J if moment else J[:3]  # rows: wrench components
    A = Jw.T  # (n, k): joint moments per unit wrench
    U, s, Vt = np.linalg.svd(A, full_matrices=True)
    r = int(np.sum(s > rcond * max(s.max(), 1e-300)))
    Vr = Vt[:r].T
    w = Vr @ ((U[:, :r].T @ g) / s[:r])
    cov = moment_noise**2 * (Vr / s[:r] ** 2) @ Vr.T
    resid = float(np.abs(A @ w - g).max())
    return TipForceEstimate(force=w[:3], moment=w[3:] if moment else None, covariance=cov, observable=Vr,
                            unobservable=Vt[r:].T, residual=resid)
