"""Every status code of ``result.status`` is reachable, and each is set where (and only where) it should be.

Codes 1-4 have tests in test_statics.py / test_loads.py; this file adds the two a mutation audit found
untested (removing the line that sets them passed every test):

* ``NOT_SOLVABLE`` (5): the paper's recursion flags a joint whose Eq. (12) has no root,
  ``|delta| > sqrt(alpha^2 + beta^2)``.  In exact arithmetic that never happens for valid tensions (the
  recursion reproduces the closed form, docs/model.md section 3), so the flag is reached only where the
  floating-point evaluation of Eq. (12) breaks down: tensions near the largest double, where ``alpha``
  and ``beta`` overflow, and subnormal tensions, where they underflow to 0/0.  The closed form solves the
  same rows (it has no sums that overflow), which is why the code exists: it is the recursion's honest
  answer, not a state of the manipulator.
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


# ---------------------------------------------------------------- NOT_SOLVABLE (5)
def test_not_solvable_where_eq_12_overflows():
    """1e308 N in both tendons of paper-1: alpha = r F_z + ... overflows, R = hypot(alpha, beta) is inf
    or NaN, and the recursion cannot place phi; the ordinary rows of the same batch are solved."""
    m = vnlkit.load("paper-1")
    T = np.array([[2.0, 1.0], [1e308, 1e308], [1.0, 1.0]])
    res = _recursion(m, T)
    assert res.status.tolist() == [Status.OK, Status.NOT_SOLVABLE, Status.OK]
    assert res.valid.tolist() == [True, False, True]
    assert np.isnan(res.joint_angles[1]).all()
    # the good rows are the closed form's (the recursion matches it to 1e-12 rad, test_statics.py)
    np.testing.assert_allclose(res.joint_angles[[0, 2]], vnlkit.solve(m, T[[0, 2]]).joint_angles, atol=1e-12)
    assert dict(res.errors()) == {(1,): STATUS_MESSAGES[Status.NOT_SOLVABLE]}
    assert "solvability condition" in dict(res.errors())[(1,)]


def test_not_solvable_where_eq_12_underflows():
    """5e-324 N and 1e-323 N (subnormal): every term of Eq. (12) underflows and R = 0."""
    m = vnlkit.load("paper-1")
    res = _recursion(m, np.array([[5e-324, 1e-323], [2.0, 1.0]]))
    assert res.status.tolist() == [Status.NOT_SOLVABLE, Status.OK]


def test_the_closed_form_solves_the_row_the_recursion_cannot():
    """Same tensions, other path: the closed form's atan2 of two sums does not overflow."""
    m = vnlkit.load("paper-1")
    for kernel in ("numpy", "auto"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # (the slack check's sum overflows to inf > 0)
            res = vnlkit.solve(m, np.array([[1e308, 1e308]]), kernel=kernel)
        assert res.status.tolist() == [Status.OK]
        np.testing.assert_allclose(res.joint_angles, 0.0, atol=1e-15)  # equal tensions: straight


def test_not_solvable_is_never_set_for_ordinary_tensions(paper):
    """Every Table I case, and the same cases scaled over 24 decades: the flag stays off."""
    T = np.array([c.tensions for c in vnlkit.paper_cases(paper.name)])
    for s in (1e-12, 1.0, 1e12):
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
    assert sorted(codes) == list(range(7))
    assert len({STATUS_MESSAGES[c] for c in codes}) == 7


def test_subnormal_tensions_get_the_same_status_on_both_paths():
    """Subnormal tensions make sum T sqrt(r^2 - y^2) underflow to 0: both paths say SLACK_JOINT (3)."""
    m = vnlkit.load("paper-1")
    T = np.array([[5e-324, 1e-323]])
    a = vnlkit.solve(m, T, kernel="numpy")
    b = vnlkit.solve(m, T)
    assert a.status.tolist() == b.status.tolist()
    assert not (a.valid & np.isnan(a.joint_angles).any(axis=-1)).any()
    assert a.status.tolist() == [Status.SLACK_JOINT]
    assert "underflow" in a.errors()[0][1]
