"""Mutation survivors of ``vnlkit._solve`` (scripts/mutation): which model ``vnlkit.solve`` dispatches to.

Expected values: the frictionless and friction solvers called directly (``solve_frictionless``,
``solve_friction``); zero friction is the frictionless model exactly (docs/model.md, section 8).
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit._friction import solve_friction
from vnlkit._frictionless import solve_frictionless


def test_a_name_loads_the_builtin_manipulator():
    a = vnlkit.solve("paper-1", [2.0, 1.0])
    b = solve_frictionless(vnlkit.load("paper-1"), [2.0, 1.0])
    assert a.manipulator == vnlkit.load("paper-1")
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)


def test_without_friction_anywhere_it_is_the_frictionless_solve():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(0).uniform(0.2, 3.0, (3, 8))
    ref = solve_frictionless(m, T)
    for kw in ({}, {"friction": 0.0}, {"friction": np.zeros(8)}, {"friction": 0}):
        res = vnlkit.solve(m, T, **kw)
        assert res.method == "closed_form" and res.friction is None
        np.testing.assert_array_equal(res.joint_angles, ref.joint_angles)


def test_friction_given_or_from_the_manipulator_takes_the_friction_solve():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(1).uniform(0.2, 3.0, (3, 8))
    ref = solve_friction(m, T, np.full(8, 0.1), None)
    for res in (vnlkit.solve(m, T, friction=0.1), vnlkit.solve(m, T, friction=[0.1] * 8),
                vnlkit.solve(m.replace(tendon_friction=np.full(8, 0.1)), T)):
        np.testing.assert_allclose(res.friction, 0.1)
        np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-13)
        assert np.abs(res.joint_angles - solve_frictionless(m, T).joint_angles).max() > 1e-4
    # friction=0 overrides the manipulator's: the frictionless model again
    zero = vnlkit.solve(m.replace(tendon_friction=np.full(8, 0.1)), T, friction=0.0)
    assert zero.friction is None
    np.testing.assert_array_equal(zero.joint_angles, solve_frictionless(m, T).joint_angles)


def test_the_sliding_branch_and_options_reach_the_friction_solve():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(2).uniform(0.2, 3.0, (2, 8))
    s = np.where(np.arange(8) % 2 == 0, 1, -1) * np.ones((2, 1))
    a = vnlkit.solve(m, T, friction=0.1, sliding=s)
    b = solve_friction(m, T, np.full(8, 0.1), s)
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    np.testing.assert_array_equal(a.sliding, s)
    loads = vnlkit.Loads(tip_force=(0.0, 0.005, 0.0))
    c = vnlkit.solve(m, T, friction=0.1, loads=loads, kernel="numpy", tol=1e-12)
    d = solve_friction(m, T, np.full(8, 0.1), None, loads=loads, kernel="numpy", tol=1e-12)
    np.testing.assert_array_equal(c.joint_angles, d.joint_angles)
    with pytest.raises(vnlkit.ShapeError, match=r"friction"):
        vnlkit.solve(m, T, friction=[0.1, 0.2])


@pytest.mark.parametrize("friction", [None, 0.1])
def test_kernel_method_and_options_are_passed_on_not_dropped(friction):
    # a value the called solver refuses proves that solve() hands it on: dropping `kernel`, `method` or
    # `**options` on the way would silently solve with the defaults instead of raising
    m = vnlkit.load("paper-6")
    kw = {} if friction is None else {"friction": friction}
    with pytest.raises(ValueError, match=r"Expected `kernel` to be one of .*got 'bogus'"):
        vnlkit.solve(m, np.ones(8), kernel="bogus", **kw)
    with pytest.raises(ValueError, match=r"bogus"):
        vnlkit.solve(m, np.ones(8), method="bogus", **kw)
    with pytest.raises(TypeError, match=r"options \['bogus'\]"):
        vnlkit.solve(m, np.ones(8), bogus=1, **kw)


def test_a_manipulator_object_is_used_as_given():
    # mutants 6 and 8 of solve (always going through _io.load) are equivalent: load() returns a Manipulator
    # unchanged (the same object), checked here so the equivalence stays true
    m = vnlkit.load("paper-6").replace(tendon_friction=np.full(8, 0.05))
    assert vnlkit.load(m) is m
    assert vnlkit.solve(m, np.ones(8)).manipulator is m
