"""Stiffness set by tension: the joint stiffness matrix and the tip compliance.

Without loads the joint stiffness is diagonal,

.. math:: K_{kk} = \\sum_j T_j \\frac{r_k}{2} \\cos(\\psi_{jk} + \\phi_k/2)
          = \\tfrac12 \\sqrt{(\\textstyle\\sum_j T_j y_{jk})^2 + (\\sum_j T_j \\sqrt{r_k^2 - y_{jk}^2})^2}

(the second form at equilibrium), so scaling every tension by ``s`` keeps the
shape and multiplies the stiffness by ``s``: the compliance is divided by ``s``.
With loads ``K`` gains the loads' tension-independent part.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import _kinematics as kin
from ._loads import is_zero, stiffness_matrix

__all__ = ["joint_stiffness", "tip_compliance", "compliance_directions", "ComplianceDirections"]


def _equilibrium(manipulator, tensions, loads, friction=None, sliding=None):
    from ._io import load
    from ._solve import solve

    m = load(manipulator)
    res = solve(m, tensions, loads=loads, friction=friction, sliding=sliding)
    use = res.loads if res.loads is not None and not is_zero(res.loads) else None
    return m, res, use


def _stiffness(m, res, use):
    """``dG/dphi`` at the equilibrium: with friction, on its sliding branch (non-symmetric)."""
    if res._extra is not None and "stiffness" in res._extra:
        return np.nan_to_num(res._extra["stiffness"])
    return stiffness_matrix(m, np.nan_to_num(res.tensions), np.nan_to_num(res.joint_angles), use)


def joint_stiffness(manipulator, tensions, loads=None, *, friction=None, sliding=None) -> np.ndarray:
    """Joint stiffness matrix at the equilibrium, ``(..., n_joints, n_joints)``, N m/rad.

    The Hessian of the total potential (tendon work plus the loads'
    potential) with respect to the joint angles, at the equilibrium that
    :func:`vnlkit.solve` finds for these tensions and loads.  Rows that are
    not valid are NaN.  With tendon friction (``friction``, ``sliding`` as in
    :func:`vnlkit.solve`, or the manipulator's) it is the tangent stiffness
    ``dG/dphi`` of the sliding branch, which is not symmetric.

    Examples
    --------
    >>> import vnlkit
    >>> K = vnlkit.joint_stiffness("paper-1", [1.0, 1.0])
    >>> round(float(K[0, 0]), 6)          # sum_j T_j sqrt(r^2 - d^2) / 2, in N m/rad
    0.004873
    >>> bool(np.allclose(vnlkit.joint_stiffness("paper-1", [2.0, 2.0]), 2 * K))
    True
    """
    m, res, use = _equilibrium(manipulator, tensions, loads, friction, sliding)
    K = _stiffness(m, res, use)
    return np.where(res.valid[..., None, None], K, np.nan)


def tip_compliance(manipulator, tensions, loads=None, *, friction=None, sliding=None) -> np.ndarray:
    r"""Tip compliance at the equilibrium, ``(..., 6, 6)``.

    Maps a small tip wrench ``[force (N); moment (N m)]`` (world frame, at the
    tip frame's origin) to the tip's small motion ``[displacement (m);
    rotation (rad)]`` (world frame):

    .. math:: C = J K^{-1} J^T

    with ``J`` the tip Jacobian (:func:`vnlkit.tip_jacobian`) and ``K`` the joint
    stiffness.  Its rank is at most ``n_joints``: wrenches in the null space of
    ``J^T`` are carried by the rigid contacts.

    Examples
    --------
    >>> import vnlkit
    >>> C1 = vnlkit.tip_compliance("paper-6", np.ones(8))
    >>> C2 = vnlkit.tip_compliance("paper-6", 2 * np.ones(8))
    >>> bool(np.allclose(C2, C1 / 2))
    True
    """
    m, res, use = _equilibrium(manipulator, tensions, loads, friction, sliding)
    phi = np.nan_to_num(res.joint_angles)
    K = _stiffness(m, res, use)
    J = kin.tip_jacobian(m, phi)
    ok = res.valid
    K = np.where(ok[..., None, None], K, np.eye(m.n_joints))
    C = J @ np.linalg.solve(K, np.swapaxes(J, -1, -2))
    return np.where(ok[..., None, None], C, np.nan)


class ComplianceDirections(NamedTuple):
    """Principal directions of the translational tip compliance (a 3x3 block of ``C``).

    Attributes
    ----------
    compliances : ndarray, shape (3,)
        m/N, ascending.
    directions : ndarray, shape (3, 3)
        Unit world vectors, one per column, matching ``compliances``.
    stiffest, softest : ndarray, shape (3,)
        The compliant directions of least and most compliance.
    rigid : ndarray, shape (3, k)
        Directions of (numerically) zero compliance: a tip force along them makes
        no joint moment and is carried by the contacts.  No tension changes them:
        in the rigid-disk model they are rigid whatever the tensions.
    """

    compliances: np.ndarray
    directions: np.ndarray
    stiffest: np.ndarray
    softest: np.ndarray
    rigid: np.ndarray


def compliance_directions(C, rtol: float = 1e-9) -> ComplianceDirections:
    """Principal directions of a tip compliance's force-to-displacement block ``C[:3, :3]``."""
    C = np.asarray(C, float)
    block = 0.5 * (C[:3, :3] + C[:3, :3].T)
    w, V = np.linalg.eigh(block)
    tol = rtol * max(abs(w).max(), 1e-300)
    rigid = np.abs(w) <= tol
    soft = V[:, -1]
    compliant = np.flatnonzero(~rigid)
    stiffest = V[:, compliant[0]] if compliant.size else np.full(3, np.nan)
    w = np.where(rigid, 0.0, w)
    return ComplianceDirections(w, V, stiffest, soft, V[:, rigid])
