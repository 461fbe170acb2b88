"""A load-unload cycle of one tendon's actuator tension through :func:`vnlkit.solve_path` (docs/model.md, section 8).

:func:`hysteresis_cycle` ramps tendon J's tension from ``lo`` up to ``hi`` and
back down, the other tendons held fixed, and follows the cycle quasi-statically
with every hole sticking or sliding as the motion says.  It returns the path,
the frictionless shapes at the same tensions (the reference curve) and which
branch (loading or unloading) every step is on.  ``vnlkit hysteresis`` prints
it, writes it as JSON and draws it (:func:`vnlkit.viz.plot_hysteresis`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._errors import ShapeError, SolveError

__all__ = ["HysteresisCycle", "hysteresis_cycle"]


@dataclass(frozen=True, eq=False)
class HysteresisCycle:
    """One load-unload cycle (see :func:`hysteresis_cycle`).

    Attributes
    ----------
    manipulator : Manipulator
    tendon : int
        The cycled tendon J.
    tensions : ndarray, shape (n_steps, n_tendons)
        N, every step's actuator tensions (column J is the cycle, the others fixed).
    loading : ndarray of bool, shape (n_steps,)
        True on the way up (step 0 .. steps-1), False on the way down.
    path : Equilibrium
        :func:`vnlkit.solve_path` of ``tensions``: ``.joint_angles``, ``.tip_pose``, ``.slip``, the energies.
    frictionless : Equilibrium
        :func:`vnlkit.solve` of the same tensions without friction (the reference curve).
    friction : ndarray, shape (n_tendons,)
        The capstan coefficients used (zeros: frictionless).
    """

    manipulator: object
    tendon: int
    tensions: np.ndarray
    loading: np.ndarray
    path: object
    frictionless: object
    friction: np.ndarray

    @property
    def tension(self) -> np.ndarray:
        """``(n_steps,)`` N: tendon J's actuator tension at every step."""
        return self.tensions[:, self.tendon]

    @property
    def branch(self) -> list:
        """``"loading"`` or ``"unloading"`` per step."""
        return ["loading" if b else "unloading" for b in self.loading]

    @property
    def dissipation(self) -> float:
        """J: the friction work at the holes over the whole cycle (``path.dissipation[-1]``)."""
        return float(self.path.dissipation[-1])

    @property
    def actuator_work(self) -> float:
        """J: the actuators' net work over the whole cycle (``path.actuator_work[-1]``)."""
        return float(self.path.actuator_work[-1])

    def tip_band(self) -> float:
        """m: the largest distance between the loading and the unloading tip positions at one tension."""
        p = self.path.tip_pose[:, :3, 3]
        n = int(np.count_nonzero(self.loading))
        up, down = p[:n], p[n - 1:][::-1]  # the same tensions, in the same order
        return float(np.max(np.linalg.norm(up - down, axis=-1)))


def hysteresis_cycle(manipulator, tendon: int, tension_range, *, tensions=None, friction=None, steps: int = 21,
                     loads=None, stick_compliance: float = 1e-6) -> HysteresisCycle:
    """Tendon ``tendon``'s actuator tension from ``lo`` up to ``hi`` and back, the others fixed, with friction.

    The cycle is ``steps`` tensions evenly spaced from ``lo`` to ``hi`` and the
    same back down (``2 steps - 1`` steps in all), followed by
    :func:`vnlkit.solve_path` from straight; the frictionless shapes at the same
    tensions come from :func:`vnlkit.solve`.

    Parameters
    ----------
    manipulator : Manipulator or str
    tendon : int
        J, in ``0 .. n_tendons - 1`` (the file's tendon order).
    tension_range : (float, float)
        ``(lo, hi)`` N, ``0 <= lo < hi``.
    tensions : array_like, shape (n_tendons,), optional
        N, the other tendons' tensions (entry J is ignored: it is the cycle's).
        Default: ``lo`` for every tendon, so the cycle starts from equal tensions.
    friction : float or array_like, shape (n_tendons,), optional
        Capstan coefficients (default: the manipulator's; none is frictionless).
    steps : int
        Tensions per branch, >= 2.
    loads : Loads, optional
        Constant external loads (default: the manipulator's).
    stick_compliance : float
        m, as in :func:`vnlkit.solve_path`.

    Returns
    -------
    HysteresisCycle

    Raises
    ------
    ShapeError, SolveError, TensionError
        A tendon out of range, a bad range or step count, tensions of the wrong shape or negative; a step
        that leaves a joint slack (named by :func:`vnlkit.solve_path`).

    Examples
    --------
    >>> import vnlkit
    >>> c = vnlkit.hysteresis_cycle("paper-1", 0, (1.0, 3.0), friction=0.1, steps=11)
    >>> c.tension.shape, c.branch[10], c.branch[11]
    ((21,), 'loading', 'unloading')
    >>> bool(c.dissipation > 0), bool(abs(c.actuator_work - c.dissipation) < 0.02 * c.dissipation)
    (True, True)
    """
    from ._friction import friction_coefficients, solve_path
    from ._io import load
    from ._solve import solve

    m = load(manipulator)
    nt = m.n_tendons
    if isinstance(tendon, bool) or not isinstance(tendon, (int, np.integer)):
        raise ShapeError(f"`tendon` must be an integer in 0..{nt - 1}, got {tendon!r}")
    J = int(tendon)
    if not 0 <= J < nt:
        raise ShapeError(f"tendon {J}: {m.name or 'the manipulator'} has tendons 0..{nt - 1}")
    rng = np.asarray(tension_range, dtype=float)
    if rng.shape != (2,):
        raise ShapeError(f"Expected `tension_range` to be (lo, hi), got shape {rng.shape}")
    lo, hi = float(rng[0]), float(rng[1])
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0:
        raise SolveError(f"tension range ({lo:g}, {hi:g}) N: both must be finite and >= 0")
    if not lo < hi:
        raise SolveError(f"tension range ({lo:g}, {hi:g}) N: lo must be below hi")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 2:
        raise SolveError(f"`steps` must be an integer >= 2 (tensions per branch), got {steps!r}")
    if tensions is None:
        fixed = np.full(nt, lo)
    else:
        fixed = np.array(tensions, dtype=float)
        if fixed.shape != (nt,):
            raise ShapeError(f"Expected `tensions` to have shape ({nt},) (every tendon; entry {J} is ignored), "
                             f"got {fixed.shape}")
        others = np.delete(fixed, J)
        bad = np.flatnonzero(~(np.isfinite(others) & (others >= 0)))
        if bad.size:
            k = int(bad[0]) + (int(bad[0]) >= J)
            raise SolveError(f"tensions[{k}]: must be finite and >= 0, got {fixed[k]:g}")
    mu = friction_coefficients(m, friction)
    mu = np.zeros(nt) if mu is None else mu
    up = np.linspace(lo, hi, int(steps))
    level = np.concatenate([up, up[-2::-1]])
    T = np.repeat(fixed[None], level.size, axis=0)
    T[:, J] = level
    loading = np.arange(level.size) < int(steps)
    path = solve_path(m, T, loads=loads, friction=mu, stick_compliance=stick_compliance)
    free = solve(m, T, loads=loads, friction=0.0)
    return HysteresisCycle(manipulator=m, tendon=J, tensions=T, loading=loading, path=path, frictionless=free,
                           friction=mu)
