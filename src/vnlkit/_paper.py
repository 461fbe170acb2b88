"""The paper's data: Table I loading cases (with its Adams deviations) and Table II rows 1-3."""

from __future__ import annotations

from typing import NamedTuple



__all__ = ["PaperCase", "paper_cases", "TABLE_II"]


class PaperCase(NamedTuple):
    """One loading case of the paper's Table I.

    Attributes
    ----------
    manipulator : str
        ``"paper-1"`` .. ``"paper-6"``.
    case : int
        1-based index of the case within its manipulator.
    tensions : tuple of float
        N, in the manipulator's tendon order (by hole angle from 0 deg).
    adams_angle_error_deg, adams_tip_error_mm : float
        The paper's maximum joint-angle and tip-displacement deviation between
        its model and its Adams simulation.
    """

    manipulator: str
    case: int
    tensions: tuple
    adams_angle_error_deg: float
    adams_tip_error_mm: float


_TABLE_I = {
    "paper-1": [((1, 1), 0.22, 2.01), ((2, 1), 0.57, 2.99)],
    "paper-2": [((1, 1, 1, 1), 0.08, 0.41), ((1.5, 1, 1, 1), 1.32, 6.5), ((2, 2, 1, 1), 1.4, 7.95),
                ((2, 2, 2, 1), 0.25, 1.12)],
    "paper-3": [((1.5, 1, 1), 1.27, 5.49), ((1, 1.5, 1), 0.51, 2.11), ((1.5, 1.5, 1), 1.9, 7.87),
                ((1, 1.5, 1.5), 0.37, 1.46)],
    "paper-4": [((1.5, 1.5, 1, 1, 1, 1, 1, 1), 2.03, 5.92), ((2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5), 2.18, 9.73)],
    "paper-5": [((1.5, 1, 1, 1.5, 1, 1), 0.67, 0.72), ((2.5, 2, 1.5, 1, 2, 2.5), 2.58, 4.99)],
    "paper-6": [((1, 1, 1, 1, 1, 1, 1, 1), 0.32, 1.55), ((1.5, 1.5, 1, 1, 1, 1, 1, 1), 2.16, 8.07),
                ((2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5), 2.25, 11.2)],
}

#: Table II, rows 1-3: joint angles (deg) of paper-1..3 under their last Table I case.
TABLE_II = {
    "paper-1": (-26.93,) * 9,
    "paper-2": (-10.36, 0, -10.36, 0, -10.36, 0, -10.36, 0, -10.36),
    "paper-3": (0, -9.06, 0, -9.06, 0, -9.06, 0, -9.06, 0),
}


def paper_cases(name: str | None = None) -> list[PaperCase]:
    """Table I's loading cases, for one built-in manipulator or (``None``) all of them.

    Examples
    --------
    >>> [c.tensions for c in paper_cases("paper-1")]
    [(1.0, 1.0), (2.0, 1.0)]
    >>> len(paper_cases())
    17
    """
    names = list(_TABLE_I) if name is None else [name]
    out = []
    for nm in names:
        if nm not in _TABLE_I:
            raise ValueError(f"Expected a built-in name {list(_TABLE_I)}, got {nm!r}")
        for q, (t, a, d) in enumerate(_TABLE_I[nm], start=1):
            out.append(PaperCase(nm, q, tuple(float(x) for x in t), a, d))
    return out


