"""The compiled loaded kernel's Jacobian against central finite differences of the kernel's own residual.

test_kernels.py compares the compiled ``G`` and ``K`` with the numpy path; test_loads.py checks the numpy
``K`` against finite differences.  This file closes the triangle without the numpy path: a bug common to
both implementations of ``K`` (or one in the kernel that the numpy comparison's random states miss)
shows up as a mismatch between the kernel's ``K`` and the slope of the kernel's ``G``.

Tolerance: with step h the central difference has truncation error ~h^2 |G'''| and round-off
~eps |G| / h; h = 1e-6 rad balances them.  Measured over 60 random states (seeds 0-59 of the first
test's construction): max |K - K_fd| = 2.8e-11 relative to 1 + max |K| (N m/rad); the check allows 1e-9.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import vnlkit
from vnlkit import Loads, PointForce, _kernels, _loads

from conftest import random_manipulator

pytestmark = pytest.mark.skipif(not _kernels.AVAILABLE, reason="numba not installed (the `fast` extra)")

H = 1e-6
TOL = 1e-9


def _kernel_terms(m, T, phi, loads, scale):
    G, K = _loads._residual(m, T, phi, loads, scale)  # 2-D phi with a Jacobian: the compiled path
    return G, K


def _fd_jacobian(m, T, phi, loads, scale):
    B, n = phi.shape
    K_fd = np.zeros((B, n, n))
    for l in range(n):
        e = np.zeros(n)
        e[l] = H
        Gp, _ = _kernel_terms(m, T, phi + e, loads, scale)
        Gm, _ = _kernel_terms(m, T, phi - e, loads, scale)
        K_fd[:, :, l] = (Gp - Gm) / (2 * H)
    return K_fd


def _loads_for(m, rng):
    n = m.n_joints
    return Loads(gravity=tuple(rng.normal(0, 5, 3)), tip_force=tuple(rng.normal(0, 0.2, 3)),
                 tip_moment=tuple(rng.normal(0, 0.002, 3)),
                 point_forces=[PointForce(disk=int(rng.integers(1, n + 1)), force=tuple(rng.normal(0, 0.2, 3)),
                                          point=tuple(rng.normal(0, 0.003, 3))) for _ in range(2)])


@settings(max_examples=20)
@given(st.integers(0, 2**32 - 1))
def test_compiled_jacobian_is_the_slope_of_the_compiled_residual(seed):
    rng = np.random.default_rng(seed)
    m = random_manipulator(rng)
    loads = _loads_for(m, rng)
    B = 4
    T = rng.uniform(0.0, 3.0, (B, m.n_tendons))
    T[:, 0] += 0.1
    phi = rng.normal(0, 0.4, (B, m.n_joints))
    scale = rng.uniform(0, 1, B)
    G, K = _kernel_terms(m, T, phi, loads, scale)
    assert G.shape == (B, m.n_joints) and K.shape == (B, m.n_joints, m.n_joints)
    K_fd = _fd_jacobian(m, T, phi, loads, scale)
    for b in range(B):
        np.testing.assert_allclose(K[b], K_fd[b], rtol=0, atol=TOL * (1 + np.abs(K[b]).max()))


@pytest.mark.parametrize("name", ["paper-1", "paper-4", "paper-6"])
def test_compiled_jacobian_at_the_loaded_equilibrium(name):
    """At a converged loaded state (where Newton uses K), with every kind of load at once."""
    m = vnlkit.load(name)
    T = np.array(vnlkit.paper_cases(name)[-1].tensions)
    loads = Loads(gravity=(0, 0, -9.81), tip_force=(0.05, -0.08, -0.03), tip_moment=(0.001, 0.0, -0.0005),
                  point_forces=[PointForce(disk=3, force=(0.0, 0.04, 0.0), point=(0.002, 0.0, 0.001))])
    phi = vnlkit.solve(m, T, loads=loads).joint_angles[None, :]
    one = np.ones(1)
    G, K = _kernel_terms(m, T[None, :], phi, loads, one)
    assert np.abs(G).max() < 1e-12  # the solver's tolerance: it is the equilibrium
    K_fd = _fd_jacobian(m, T[None, :], phi, loads, one)
    np.testing.assert_allclose(K[0], K_fd[0], rtol=0, atol=TOL * (1 + np.abs(K).max()))
    # and K is the symmetric Hessian for forces-only loads; the world-fixed moment adds the antisymmetric part
    forces_only = Loads(gravity=loads.gravity, tip_force=loads.tip_force, point_forces=loads.point_forces)
    _, Kf = _kernel_terms(m, T[None, :], phi, forces_only, one)
    np.testing.assert_allclose(Kf[0], Kf[0].T, rtol=0, atol=1e-12 * np.abs(Kf).max())


def test_the_compiled_residual_is_the_balance_of_joint_moments():
    """G by hand for one joint: paper-1 straight under a lateral tip force f along +y: every joint k sees
    the tendon term sum_j T_j r sin(psi_j) = r (T_0 - T_1) d / r ... i.e. (T_0 - T_1) d for the pair at
    +-90 deg, minus the force's moment about joint k's rolling axis (x) through its contact centre."""
    m = vnlkit.load("paper-1")
    f = 0.02
    loads = Loads(tip_force=(0.0, f, 0.0))
    T = np.array([[2.0, 1.0]])
    phi = np.zeros((1, m.n_joints))
    G, _ = _kernel_terms(m, T, phi, loads, np.ones(1))
    d = 0.0035
    # straight: joint k's contact centre is at height sum_{i<k} L_i (apex of disk k-1's top face); the tip
    # at the straight length 120 mm; a +y force at height z_tip about the x axis through z_k: -(z_tip - z_k) f
    z_k = np.cumsum(m.disk_lengths)[:-1]
    Q = -(m.straight_length - z_k) * f
    # tendon 0 is at 90 deg (y = +d): sin(psi) = d / r, so the tendon term is (T0 - T1) d
    np.testing.assert_allclose(G[0], (2.0 - 1.0) * d - Q, rtol=1e-12)
