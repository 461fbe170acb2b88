"""The compiled outputs (vnlkit._kernels_outputs) against their numpy references.

The references are the numpy paths kept beside the kernels: ``vnlkit._kinematics`` (disk poses, hole
positions, tendon lengths), ``vnlkit._statics.contact_loads`` and ``vnlkit._feasibility.contact_feasibility``
(contacts), ``vnlkit._feasibility.pair_clearances`` (GJK/EPA distances, within its tolerances).
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import _feasibility as F
from vnlkit import _kinematics as kin
from vnlkit import _statics

pytest.importorskip("numba")

GEOMETRY = ("disk_poses", "hole_positions", "tendon_lengths")
CONTACTS = ("contact_forces", "contact_moments")


def _rows(m, rows=40, seed=5):
    T = np.random.default_rng(seed).uniform(0.2, 3.0, (rows, m.n_tendons))
    T[3] = -1.0  # a flagged row (negative tension)
    if rows > 7:
        T[7, :] = 0.0  # a flagged row (every joint slack)
    return T


def _numpy_reference(m, res):
    """Every output as the numpy paths give it, flagged rows NaN (docs/conventions.md)."""
    phi, T = res.joint_angles, res.tensions
    f, M = _statics.contact_loads(m, T, phi)
    ref = {"disk_poses": kin.disk_poses(m, phi), "hole_positions": kin.hole_positions(m, phi),
           "tendon_lengths": kin.tendon_lengths(m, phi), "contact_forces": f, "contact_moments": M}
    bad = ~res.valid
    for a in ref.values():
        a[bad] = np.nan
    n, t, mu = F.contact_feasibility(m, f, phi)
    ref.update(contact_normal_forces=n, contact_tangential_forces=t, required_contact_friction=mu)
    return ref


def test_compiled_outputs_equal_the_numpy_paths_and_flagged_rows_are_nan():
    m = vnlkit.load("paper-6")
    res = vnlkit.solve(m, _rows(m))
    assert res._compiled_outputs is not None  # two equal circles: the compiled pass serves
    ref = _numpy_reference(m, res)
    for name in GEOMETRY + CONTACTS + ("contact_normal_forces", "contact_tangential_forces",
                                      "required_contact_friction"):
        got = getattr(res, name)
        assert got.shape == ref[name].shape, name
        np.testing.assert_array_equal(np.isnan(got), np.isnan(ref[name]), err_msg=name)
        np.testing.assert_allclose(got, ref[name], rtol=0, atol=1e-12, err_msg=name)
        assert np.isnan(got[[3, 7]]).all(), name  # flagged rows: NaN everywhere
        assert np.isfinite(got[0]).all() or name == "hole_positions", name
    # the holes of a joint a tendon does not cross are NaN, the rest finite
    crossing = np.broadcast_to(m.crossing[..., None, None], res.hole_positions.shape[1:])
    assert np.isfinite(res.hole_positions[0][crossing]).all() and np.isnan(res.hole_positions[0][~crossing]).all()
    # one pass: every output is stored by the first read
    fresh = vnlkit.solve(m, _rows(m))
    fresh.contact_moments
    assert {"disk_poses", "hole_positions", "tendon_lengths", "contact_forces"} <= set(fresh.__dict__)


def test_batch_rows_equal_single_calls_and_the_batch_shape_is_kept():
    m = vnlkit.load("paper-6")
    T = _rows(m, rows=6)[[0, 1, 2, 4, 5]].reshape(5, 1, -1)
    res = vnlkit.solve(m, T)
    assert res.disk_poses.shape == (5, 1, 10, 4, 4) and res.hole_positions.shape == (5, 1, 8, 9, 2, 3)
    for b in range(5):
        one = vnlkit.solve(m, T[b, 0])
        assert one.disk_poses.shape == (10, 4, 4)
        for name in GEOMETRY + CONTACTS + ("contact_normal_forces",):
            np.testing.assert_array_equal(getattr(one, name), getattr(res, name)[b, 0], err_msg=name)


def test_contacts_given_by_the_solver_and_general_faces_use_the_numpy_paths():
    m = vnlkit.load("paper-6")
    T = _rows(m, rows=4)[:3]
    loads = vnlkit.Loads(gravity=(0, 0, -9.81))
    res = vnlkit.solve(m, T, loads=loads)
    # the loaded solver's contacts, not the load-free ones the kernel would give; the geometry compiled
    f, M = res._contact()
    np.testing.assert_allclose(res.contact_forces, f, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.contact_moments, M, rtol=0, atol=1e-15)
    assert np.abs(res.contact_forces - _statics.contact_loads(m, res.tensions, res.joint_angles)[0]).max() > 1e-6
    n, _, mu = F.contact_feasibility(m, f, res.joint_angles)
    np.testing.assert_allclose(res.contact_normal_forces, n, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.disk_poses, kin.disk_poses(m, res.joint_angles), rtol=0, atol=1e-12)
    g = m.replace(faces=[(vnlkit.Circle(0.006), vnlkit.Circle(0.008))] * m.n_joints)
    rg = vnlkit.solve(g, T)
    assert rg._compiled_outputs is None
    np.testing.assert_array_equal(rg.tendon_lengths, kin.tendon_lengths(g, rg.joint_angles))
