"""The chunked numpy batch (vnlkit._batch_numpy) against the reference: the closed form by hand and
vnlkit.tip_pose (the kinematics' own chain), and the compiled kernel's status codes."""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import _batch_numpy, _kernels


def _rows(m, rows=700):
    T = np.random.default_rng(5).uniform(0.0, 3.0, (rows, m.n_tendons))
    T[0, 0] = np.nan
    T[1, -1] = -1.0
    T[2, 0] = 1e13
    T[3, 0] = 1e-13
    T[4] = 0.0  # slack
    T[5, 0] = np.inf
    T[6, 0], T[6, 1] = -2.0, np.nan  # non-finite first
    return T


@pytest.mark.parametrize("name", ["paper-6", "paper-4", "paper-1"])
def test_numpy_batch_matches_the_reference_and_the_kernel_flags(name):
    m = vnlkit.load(name)
    T = _rows(m)
    phi, pose, status, bad = _batch_numpy.closed_form_batch(m, T, chunk=256)  # chunk edges inside the batch
    ok = status == 0
    y = m.crossing_offsets
    h = m.crossing_heights
    with np.errstate(invalid="ignore", divide="ignore"):
        phi_ref = -2 * np.arctan2(T @ y, T @ h)
    np.testing.assert_allclose(phi[ok], phi_ref[ok], rtol=0, atol=1e-12)
    np.testing.assert_allclose(pose[ok], vnlkit.tip_pose(m, phi_ref[ok]), rtol=0, atol=1e-12)
    assert np.isnan(phi[~ok]).all() and np.isnan(pose[~ok]).all() and bad == int((~ok).sum())
    assert status[:7].tolist() == [1, 2, 7, 7, 3, 1, 1]
    if _kernels.AVAILABLE:
        np.testing.assert_array_equal(status, _kernels.closed_form_batch(m, T)[2])
    # the same rows in another chunking: the same numbers to round-off (BLAS sums a chunk in its own order)
    phi2, pose2, _, _ = _batch_numpy.closed_form_batch(m, T, chunk=97)
    np.testing.assert_allclose(phi2, phi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pose2, pose, rtol=0, atol=1e-15)


def test_closed_form_angles_numpy_path_uses_it():
    m = vnlkit.load("paper-6")
    T = _rows(m, 50)
    a = vnlkit.closed_form_angles(m, T.reshape(5, 10, -1), kernel="numpy")
    assert a.shape == (5, 10, m.n_joints)
    np.testing.assert_array_equal(a.reshape(50, -1), _batch_numpy.closed_form_batch(m, T, pose=False)[0])


def test_solve_chunks_gives_the_whole_batch():
    m = vnlkit.load("paper-6")
    T = _rows(m, 1000)
    whole = vnlkit.solve(m, T)
    parts = list(vnlkit.solve_chunks(m, T, chunk_rows=300))
    assert [s for s, _ in parts] == [0, 300, 600, 900]
    np.testing.assert_array_equal(np.concatenate([r.tip_pose for _, r in parts]), whole.tip_pose)
    np.testing.assert_array_equal(np.concatenate([r.status for _, r in parts]), whole.status)
    # an iterable of arrays (a generator making the rows), numbered across arrays
    gen = list(vnlkit.solve_chunks(m, (T[a:a + 250] for a in range(0, 1000, 250)), chunk_rows=200))
    assert [s for s, _ in gen] == [0, 200, 250, 450, 500, 700, 750, 950]
    np.testing.assert_array_equal(np.concatenate([r.joint_angles for _, r in gen]), whole.joint_angles)
    with pytest.raises(ValueError, match="chunk_rows"):
        next(vnlkit.solve_chunks(m, T, chunk_rows=0))
    with pytest.raises(vnlkit.ShapeError, match="rows, 8"):
        next(vnlkit.solve_chunks(m, T[:, :3]))
