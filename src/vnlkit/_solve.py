"""The public entry point, :func:`vnlkit.solve`: the frictionless model or, with friction, a sliding branch."""

from __future__ import annotations

from . import _io
from ._equilibrium import Equilibrium
from ._friction import friction_coefficients, solve_friction
from ._frictionless import solve_frictionless
from ._geometry import Manipulator

__all__ = ["solve"]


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
        With non-zero loads the coupled Newton solver is used; ``"loaded"``
        asks for it in any case (without loads it solves the load-free
        balance by Newton: the closed form's angles to 1e-12 rad).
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
        Options of the loaded solver (``tol``, ``max_iter``, ``ramp_steps``).  With
        friction: ``tol`` N m (default ``1e-13`` times the tensions' sum times the
        largest tendon offset) and ``max_iter`` (60) Newton iterations for the
        direct step from the frictionless answer and for each sub-step of the
        continuation in ``mu`` (4, then 16 equal sub-steps, each from the last,
        where the direct step fails).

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
    >>> import numpy as np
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
        mu = friction_coefficients(m, friction)
        if mu is not None:
            return solve_friction(m, tensions, mu, sliding, loads=loads, method=method, kernel=kernel, **options)
    return solve_frictionless(m, tensions, loads=loads, method=method, kernel=kernel, **options)
