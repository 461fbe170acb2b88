"""External loads (gravity, tip wrench, point forces): the loaded model, its stiffness and stability.

With loads the joints couple.  The equilibrium solves, for every joint k,

.. math:: G_k(\\phi) = \\sum_j T_j r_k \\sin(\\psi_{jk} + \\phi_k/2) - Q_k(\\phi) = 0

where the first term is :math:`\\partial V_T / \\partial \\phi_k` (tendon work
``V_T = sum_j T_j l_j``) and :math:`Q_k = u_k \\cdot (\\sum_p (p - c_k) \\times f_p + M)`
is the generalised load force: the moment of every load above joint k about
its contact line (axis ``u_k`` through the contact centre ``c_k``, the
instantaneous axis of rolling without slip).  Newton's method with the
analytic Jacobian ``K = dG/dphi`` runs from the load-free closed form while
the load is ramped from zero (continuation), so the solver follows the branch
the manipulator reaches as the loads grow; that solver is ``_loaded``, this
module is the model it solves (``G``, ``K``, contact loads, capacity).  ``K`` is the Hessian of the total
potential (exactly so for forces; a world-fixed moment adds a non-symmetric
part, of which stability uses the symmetric part).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _faces, _kernels, _kernels_loaded
from . import _kinematics as kin
from ._errors import ShapeError, SolveError
from ._statics import contact_loads

__all__ = ["Loads", "PointForce", "generalized_forces", "loaded_contacts", "stiffness_matrix", "stability",
           "tendon_capacity"]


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
    limit = LOAD_LIMITS[name]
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
    return (np.asarray(bodies, dtype=np.int64), np.asarray(points, float).reshape(-1, 3),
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
        cache[key] = (np.ascontiguousarray(b), np.ascontiguousarray(loc), np.ascontiguousarray(f),
                      np.ascontiguousarray(mo))
    return cache[key]


def _residual(manipulator, T, phi, loads, scale, jacobian=True, kernel="auto"):
    if kernel != "numpy" and _kernels.AVAILABLE and jacobian and phi.ndim == 2 and manipulator.equal_circles:
        return _kernels_loaded.loaded_terms(manipulator, np.ascontiguousarray(T, dtype=float),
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


def tendon_capacity(manipulator, T, samples: int = 1441):
    """The largest tendon moment about every joint over ``|phi_k| <= 2 pi``, ``(..., n)`` N m.

    ``max |sum_j T_j dg_jk/dphi_k|``, sampled (the tendon term of ``G_k``
    depends on ``phi_k`` alone); for two equal circles it is the amplitude
    ``r_k |sum_j T_j exp(i psi_jk)|``, reached by the samples to within ``1 - cos(pi/1440)`` = 2.4e-6
    (relative).
    """
    T = np.asarray(T, float)
    grid = np.linspace(-2 * np.pi, 2 * np.pi, samples)
    phi = np.broadcast_to(grid[:, None], (samples, manipulator.n_joints))
    g, _ = _tendon_terms(manipulator, T[..., None, :], phi)
    return np.nanmax(np.abs(g), axis=-2)


def loaded_contacts(manipulator, T, phi, loads):
    """Contact force and pure moment of every joint in the loaded state (disk k's paper frame)."""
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
