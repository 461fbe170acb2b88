"""Inverse statics and tip-force estimation: round trips through the forward solver."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

import vnlkit
from vnlkit import Loads

from conftest import manipulators_and_tensions


# (tensions 0.05-5 N: a shape made with a tendon at 0 N can need it slack, which min_tension forbids; with
# holes within 1e-1..1e-6 of the axis the least-norm check misses by up to ~1e-6 relative: test_corners.py)
@given(manipulators_and_tensions(tension_styles=("uniform",), styles=("typical", "extreme_radii",
                                                                     "offsets_at_limit")))
def test_tensions_for_angles_round_trip(mt):
    m, T0 = mt
    phi = vnlkit.solve(m, T0).joint_angles
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.2)
    assert (T >= 0.2 - 1e-12).all()
    np.testing.assert_allclose(vnlkit.solve(m, T).joint_angles, phi, rtol=0, atol=1e-9)
    # least norm: no feasible tension vector of the same angles is shorter than T (scaled copies of T0
    # hold the same angles; the smallest admissible one is no shorter)
    s = 0.2 / max(T0.min(), 1e-12)
    if np.isfinite(s) and T0.min() > 0:
        assert np.linalg.norm(T) <= np.linalg.norm(s * T0) * (1 + 1e-9)


@pytest.mark.parametrize("name", vnlkit.builtin_names())
def test_tensions_for_angles_with_stiffness_and_loads(name):
    m = vnlkit.load(name)
    T0 = np.array(vnlkit.paper_cases(name)[-1].tensions)
    loads = Loads(gravity=(0, 0, -9.81), tip_force=(0.01, 0.02, 0))
    res = vnlkit.solve(m, T0, loads=loads)
    K0 = np.diag(vnlkit.joint_stiffness(m, T0, loads=loads))
    T = vnlkit.tensions_for_angles(m, res.joint_angles, min_tension=0.1, stiffness=K0, loads=loads)
    back = vnlkit.solve(m, T, loads=loads)
    np.testing.assert_allclose(back.joint_angles, res.joint_angles, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.diag(vnlkit.joint_stiffness(m, T, loads=loads)), K0, rtol=1e-8)
    assert (T >= 0.1 - 1e-12).all()


def test_unholdable_angles_report_the_nearest():
    m = vnlkit.load("paper-1")
    target = np.radians([10, 20, 10, 10, 10, 10, 10, 10, 10])  # one tendon pair cannot bend joints unequally
    with pytest.raises(vnlkit.InverseError, match="nearest reachable joint angles") as info:
        vnlkit.tensions_for_angles(m, target)
    near = info.value.nearest_angles
    assert near.shape == (9,) and np.ptp(near) < 1e-12  # the reachable set: equal angles
    # min_tension too high to hold a strong bend with the weak side
    with pytest.raises(vnlkit.InverseError):
        vnlkit.tensions_for_angles(m, np.full(9, np.radians(-30)), stiffness=1e-4)


@pytest.mark.parametrize("name, T_true", [("paper-6", [1, 2, 3, 1, 2, 1, 0.5, 1.0]),
                                          ("paper-4", [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]),
                                          ("paper-3", [1.0, 2.0, 1.5])])
def test_tensions_for_tip_reaches_a_reachable_target(name, T_true):
    m = vnlkit.load(name)
    target = vnlkit.solve(m, T_true).tip_pose
    sol = vnlkit.tensions_for_tip(m, target[:3, 3], min_tension=0.1)
    assert sol.reachable and sol.position_error < 1e-6
    assert (sol.tensions >= 0.1 - 1e-12).all()
    np.testing.assert_allclose(vnlkit.solve(m, sol.tensions).tip_pose[:3, 3], target[:3, 3], atol=1e-6)


def test_tensions_for_tip_with_orientation_and_loads():
    m = vnlkit.load("paper-6")
    loads = Loads(gravity=(0, 0, -9.81))
    target = vnlkit.solve(m, [1, 2, 3, 1, 2, 1, 0.5, 1.0], loads=loads).tip_pose
    sol = vnlkit.tensions_for_tip(m, target[:3, 3], target[:3, :3], loads=loads)
    assert sol.reachable and sol.position_error < 1e-6 and sol.orientation_error < 1e-5


def test_unreachable_tip_is_reported():
    sol = vnlkit.tensions_for_tip("paper-1", [0.05, 0.05, 0.05], starts=3)  # planar: x = 0 always
    assert not sol.reachable and sol.position_error > 0.04


@pytest.mark.parametrize("name", ["paper-4", "paper-6", "paper-1"])
def test_estimated_tip_force_recovers_the_applied_one(name):
    m = vnlkit.load(name)
    T = np.array(vnlkit.paper_cases(name)[-1].tensions)
    F = np.array([0.04, -0.03, 0.02])
    M = np.array([0.0005, 0.001, -0.0003])
    res = vnlkit.solve(m, T, loads=Loads(tip_force=F, tip_moment=M), tol=1e-13)
    for moment in (False, True):
        w_true = np.r_[F, M] if moment else F
        if not moment:
            res_f = vnlkit.solve(m, T, loads=Loads(tip_force=F), tol=1e-13)
            est = vnlkit.estimate_tip_force(m, T, res_f.joint_angles, moment=False)
        else:
            est = vnlkit.estimate_tip_force(m, T, res.joint_angles, moment=True)
        w = est.force if not moment else np.r_[est.force, est.moment]
        P = est.observable @ est.observable.T  # projector on the observable wrench directions
        np.testing.assert_allclose(P @ w, P @ w_true, rtol=1e-6, atol=1e-6 * np.linalg.norm(w_true))
        assert est.covariance.shape == (w.size, w.size)
        for v in est.unobservable.T:  # unobservable directions make no joint moment
            J = vnlkit.tip_jacobian(m, res.joint_angles)
            Jw = J if moment else J[:3]
            assert np.abs(Jw.T @ v).max() < 1e-9


def test_estimation_with_known_gravity():
    m = vnlkit.load("paper-6")
    T = np.ones(8) * 1.5
    F = np.array([0.01, 0.02, -0.03])
    g = Loads(gravity=(0, -9.81, 0))
    res = vnlkit.solve(m, T, loads=Loads(gravity=g.gravity, tip_force=F), tol=1e-13)
    est = vnlkit.estimate_tip_force(m, T, res.joint_angles, moment=False, loads=g)
    np.testing.assert_allclose(est.force, F, rtol=1e-6, atol=1e-8)
    assert est.unobservable.shape == (3, 0)
