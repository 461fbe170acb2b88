"""Every status code of ``result.status`` is reachable, and each is set where (and only where) it should be.

Codes 1-4 have tests in test_statics.py / test_loads.py; this file adds the two a mutation audit found
untested (removing the line that sets them passed every test):

* ``NOT_SOLVABLE`` (5): the paper's recursion flags a joint whose Eq. (12) has no root,
  ``|delta| > sqrt(alpha^2 + beta^2)``.  In exact arithmetic that never happens for valid tensions (the
  recursion reproduces the closed form, docs/model.md section 3); in floating point it happened only for
  tensions near the largest double or subnormal, which are now rejected on every path as
  ``TENSION_OUT_OF_RANGE`` (7: 0 or 1e-12 .. 1e12 N).  The code stays as the recursion's guard and is
  checked never to fire on valid tensions (below); docs/testing.md lists it.
* ``NOT_CONVERGED`` (6): the loaded Newton solver fails when no equilibrium exists -- a world-fixed tip
  moment larger than the largest moment the tendons can make about any joint, ``sum_j T_j r`` (the tendon
  term of ``G_k`` is ``sum_j T_j r sin(psi + phi/2)``, at most ``sum_j T_j r`` in size).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import vnlkit
from vnlkit import Loads, Status
from vnlkit._tensions import STATUS_MESSAGES


def _recursion(m, T):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the overflow is the point
        return vnlkit.solve(m, T, method="recursion")


# ---------------------------------------------------------------- NOT_SOLVABLE (5), TENSION_OUT_OF_RANGE (7)
@pytest.mark.parametrize("T", [[1e308, 1e308], [5e-324, 1e-323], [2e12, 1.0], [1e-13, 1.0]],
                         ids=["near the largest double", "subnormal", "above 1e12 N", "below 1e-12 N"])
@pytest.mark.parametrize("path", ["closed form", "numpy", "recursion", "loaded"])
def test_tensions_out_of_range_are_flagged_on_every_path(T, path):
    """Where Eq. (12) used to overflow (1e308 N) or underflow (subnormal tensions) and the recursion said
    NOT_SOLVABLE -- while the numpy closed form returned NaN with status 0 -- every path now flags the row
    TENSION_OUT_OF_RANGE, and the ordinary rows of the same batch are solved."""
    m = vnlkit.load("paper-1")
    rows = np.array([[2.0, 1.0], T, [1.0, 1.0]])
    kw = {"closed form": {}, "numpy": dict(kernel="numpy"), "recursion": dict(method="recursion"),
          "loaded": dict(loads=Loads(gravity=(0, 0, -9.81)))}[path]
    res = vnlkit.solve(m, rows, **kw)
    assert res.status.tolist() == [Status.OK, Status.TENSION_OUT_OF_RANGE, Status.OK]
    assert np.isnan(res.joint_angles[1]).all() and not np.isnan(res.joint_angles[[0, 2]]).any()
    assert "a tension must be 0 (slack) or between 1e-12 and 1e+12 N" in dict(res.errors())[(1,)]
    with pytest.raises(vnlkit.TensionError, match="between 1e-12 and 1e"):
        vnlkit.solve(m, np.array(T), **kw)


def test_not_solvable_is_never_set_for_ordinary_tensions(paper):
    """Every Table I case, and the same cases scaled over 22 decades (within 1e-12 .. 1e12 N): the flag stays off."""
    T = np.array([c.tensions for c in vnlkit.paper_cases(paper.name)])
    for s in (1e-11, 1.0, 1e11):
        assert (vnlkit.solve(paper, s * T, method="recursion").status == Status.OK).all()


# ---------------------------------------------------------------- NOT_CONVERGED (6)
def test_not_converged_when_no_equilibrium_exists():
    """paper-1 at 1 N + 1 N: the tendons make at most 2 x 1 N x 6 mm = 0.012 N m about a joint; a 1 N m
    tip moment about x (the joints' rolling axis) cannot be balanced at any angle."""
    m = vnlkit.load("paper-1")
    assert 1.0 > 2 * 1.0 * m.curve_radii.max()  # the premise
    loads = Loads(tip_moment=(1.0, 0.0, 0.0))
    T = np.array([[1.0, 1.0], [2.0, 1.0], [-1.0, 1.0]])
    res = vnlkit.solve(m, T, loads=loads)
    assert res.status.tolist() == [Status.NOT_CONVERGED, Status.NOT_CONVERGED, Status.NEGATIVE_TENSION]
    assert res.converged.tolist() == [False, False, False]
    assert np.isnan(res.joint_angles).all()
    assert (res.residual[:2] > 0.5).all()  # max |G| is close to the unbalanced 1 N m
    assert dict(res.errors())[(0,)] == STATUS_MESSAGES[Status.NOT_CONVERGED]


def test_not_converged_next_to_a_converged_row():
    """A moment of 0.005 N m is within reach of 1 N + 1 N (0.012 N m): that row converges; 1 N m does not."""
    m = vnlkit.load("paper-1")
    ok = vnlkit.solve(m, np.array([[1.0, 1.0]]), loads=Loads(tip_moment=(0.005, 0.0, 0.0)))
    assert ok.status.tolist() == [Status.OK] and bool(ok.converged[0]) and float(ok.residual[0]) < 1e-12


def test_a_single_unconverged_row_raises():
    with pytest.raises(vnlkit.SolveError, match="did not converge"):
        vnlkit.solve("paper-1", [1.0, 1.0], loads=Loads(tip_moment=(1.0, 0.0, 0.0)))


def test_not_converged_through_the_numpy_path_too():
    m = vnlkit.load("paper-1")
    res = vnlkit.solve(m, np.array([[1.0, 1.0]]), loads=Loads(tip_moment=(1.0, 0.0, 0.0)), kernel="numpy")
    assert res.status.tolist() == [Status.NOT_CONVERGED]


# ---------------------------------------------------------------- every code has a message
def test_every_status_code_has_a_distinct_message():
    codes = [v for k, v in vars(Status).items() if k.isupper()]
    assert sorted(codes) == list(range(len(codes)))
    assert len({STATUS_MESSAGES[c] for c in codes}) == len(codes)


def test_subnormal_tensions_get_the_same_status_on_both_paths():
    """(Was a known gap: NaN with status 0 on the numpy path.  Both say TENSION_OUT_OF_RANGE now.)"""
    m = vnlkit.load("paper-1")
    T = np.array([[5e-324, 1e-323]])
    a = vnlkit.solve(m, T, kernel="numpy")
    b = vnlkit.solve(m, T)
    assert a.status.tolist() == b.status.tolist()
    assert not (a.valid & np.isnan(a.joint_angles).any(axis=-1)).any()
    assert a.status.tolist() == [Status.TENSION_OUT_OF_RANGE]
    assert "between 1e-12 and 1e+12 N" in a.errors()[0][1]
