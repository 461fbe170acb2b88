"""Properties at the corners the shared strategies now reach: random loads on corner manipulators,
zero-tension tendons, nearly slack joints, extreme radii and offsets (strategies in conftest.py).

Tolerances are relative to the problem's own scale (tensions drawn over six decades, moment arms from
1e-8 m to 0.2 m), and each states what it was measured at.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import vnlkit
from vnlkit import Status, _kernels

from conftest import (STYLES, TENSION_STYLES, manipulators, manipulators_and_tensions,
                      random_loads, random_tensions)
from test_loads import fd_gradient, potential


@st.composite
def loaded_states(draw):
    m, T = draw(manipulators_and_tensions(max_joints=8))
    return m, T, draw(random_loads(m, T))


@settings(max_examples=30)
@given(loaded_states())
def test_random_loads_converge_to_a_stationary_potential(mts):
    """Loads at most 0.3 of what the tendons can hold always have an equilibrium: the solver must find it,
    and there the gradient of the potential (built from the kinematics alone) vanishes.
    The solver stops at max |G| < 1e-12 N m (absolute, its documented tol), so the gradient is allowed that
    plus 1e-6 of the joint moment scale max_k r_k sum T (for the finite difference)."""
    m, T, loads = mts
    res = vnlkit.solve(m, T[None, :], loads=loads)
    assert res.converged[0] and res.status[0] in (Status.OK, Status.OUT_OF_CONTACT_RANGE)
    assert float(res.residual[0]) < 1e-12
    phi = res.joint_angles[0]
    has_moment = any(loads.tip_moment)  # a world-fixed moment has no potential: check G instead
    if not has_moment:
        scale = float(np.max((T @ m.crossing) * m.curve_radii))
        g = fd_gradient(lambda p: potential(m, T, p, loads), phi, h=1e-7)
        assert np.abs(g).max() <= 1e-6 * scale + 2e-12


@settings(max_examples=30)
@given(loaded_states())
def test_random_loads_compiled_and_numpy_agree(mts):
    m, T, loads = mts
    if not _kernels.AVAILABLE:
        pytest.skip("numba not installed (the `fast` extra)")
    a = vnlkit.solve(m, T[None, :], loads=loads)
    b = vnlkit.solve(m, T[None, :], loads=loads, kernel="numpy")
    assert a.status.tolist() == b.status.tolist()
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-9)


@given(manipulators_and_tensions(batch=6))
def test_corner_tensions_are_valid_and_both_paths_agree(mt):
    """Zero-tension tendons and 1e-9 N tendons are valid input: no row flagged, recursion = closed form.
    (Measured over 400 draws of every style: <= 3.9e-13 rad; allowed 1e-11.)"""
    m, T = mt
    a = vnlkit.solve(m, T)
    b = vnlkit.solve(m, T, method="recursion")
    assert a.valid.all() and b.valid.all()
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-11)


@given(manipulators(max_joints=3, max_tendons=2))
def test_the_strategy_honours_its_limits(m):
    assert 1 <= m.n_joints <= 3 and 1 <= m.n_tendons <= 2


def test_the_strategies_reach_every_corner():
    """Each style produces what it says (so that the properties above really see the corners)."""
    rng = np.random.default_rng(0)
    from conftest import random_manipulator

    for style in STYLES:
        for _ in range(20):
            m = random_manipulator(rng, style=style)
            limit = min(m.curve_radii.min(), m.disk_radii.min())
            if style == "offsets_at_limit":
                assert (m.tendon_offsets >= (1 - 1e-3) * limit).all() and (m.tendon_offsets < limit).all()
            elif style == "tiny_offsets":
                assert (m.tendon_offsets <= 0.1 * limit).all()
            elif style == "extreme_radii":
                assert (m.curve_radii >= 0.5e-3).all() and (m.curve_radii <= 0.2).all()
    m = random_manipulator(rng, n_joints=6, n_tendons=5)
    for style in TENSION_STYLES:
        T = random_tensions(rng, m, (200, 5), style)
        assert (T >= 0).all() and (T[:, 0] > 0).all()
        if style in ("some_zero", "near_slack"):
            assert (T[:, 1:] == 0).any()
        if style == "near_slack":
            assert (T[:, 0] <= 1e-4).all()
        if style == "decades":
            assert T.max() / T.min() > 1e4


def test_a_nearly_slack_joint_is_still_solved():
    """paper-6 with the distal set at 1e-9 N: joints 7-9 are held by 1e-9 N and still have an angle (the
    direction of sum T (y, sqrt(r^2 - y^2)) does not depend on the scale), the proximal ones by newtons."""
    m = vnlkit.load("paper-6")
    T = np.array([1e-9, 2.0, 1e-9, 1.0, 3e-9, 1.0, 1e-9, 1.0])  # even: distal set (disk 9), odd: disk 6
    res = vnlkit.solve(m, T)
    ref = vnlkit.solve(m, np.r_[1.0, 0, 1.0, 0, 3.0, 0, 1.0, 0] + np.r_[0, 2.0, 0, 1.0, 0, 1.0, 0, 1.0] * 1e9)
    np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-12)
    K = np.diag(vnlkit.joint_stiffness(m, T))
    assert (K[6:] < 1e-10).all() and (K[:6] > 1e-3).all()  # the distal joints are nearly free


@pytest.mark.xfail(strict=False, reason="known gap with scipy < 1.17: tensions_for_angles' least-norm answer can be "
                   "longer than a feasible tension vector when the holes sit near the axis (moment arms "
                   "1e-8..1e-4 m): by 2e-7 (relative) with 0.05-5 N tensions, 1.6e-6 over six decades (SLSQP's "
                   "stopping rule); found by the corner strategies.  scipy 1.17.1's SLSQP passes it (8.6e-6 "
                   "shorter than the feasible vector), so the mark is not strict: the outcome depends on scipy")
def test_least_norm_with_tiny_moment_arms_and_six_decades_of_tension():
    m = vnlkit.Manipulator(
        disk_lengths=[0.01561289, 0.00822527, 0.01144459, 0.00902165, 0.01521712, 0.01320242, 0.01517448],
        disk_radii=[0.00676652, 0.00310994, 0.00472747, 0.00444492, 0.00561347, 0.00735047, 0.00600934],
        joint_orientations=[-2.6320037, -1.60672781, -1.92030432, 1.98058122, -1.01089682, -2.89266433],
        curve_radii=[0.00904965, 0.00340334, 0.00764113, 0.00476628, 0.0042198, 0.0044796],
        tendon_angles=[0.475145, -0.97467137, -2.32393926, -2.09934923, -1.07131284],
        tendon_offsets=[1.91998319e-08, 9.51206779e-05, 1.00710173e-08, 2.98310345e-05, 1.09492161e-04],
        tendon_end_disks=[6, 5, 1, 5, 5])
    T0 = np.array([4.55340870e+02, 1.16940600e+00, 7.20215119e+02, 3.05503467e-03, 4.40691823e+00])
    phi = vnlkit.solve(m, T0).joint_angles
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.2)
    feasible = 0.2 / T0.min() * T0  # holds the same angles, every tension >= 0.2 N
    assert np.linalg.norm(T) <= np.linalg.norm(feasible) * (1 + 1e-9)
