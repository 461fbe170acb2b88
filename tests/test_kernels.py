"""The compiled batch kernel against the numpy path (same numbers to 1e-12, same status codes)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

import vnlkit
from vnlkit import _kernels

from conftest import manipulators_and_tensions

pytestmark = pytest.mark.skipif(not _kernels.AVAILABLE, reason="numba not installed")


@given(manipulators_and_tensions(batch=40))
def test_kernel_matches_numpy(mt):
    m, T = mt
    T = T.copy()
    T[3, 0] = np.nan
    T[5, -1] = -0.5
    T[7, :] = 0.0
    T[9, 0] = np.inf
    a = vnlkit.solve(m, T, kernel="numba")
    b = vnlkit.solve(m, T, kernel="numpy")
    np.testing.assert_array_equal(a.status, b.status)
    ok = b.valid
    np.testing.assert_allclose(a.joint_angles[ok], b.joint_angles[ok], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.tip_pose[ok], b.tip_pose[ok], rtol=0, atol=1e-12)
    assert np.isnan(a.joint_angles[~ok]).all() and np.isnan(a.tip_pose[~ok]).all()
    assert dict(a.errors()) == dict(b.errors())


@pytest.mark.parametrize("name", vnlkit.builtin_names())
def test_kernel_matches_numpy_paper(name):
    T = np.array([c.tensions for c in vnlkit.paper_cases(name)])
    a = vnlkit.solve(name, T, kernel="numba")
    b = vnlkit.solve(name, T, kernel="numpy")
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.tip_pose, b.tip_pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.contact_forces, b.contact_forces, rtol=0, atol=1e-12)


def test_kernel_batch_shapes_and_blocks():
    m = vnlkit.load("paper-6")
    rng = np.random.default_rng(3)
    T = rng.uniform(0.1, 4.0, (3, 700, 8))  # several blocks of 256 rows, a ragged last block
    a = vnlkit.solve(m, T)
    assert a.joint_angles.shape == (3, 700, 9) and a.tip_pose.shape == (3, 700, 4, 4)
    b = vnlkit.solve(m, T, kernel="numpy")
    np.testing.assert_allclose(a.tip_pose, b.tip_pose, atol=1e-12)
    one = vnlkit.solve(m, T[1, 555])
    np.testing.assert_allclose(one.tip_pose, a.tip_pose[1, 555], atol=1e-15)


def test_single_bad_row_raises_with_the_kernel():
    with pytest.raises(vnlkit.TensionError, match=r"tensions\[1\] is -1 N"):
        vnlkit.solve("paper-1", [1.0, -1.0], kernel="numba")
    with pytest.raises(vnlkit.ShapeError):
        vnlkit.solve("paper-1", [1.0, 1.0, 1.0], kernel="numba")
    with pytest.raises(ValueError, match="kernel"):
        vnlkit.solve("paper-1", [1.0, 1.0], kernel="cuda")


@pytest.mark.parametrize("seed", range(5))
def test_loaded_kernel_matches_numpy(seed):
    from vnlkit import _loads

    from conftest import random_manipulator

    rng = np.random.default_rng(seed)
    m = random_manipulator(rng)
    loads = vnlkit.Loads(gravity=(1.0, -2.0, -9.81), tip_force=(0.02, 0.01, -0.01), tip_moment=(0.001, 0.0, -0.002),
                         point_forces=[vnlkit.PointForce(disk=m.n_joints, force=(0.1, 0, 0.2), point=(0.001, 0, 0))])
    phi = rng.normal(0, 0.3, (6, m.n_joints))
    T = rng.uniform(0.5, 3, (6, m.n_tendons))
    scale = rng.uniform(0, 1, 6)
    G1, K1 = _loads._residual(m, T, phi, loads, scale)
    G2, K2 = _loads._residual(m, T, phi, loads, scale, kernel="numpy")
    np.testing.assert_allclose(G1, G2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(K1, K2, rtol=0, atol=1e-15)


def test_the_kernels_atan_is_within_one_ulp():
    import numba

    f = numba.njit(getattr(_kernels._atan, "py_func", _kernels._atan))
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0, 2, 20000), rng.uniform(-1e4, 1e4, 2000), 10.0 ** rng.uniform(-300, 300, 2000),
                        [0.0, -0.0, 0.66, -0.66, 2.41421356237309504880, 1e308, -1e308, 1e-320]])
    got = np.array([f(v) for v in x])
    ref = np.arctan(x)
    assert np.all(np.abs(got - ref) <= np.spacing(np.abs(ref)) + 1e-300)


def test_threads_give_the_same_numbers(monkeypatch):
    """A batch split over threads (the kernel releases the GIL) equals the one-thread batch bit for bit."""
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(2).uniform(0.0, 3.0, (60_000, 8))
    T[5, 2] = -1.0
    T[40_000, 0] = np.nan
    try:
        vnlkit.set_num_threads(1)
        a = vnlkit.solve(m, T)
        vnlkit.set_num_threads(3)
        b = vnlkit.solve(m, T)
    finally:
        vnlkit.set_num_threads(None)
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    np.testing.assert_array_equal(a.tip_pose, b.tip_pose)
    np.testing.assert_array_equal(a.status, b.status)
    assert b.status[5] == vnlkit.Status.NEGATIVE_TENSION and b.status[40_000] == vnlkit.Status.NONFINITE_TENSION
    monkeypatch.setenv("VNLKIT_NUM_THREADS", "2")
    assert vnlkit.num_threads() == 2
    monkeypatch.setenv("VNLKIT_NUM_THREADS", "zero")
    with pytest.raises(ValueError, match="VNLKIT_NUM_THREADS"):
        vnlkit.num_threads()
    with pytest.raises(ValueError, match="whole number"):
        vnlkit.set_num_threads(0)
