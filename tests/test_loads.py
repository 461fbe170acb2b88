"""External loads: the coupled solver against potentials built from kinematics alone, and stability."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

import vnlkit
from vnlkit import Loads, PointForce, Status
from vnlkit import _loads

from conftest import manipulators_and_tensions

G = (0.0, 0.0, -9.81)


def potential(m, T, phi, loads):
    """Total potential from kinematics only: tendon work plus load potential (forces only); batched."""
    masses = m.masses
    D = vnlkit.disk_poses(m, phi)
    V = vnlkit.tendon_lengths(m, phi) @ T
    V = V - np.einsum("i,...ia,a->...", masses[1:], D[..., 1:, :3, 3], np.asarray(loads.gravity))
    V = V - vnlkit.tip_pose(m, phi)[..., :3, 3] @ np.asarray(loads.tip_force)
    for p in loads.point_forces:
        V = V - (D[..., p.disk, :, :] @ np.r_[p.point, 1.0])[..., :3] @ np.asarray(p.force)
    return V


def fd_gradient(f, x, h=1e-6):
    g = np.zeros_like(x)
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        g[k] = (f(x + e) - f(x - e)) / (2 * h)
    return g


def test_zero_load_is_the_closed_form_exactly():
    m = vnlkit.load("paper-6")
    T = np.array(vnlkit.paper_cases("paper-6")[-1].tensions)
    a = vnlkit.solve(m, T)
    b = vnlkit.solve(m, T, loads=Loads())
    c = vnlkit.solve(m, T, loads=Loads(), method="loaded")
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    np.testing.assert_array_equal(a.joint_angles, c.joint_angles)
    assert c.method == "loaded" and int(c.iterations) == 0 and bool(c.converged)


@pytest.mark.parametrize("name", ["paper-1", "paper-4", "paper-6"])
def test_loaded_equilibrium_is_stationary_potential(name):
    m = vnlkit.load(name)
    T = np.array(vnlkit.paper_cases(name)[-1].tensions)
    loads = Loads(gravity=G, tip_force=(0.05, -0.08, -0.03),
                  point_forces=[PointForce(disk=3, force=(0.0, 0.04, 0.0), point=(0.002, 0.0, 0.001))])
    res = vnlkit.solve(m, T, loads=loads)
    assert bool(res.converged) and float(res.residual) < 1e-10
    grad = fd_gradient(lambda p: potential(m, T, p, loads), res.joint_angles)
    assert np.abs(grad).max() < 1e-8
    # and the loads moved it: not the load-free answer
    assert np.abs(res.joint_angles - vnlkit.solve(m, T).joint_angles).max() > 1e-3


@settings(max_examples=25)
@given(manipulators_and_tensions())
def test_analytic_jacobian_against_finite_differences(mt):
    m, T = mt
    phi = vnlkit.solve(m, T).joint_angles + np.random.default_rng(0).normal(0, 0.1, m.n_joints)
    loads = Loads(gravity=(1.0, -3.0, -9.81), tip_force=(0.3, 0.1, -0.2), tip_moment=(0.001, -0.002, 0.0005),
                  point_forces=[PointForce(disk=m.n_joints, force=(0.1, 0.2, 0.0), point=(0.001, 0.0, 0.0))])
    one = np.ones(())
    _, K = _loads._residual(m, T, phi, loads, one)
    h = 1e-7
    K_fd = np.zeros_like(K)
    for l in range(m.n_joints):
        e = np.zeros(m.n_joints)
        e[l] = h
        K_fd[:, l] = (_loads._residual(m, T, phi + e, loads, one, False)[0]
                      - _loads._residual(m, T, phi - e, loads, one, False)[0]) / (2 * h)
    np.testing.assert_allclose(K, K_fd, atol=1e-7 * (1 + np.abs(K).max()))


@settings(max_examples=25)
@given(manipulators_and_tensions())
def test_generalized_forces_are_virtual_work_of_the_loads(mt):
    """Q = -dU/dphi for forces, U from kinematics only; the tip moment through the tip Jacobian."""
    m, T = mt
    phi = vnlkit.solve(m, T).joint_angles
    loads = Loads(gravity=(0.5, 2.0, -9.81), tip_force=(0.1, -0.2, 0.3))
    Q, _, _, _ = _loads.generalized_forces(m, loads, phi, jacobian=False)
    U = lambda p: potential(m, np.zeros(m.n_tendons), p, loads)  # noqa: E731
    np.testing.assert_allclose(Q, -fd_gradient(U, phi), atol=1e-9)
    moment = np.array([0.01, -0.02, 0.005])
    Qm, _, _, _ = _loads.generalized_forces(m, Loads(tip_moment=moment), phi, jacobian=False)
    np.testing.assert_allclose(Qm, vnlkit.tip_jacobian(m, phi)[3:].T @ moment, atol=1e-15)


def test_deflection_is_proportional_to_a_small_load():
    m = vnlkit.load("paper-4")
    T = np.array(vnlkit.paper_cases("paper-4")[-1].tensions)
    phi0 = vnlkit.solve(m, T).joint_angles
    f = np.array([0.02, -0.01, 0.005])
    d1 = vnlkit.solve(m, T, loads=Loads(tip_force=1e-3 * f)).joint_angles - phi0
    d2 = vnlkit.solve(m, T, loads=Loads(tip_force=2e-3 * f)).joint_angles - phi0
    np.testing.assert_allclose(d2, 2 * d1, rtol=2e-3, atol=1e-12)
    # and equals the linear response K^-1 J^T f
    K = _loads.stiffness_matrix(m, T, phi0)
    J = vnlkit.tip_jacobian(m, phi0)
    np.testing.assert_allclose(d1, np.linalg.solve(K, J[:3].T @ (1e-3 * f)), rtol=2e-3)


def test_loaded_batch_equals_loop():
    m = vnlkit.load("paper-6")
    rng = np.random.default_rng(2)
    T = rng.uniform(0.5, 3.0, (5, 8))
    loads = Loads(gravity=(0, -9.81, 0), tip_force=(0.0, 0.0, -0.5))
    batch = vnlkit.solve(m, T, loads=loads)
    assert batch.converged.all()
    for i in range(5):
        one = vnlkit.solve(m, T[i], loads=loads)
        np.testing.assert_allclose(one.joint_angles, batch.joint_angles[i], atol=1e-11)
        np.testing.assert_allclose(one.contact_forces, batch.contact_forces[i], atol=1e-10)


def test_loaded_batch_flags_bad_rows():
    m = vnlkit.load("paper-1")
    T = np.array([[2.0, 1.0], [-1.0, 1.0], [1.0, np.inf]])
    res = vnlkit.solve(m, T, loads=Loads(gravity=G))
    assert res.status.tolist() == [0, Status.NEGATIVE_TENSION, Status.NONFINITE_TENSION]
    assert np.isfinite(res.joint_angles[0]).all() and np.isnan(res.joint_angles[1:]).all()


def _world_balance_with_loads(m, T, res, loads):
    """Net force and moment on every moving disk, assembled in world from kinematics, with the loads."""
    from test_statics import disk_balance

    F, M = disk_balance(m, T, res)
    masses = m.masses
    D = res.disk_poses
    for i in range(1, m.n_disks):
        f = masses[i] * np.asarray(loads.gravity)
        F[i - 1] += f
        M[i - 1] += np.cross(D[i][:3, 3], f)
    tip = res.tip_pose[:3, 3]
    F[-1] += loads.tip_force
    M[-1] += np.cross(tip, loads.tip_force) + np.asarray(loads.tip_moment)
    return F, M


@pytest.mark.parametrize("name", ["paper-2", "paper-5"])
def test_loaded_contacts_balance_every_disk(name):
    m = vnlkit.load(name)
    T = np.array(vnlkit.paper_cases(name)[-1].tensions)
    loads = Loads(gravity=(0.0, 9.81, -9.81), tip_force=(0.1, 0.0, -0.2), tip_moment=(0.0, 0.002, 0.001))
    res = vnlkit.solve(m, T, loads=loads)
    F, M = _world_balance_with_loads(m, T, res, loads)
    assert np.abs(F).max() < 1e-9 * T.sum()
    assert np.abs(M).max() < 1e-9 * T.sum() * m.straight_length


def test_compressive_tip_force_buckles_a_straight_manipulator():
    """Straight and pushed down along its axis, the state is an equilibrium; past a load it is unstable."""
    m = vnlkit.load("paper-1")
    T = np.array([1.0, 1.0])
    weak = vnlkit.solve(m, T, loads=Loads(tip_force=(0, 0, -0.001)))
    strong = vnlkit.solve(m, T, loads=Loads(tip_force=(0, 0, -50.0)))
    np.testing.assert_allclose(strong.joint_angles, 0.0, atol=1e-12)
    assert bool(weak.stable) and not bool(strong.stable)
    assert float(strong.min_eigenvalue) < 0 < float(weak.min_eigenvalue)


def test_out_of_contact_range_under_load_is_flagged():
    m = vnlkit.Manipulator(disk_lengths=[0.01, 0.01], disk_radii=[0.0025, 0.0025], joint_orientations=[0.0],
                           curve_radii=[0.006], tendon_angles=[np.pi / 2, -np.pi / 2], tendon_offsets=[0.002, 0.002],
                           tendon_end_disks=[1, 1])
    res = vnlkit.solve(m, [[0.1, 0.1]], loads=Loads(tip_moment=(-0.0008, 0.0, 0.0)))
    assert bool(res.converged[0])
    assert res.status[0] == Status.OUT_OF_CONTACT_RANGE and not res.in_contact_range[0, 0]


def test_masses_from_density_and_volume():
    m = vnlkit.load("paper-1")
    masses, source = m.masses, m.mass_note
    assert "default density" in source
    # middle disk (the paper's r = 6 mm, c = 5 mm, L = 12 mm): cylinder less two cylindrical caps, the cap
    # integral by quadrature
    from scipy.integrate import dblquad

    cap, _ = dblquad(lambda x, y: 0.006 - np.sqrt(0.006**2 - y**2), -0.005, 0.005,
                     lambda y: -np.sqrt(0.005**2 - y**2), lambda y: np.sqrt(0.005**2 - y**2),
                     epsabs=1e-18, epsrel=1e-12)
    vol = np.pi * 0.005**2 * 0.012 - 2 * cap
    assert masses[3] == pytest.approx(vnlkit.DEFAULT_DENSITY * vol, rel=1e-10)
    assert masses[0] == pytest.approx(vnlkit.DEFAULT_DENSITY * (vol + cap), rel=1e-10)


def test_gravity_pulls_a_horizontal_manipulator_down():
    m = vnlkit.load("paper-2")
    res = vnlkit.solve(m, [1.0, 1.0, 1.0, 1.0], loads=Loads(gravity=(9.81, 0.0, 0.0)))
    # gravity along +x: the tip sags toward +x, more at the base joints
    assert res.tip_pose[0, 3] > 0
    assert abs(res.joint_angles[1]) > abs(res.joint_angles[-2])


def test_loads_validation():
    with pytest.raises(vnlkit.ShapeError, match=r"Expected `gravity` to have shape \(3,\), got \(2,\)"):
        Loads(gravity=(0, 1))
    with pytest.raises(vnlkit.SolveError, match="finite"):
        Loads(tip_force=(0, np.nan, 0))
    with pytest.raises(vnlkit.ShapeError, match="point_forces"):
        vnlkit.solve("paper-1", [1, 1], loads=Loads(point_forces=[PointForce(disk=12, force=(1, 0, 0))]))
