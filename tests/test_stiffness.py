"""Stiffness and compliance against finite differences of the loaded solver; the tension-scaling law."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from scipy.spatial.transform import Rotation

import vnlkit
from vnlkit import Loads

from conftest import manipulators_and_tensions
from test_loads import potential


def fd_compliance(m, T, loads, h=1e-5):
    """Tip motion per unit tip wrench, by solving the loaded equilibrium with +-h of each component."""
    base = loads or Loads()
    C = np.zeros((6, 6))
    for i in range(6):
        poses = []
        for sgn in (1, -1):
            w = np.zeros(6)
            w[i] = sgn * h
            L = Loads(gravity=base.gravity, tip_force=np.asarray(base.tip_force) + w[:3],
                      tip_moment=np.asarray(base.tip_moment) + w[3:], point_forces=base.point_forces)
            poses.append(vnlkit.solve(m, T, loads=L, method="loaded", tol=1e-13).tip_pose)
        C[:3, i] = (poses[0][:3, 3] - poses[1][:3, 3]) / (2 * h)
        C[3:, i] = Rotation.from_matrix(poses[0][:3, :3] @ poses[1][:3, :3].T).as_rotvec() / (2 * h)
    return C


@pytest.mark.parametrize("name, loads", [
    ("paper-1", None),
    ("paper-4", None),
    ("paper-6", None),
    ("paper-6", Loads(gravity=(0, 0, -9.81), tip_force=(0.02, -0.01, 0.0))),
    ("paper-3", Loads(gravity=(9.81, 0, 0))),
])
def test_compliance_against_finite_differences(name, loads):
    m = vnlkit.load(name)
    T = np.array(vnlkit.paper_cases(name)[-1].tensions)
    C = vnlkit.tip_compliance(m, T, loads=loads)
    C_fd = fd_compliance(m, T, loads)
    np.testing.assert_allclose(C, C_fd, rtol=1e-3, atol=1e-3 * np.abs(C).max())


@settings(max_examples=10)
@given(manipulators_and_tensions())
def test_joint_stiffness_is_the_hessian_of_the_potential(mt):
    m, T = mt
    # loads scaled so that an equilibrium exists: their moment about any joint is at most 0.3 of the least
    # the tendons can make there, min_k r_k sum_j T_j (crossing); over 300 random draws every solve converged
    g, f = np.array([0.0, -2.0, -9.81]), np.array([0.05, 0.0, -0.02])
    capacity = float(((T @ m.crossing) * m.curve_radii).min())
    moment = (np.linalg.norm(f) + np.linalg.norm(g) * m.masses[1:].sum()) * m.straight_length
    k = min(1.0, 0.3 * capacity / moment)
    loads = Loads(gravity=tuple(k * g), tip_force=tuple(k * f))
    res = vnlkit.solve(m, T, loads=loads)
    assert res.valid  # no silent skip: an invalid state here is a finding
    K = vnlkit.joint_stiffness(m, T, loads=loads)
    phi, h = res.joint_angles, 1e-4
    E = np.eye(m.n_joints) * h
    ek, el = E[:, None, :], E[None, :, :]  # all (k, l) pairs at once, as one batch
    V = lambda p: potential(m, T, p, loads)  # noqa: E731
    H = (V(phi + ek + el) - V(phi + ek - el) - V(phi - ek + el) + V(phi - ek - el)) / (4 * h * h)
    np.testing.assert_allclose(K, H, atol=1e-5 * np.abs(K).max())
    np.testing.assert_allclose(K, K.T, atol=1e-15 * np.abs(K).max() + 1e-18)


@given(manipulators_and_tensions())
def test_scaling_tensions_divides_compliance(mt):
    m, T = mt
    C1 = vnlkit.tip_compliance(m, T)
    for s in (2.0, 0.25, 10.0):
        np.testing.assert_allclose(vnlkit.tip_compliance(m, s * T), C1 / s, rtol=1e-10, atol=1e-14 * np.abs(C1).max())
        np.testing.assert_allclose(vnlkit.joint_stiffness(m, s * T), s * vnlkit.joint_stiffness(m, T), rtol=1e-12)


def test_compliance_of_2T_is_half_that_of_T_paper():
    for name in vnlkit.builtin_names():
        T = np.array(vnlkit.paper_cases(name)[-1].tensions)
        np.testing.assert_allclose(vnlkit.tip_compliance(name, 2 * T), vnlkit.tip_compliance(name, T) / 2,
                                   rtol=1e-12, atol=1e-15)


def test_joint_stiffness_closed_form_and_batch():
    m = vnlkit.load("paper-2")
    T = np.array([[2, 2, 2, 1.0], [1, 1, 1, 1], [3, 1, 0.5, 2]])
    K = vnlkit.joint_stiffness(m, T)
    assert K.shape == (3, 9, 9)
    y, r = m.lateral_offsets, m.curve_radii
    expected = 0.5 * np.hypot(T @ y, T @ np.sqrt(r * r - y * y))
    np.testing.assert_allclose(np.diagonal(K, axis1=-2, axis2=-1), expected, rtol=1e-13)
    for i in range(3):
        np.testing.assert_allclose(vnlkit.tip_compliance(m, T[i]), vnlkit.tip_compliance(m, T)[i], atol=1e-15)


def test_principal_directions():
    C = vnlkit.tip_compliance("paper-1", [2.0, 1.0])
    d = vnlkit.compliance_directions(C)
    # a planar manipulator bending about world x: a tip force along x makes no joint moment
    assert d.rigid.shape == (3, 1)
    np.testing.assert_allclose(np.abs(d.rigid[:, 0]), [1, 0, 0], atol=1e-12)
    assert d.compliances[-1] > d.compliances[1] > 0
    # paper-6 moves in all three directions: nothing is rigid
    d6 = vnlkit.compliance_directions(vnlkit.tip_compliance("paper-6", [1, 2, 3, 1, 2, 1, 0.5, 1.0]))
    assert d6.rigid.shape == (3, 0) and (d6.compliances > 0).all()
    # straight, the rigid disks make the axis direction rigid
    ds = vnlkit.compliance_directions(vnlkit.tip_compliance("paper-6", np.ones(8) * 1.3))
    assert ds.rigid.shape == (3, 1)
    np.testing.assert_allclose(np.abs(ds.rigid[:, 0]), [0, 0, 1], atol=1e-9)


def _known_compliance(w, scale=1.0):
    """A 6x6 compliance whose force block has eigenvalues ``w`` on the columns of a fixed rotation, plus an
    antisymmetric part (which compliance_directions must ignore: it uses the symmetric part)."""
    from scipy.spatial.transform import Rotation

    Q = Rotation.from_rotvec([0.3, -0.5, 0.8]).as_matrix()
    C = np.zeros((6, 6))
    C[:3, :3] = scale * (Q @ np.diag(w) @ Q.T + np.array([[0, 1, 2], [-1, 0, 3], [-2, -3, 0]]) * 1e-4)
    return C, Q


def _same_axis(a, b):
    return abs(abs(float(np.dot(a, b))) - 1.0) < 1e-12


@pytest.mark.parametrize("scale", [1.0, 1e-12, 1e6])
def test_compliance_directions_of_a_known_matrix(scale):
    """Eigenvalues 0 (rigid), 2e-3 and 5e-3 m/N (times a scale: the rigid test is relative) on known axes."""
    C, Q = _known_compliance([0.0, 2e-3, 5e-3], scale)
    d = vnlkit.compliance_directions(C)
    np.testing.assert_allclose(d.compliances, np.array([0.0, 2e-3, 5e-3]) * scale, rtol=1e-12, atol=0)
    assert d.compliances[0] == 0.0  # exactly: a rigid direction reports no compliance
    for i in range(3):
        assert _same_axis(d.directions[:, i], Q[:, i])
    assert _same_axis(d.softest, Q[:, 2]) and _same_axis(d.stiffest, Q[:, 1])
    assert d.rigid.shape == (3, 1) and _same_axis(d.rigid[:, 0], Q[:, 0])


def test_compliance_directions_rigid_is_relative_and_inclusive():
    # a 1e-20 m/N eigenvalue next to 1e-3 m/N is rigid (rtol 1e-9) and reported as exactly 0
    C, Q = _known_compliance([1e-20, 1e-3, 4e-3])
    d = vnlkit.compliance_directions(C)
    assert d.compliances[0] == 0.0 and d.rigid.shape == (3, 1)
    # with rtol = 0 only an exact zero is rigid
    C0 = np.zeros((6, 6))
    C0[:3, :3] = np.diag([0.0, 1e-3, 2e-3])
    d0 = vnlkit.compliance_directions(C0, rtol=0.0)
    assert d0.rigid.shape == (3, 1) and _same_axis(d0.rigid[:, 0], [1, 0, 0])
    assert _same_axis(d0.stiffest, [0, 1, 0]) and _same_axis(d0.softest, [0, 0, 1])


def test_compliance_directions_when_everything_is_rigid():
    d = vnlkit.compliance_directions(np.zeros((6, 6)))
    assert d.rigid.shape == (3, 3) and (d.compliances == 0).all()
    assert d.stiffest.shape == (3,) and np.isnan(d.stiffest).all()
