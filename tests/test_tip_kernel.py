"""The compiled tip-target inverse (vnlkit._kernels.tip_inverse) against the numpy reference parts."""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import _kernels
from vnlkit import _kinematics as kin
from vnlkit._inverse import moment_arms
from vnlkit._loads import stiffness_matrix

pytestmark = pytest.mark.skipif(not _kernels.AVAILABLE, reason="numba not installed")


def _reference(m, T, target, R_target, length):
    """Residual and Jacobian in the tensions from numpy: tip_pose, tip_jacobian and -K^-1 A^T."""
    phi = vnlkit.solve(m, T, kernel="numpy").joint_angles
    pose = kin.tip_pose(m, phi)
    J = kin.tip_jacobian(m, phi)
    a, _ = moment_arms(m, phi)
    dphi = -np.linalg.solve(stiffness_matrix(m, T, phi, None), a.T)
    r, jac = [pose[:3, 3] - target], [J[:3] @ dphi]
    if R_target is not None:
        from scipy.spatial.transform import Rotation

        r.append(Rotation.from_matrix(pose[:3, :3] @ R_target.T).as_rotvec() * length)
        jac.append(J[3:] @ dphi * length)
    return np.concatenate(r), np.vstack(jac)


@pytest.mark.parametrize("name", ["paper-6", "paper-4", "paper-3"])
def test_residual_and_jacobian_match_numpy(name):
    m = vnlkit.load(name)
    rng = np.random.default_rng(3)
    T = rng.uniform(0.2, 3.0, m.n_tendons)
    target_pose = vnlkit.solve(m, rng.uniform(0.2, 3.0, m.n_tendons)).tip_pose
    for R in (None, target_pose[:3, :3]):
        ok, r, J = _kernels.tip_residual(m, T, target_pose[:3, 3], R, 0.2)
        r_ref, J_ref = _reference(m, T, target_pose[:3, 3], R, 0.2)
        assert ok
        np.testing.assert_allclose(r, r_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-12)


def test_a_joint_without_tension_is_refused():
    m = vnlkit.load("paper-1")
    ok, _, _ = _kernels.tip_residual(m, np.zeros(2), np.zeros(3))
    assert not ok


@pytest.mark.parametrize("orientation", [False, True])
def test_compiled_and_scipy_inverse_reach_the_same_target(orientation):
    m = vnlkit.load("paper-6")
    target = vnlkit.solve(m, [1, 2, 3, 1, 2, 1, 0.5, 1.0]).tip_pose
    R = target[:3, :3] if orientation else None
    fast = vnlkit.tensions_for_tip(m, target[:3, 3], R, min_tension=0.2)
    ref = vnlkit.tensions_for_tip(m, target[:3, 3], R, min_tension=0.2, kernel="numpy", starts=2)
    for sol in (fast, ref):
        assert sol.reachable and sol.position_error < 1e-9
        assert sol.tensions.min() == pytest.approx(0.2, abs=1e-12)  # ratios only: scaled to the bound
    # what the compiled inverse reports is vnlkit.solve's answer for its tensions (numpy path, 1e-12)
    back = vnlkit.solve(m, fast.tensions, kernel="numpy")
    np.testing.assert_allclose(fast.tip_pose, back.tip_pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.joint_angles, back.joint_angles, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.tip_pose[:3, 3], target[:3, 3], rtol=0, atol=1e-9)
    if orientation:
        assert fast.orientation_error < 1e-8


def test_warm_start_takes_fewer_evaluations_and_accepts_a_solution_or_tensions():
    m = vnlkit.load("paper-6")
    target = vnlkit.solve(m, [1, 2, 3, 1, 2, 1, 0.5, 1.0]).tip_pose[:3, 3]
    first = vnlkit.tensions_for_tip(m, target)
    step = target + [0.0, 5e-4, -2e-4]
    cold = vnlkit.tensions_for_tip(m, step)
    warm = vnlkit.tensions_for_tip(m, step, initial=first)
    warm2 = vnlkit.tensions_for_tip(m, step, initial=first.tensions.tolist())
    assert cold.reachable and warm.reachable and warm.nfev < cold.nfev
    np.testing.assert_array_equal(warm.tensions, warm2.tensions)
    with pytest.raises(vnlkit.ShapeError, match="initial"):
        vnlkit.tensions_for_tip(m, step, initial=[1.0, 2.0])
    with pytest.raises(ValueError, match="max_tension"):
        vnlkit.tensions_for_tip(m, step, min_tension=1.0, max_tension=0.5)
    with pytest.raises(ValueError, match="kernel"):
        vnlkit.tensions_for_tip(m, step, kernel="fortran")


def test_bounds_hold_and_an_unreachable_target_is_the_nearest():
    m = vnlkit.load("paper-6")
    target = vnlkit.solve(m, [1, 2, 3, 1, 2, 1, 0.5, 1.0]).tip_pose[:3, 3]
    sol = vnlkit.tensions_for_tip(m, target, min_tension=0.5, max_tension=2.0, starts=3)
    assert (sol.tensions >= 0.5 - 1e-12).all() and (sol.tensions <= 2.0 + 1e-12).all()
    far = vnlkit.tensions_for_tip(m, [0.0, 0.0, 0.5], starts=2)  # above the straight tip: out of reach
    assert not far.reachable and far.position_error == pytest.approx(0.5 - m.straight_length, rel=1e-6)


def test_displacements_for_tip_follows_with_a_warm_start():
    m = vnlkit.load("paper-6")
    target = vnlkit.solve(m, [1, 2, 3, 1, 2, 1, 0.5, 1.0]).tip_pose[:3, 3]
    k = np.full(m.n_tendons, 2000.0)  # N/m
    first = vnlkit.displacements_for_tip(m, target, stiffnesses=k, pretensions=np.full(m.n_tendons, 0.5))
    step = vnlkit.displacements_for_tip(m, target + [5e-4, 0.0, 0.0], stiffnesses=k, pretensions=np.full(m.n_tendons, 0.5), initial=first)
    assert first.reachable and step.reachable
    np.testing.assert_allclose(vnlkit.solve(m, step.tensions, kernel="numpy").tip_pose[:3, 3], target + [5e-4, 0, 0],
                               rtol=0, atol=1e-9)


def test_the_compiled_search_holds_tensions_at_the_upper_bound_and_still_reaches():
    # paper-6, max_tension 1 N: 12 tip positions made by the forward solve at tensions in [0.1, 3] N, one of them 3 N
    # (numpy's default_rng(5)), so the bounded Levenberg-Marquardt search (vnlkit._kernels._tip_lm) presses tensions
    # against the upper bound on its way; the redundant tendons (8 for a 3-D position) reach every one within the
    # bounds. A tension at its upper bound stays held only while the step would raise it (`_tip_step`): held the other
    # way round, 3 of these 12 are missed by 0.01-0.04 m. Achieved position errors <= 8e-12 m, checked to 1e-10 m
    m = vnlkit.load("paper-6")
    rng = np.random.default_rng(5)
    for i in range(12):
        T = rng.uniform(0.1, 3.0, m.n_tendons)
        T[rng.integers(m.n_tendons)] = 3.0
        target = vnlkit.solve(m, T).tip_pose[:3, 3]
        sol = vnlkit.tensions_for_tip(m, target, max_tension=1.0, starts=4)
        assert sol.reachable and sol.position_error <= 1e-10, (i, sol.position_error)
        assert (sol.tensions >= 0.0).all() and (sol.tensions <= 1.0).all(), (i, sol.tensions)
