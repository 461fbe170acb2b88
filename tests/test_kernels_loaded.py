"""The compiled loaded solve (vnlkit._kernels_loaded) against the numpy reference (vnlkit._loaded).

The kernel runs the reference's algorithm row by row, so the angles agree to round-off (asserted to 1e-12
rad, measured <= 4e-16), and so do the solver's counts (iterations equal) and the statuses.  Rows whose
branch ends in a snap-through are finished by the reference's descent, from the state the kernel hands back.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import Loads, PointForce, Status, _kernels, _kernels_loaded, _loads

from test_loads_robust import FOLD, _case

pytestmark = pytest.mark.skipif(not _kernels.AVAILABLE, reason="numba not installed")


def random_case(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 9))
    nt = int(rng.integers(2, 6))
    m = vnlkit.Manipulator(
        disk_lengths=rng.uniform(0.006, 0.015, n + 1), disk_radii=np.full(n + 1, 0.005),
        joint_orientations=rng.uniform(-np.pi, np.pi, n), curve_radii=rng.uniform(0.004, 0.01, n),
        tendon_angles=rng.uniform(-np.pi, np.pi, nt), tendon_offsets=rng.uniform(0.001, 0.004, nt),
        tendon_end_disks=np.r_[n, rng.integers(1, n + 1, nt - 1)], disk_masses=np.full(n + 1, 0.002))
    loads = Loads(gravity=rng.normal(0, 9.81, 3), tip_force=rng.normal(0, 0.05, 3),
                  tip_moment=rng.normal(0, 1e-3, 3),  # world-fixed: K is not symmetric
                  point_forces=[PointForce(disk=int(rng.integers(1, n + 1)), force=rng.normal(0, 0.05, 3),
                                           point=(0.0, 0.002, 0.0))])
    T = rng.uniform(0.2, 3.0, (16, nt))
    return m, T, loads


@pytest.mark.parametrize("seed", range(4))
def test_compiled_equals_the_numpy_reference(seed):
    m, T, loads = random_case(seed)
    a = vnlkit.solve(m, T, loads=loads)
    b = vnlkit.solve(m, T, loads=loads, kernel="numpy")
    assert a.status.tolist() == b.status.tolist()
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(a.tip_pose, b.tip_pose, rtol=0, atol=1e-12, equal_nan=True)
    assert a.iterations.tolist() == b.iterations.tolist()
    np.testing.assert_allclose(a.residual, b.residual, rtol=0, atol=1e-13, equal_nan=True)
    np.testing.assert_allclose(a.contact_forces, b.contact_forces, rtol=0, atol=1e-12, equal_nan=True)


def test_single_calls_match_the_batch_and_the_reference_types():
    m, T, loads = random_case(7)
    batch = vnlkit.solve(m, T, loads=loads)
    for i in range(3):
        one = vnlkit.solve(m, T[i], loads=loads)
        ref = vnlkit.solve(m, T[i], loads=loads, kernel="numpy")
        np.testing.assert_array_equal(one.joint_angles, batch.joint_angles[i])
        np.testing.assert_array_equal(one.tip_pose, batch.tip_pose[i])
        for name in ("converged", "iterations", "residual", "status"):
            x, y = getattr(one, name), getattr(ref, name)
            assert type(x) is type(y) and np.shape(x) == np.shape(y) == (), name
        assert one.reason == ref.reason == "" and one.method == ref.method == "loaded"


def test_bad_rows_and_snap_throughs_take_the_general_path():
    m, T, loads = random_case(3)
    T = T.copy()
    T[2] = -1.0  # flagged NEGATIVE_TENSION, the other rows solved
    a = vnlkit.solve(m, T, loads=loads)
    b = vnlkit.solve(m, T, loads=loads, kernel="numpy")
    assert a.status[2] == Status.NEGATIVE_TENSION and a.status.tolist() == b.status.tolist()
    assert (a.status == 0).sum() >= 12
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-12, equal_nan=True)
    # a fold of the stable branch: the kernel hands the row back, the reference's descent snaps it through
    mf, Tf, lf = _case(FOLD)
    phi0 = vnlkit.closed_form_angles(mf, Tf[None])
    out = _kernels_loaded.continuation(mf, Tf[None], phi0, _loads._point_loads_cached(mf, lf), tol=1e-12,
                                       max_iter=30, ramp_steps=1, max_jump=0.35, min_step=1 / 1024)
    assert out[5].tolist() == [1]  # state 1: the branch ended in the kernel
    x = vnlkit.solve(mf, np.stack([Tf, Tf]), loads=lf)
    y = vnlkit.solve(mf, np.stack([Tf, Tf]), loads=lf, kernel="numpy")
    np.testing.assert_allclose(x.joint_angles, y.joint_angles, rtol=0, atol=1e-12)
    assert x.iterations.tolist() == y.iterations.tolist() and x.status.tolist() == [0, 0]


def test_compiled_residual_and_jacobian_equal_the_numpy_model():
    # _gk groups K's coupling terms into dot products (its docstring); the reference is _loads' numpy residual
    m, T, loads = random_case(5)
    phi = vnlkit.solve(m, T, loads=loads).joint_angles
    scale = np.full(len(T), 0.7)
    G, K = _loads._residual(m, T, phi, loads, scale)  # compiled (equal circles, numba)
    Gn, Kn = _loads._residual(m, T, phi, loads, scale, kernel="numpy")
    for b in range(len(T)):
        size = np.abs(Kn[b]).max()
        np.testing.assert_allclose(G[b], Gn[b], rtol=0, atol=1e-13 * max(size, 1.0))
        np.testing.assert_allclose(K[b], Kn[b], rtol=0, atol=1e-12 * size)
