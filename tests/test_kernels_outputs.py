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
    assert res._compiled("disk_poses") is not None  # two equal circles: the compiled pass serves
    ref = _numpy_reference(m, res)
    for name in GEOMETRY + CONTACTS + ("contact_normal_forces", "contact_tangential_forces",
                                      "required_contact_friction"):
        got = getattr(res, name)
        assert got.shape == ref[name].shape, name
        np.testing.assert_array_equal(np.isnan(got), np.isnan(ref[name]), err_msg=name)
        np.testing.assert_allclose(got, ref[name], rtol=0, atol=1e-12, err_msg=name)
        assert np.isnan(got[[3, 7]]).all(), name  # flagged rows: NaN everywhere
        assert np.isfinite(got[0]).all() or name == "hole_positions", name
    np.testing.assert_array_equal(res.in_contact_range, np.abs(res.joint_angles) <= m.contact_range)
    assert not res.in_contact_range[[3, 7]].any()
    # the holes of a joint a tendon does not cross are NaN, the rest finite
    crossing = np.broadcast_to(m.crossing[..., None, None], res.hole_positions.shape[1:])
    assert np.isfinite(res.hole_positions[0][crossing]).all() and np.isnan(res.hole_positions[0][~crossing]).all()
    # one pass: every output is stored by the first read
    fresh = vnlkit.solve(m, _rows(m))
    fresh.contact_moments
    assert {"disk_poses", "hole_positions", "tendon_lengths", "contact_forces", "in_contact_range"} <= set(fresh.__dict__)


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


def test_a_batch_too_large_for_every_output_keeps_only_the_large_one_read(monkeypatch):
    """Above the budget (here lowered to 8 rows' worth, chunks of 3 rows) reading the disk poses keeps them and
    the small outputs, not the hole positions; those are computed when read, the same numbers."""
    from vnlkit import _kernels_outputs as K

    m = vnlkit.load("paper-6")
    T = _rows(m, rows=10)
    whole = vnlkit.solve(m, T)
    ref = {name: getattr(whole, name) for name in GEOMETRY + CONTACTS}
    monkeypatch.setattr(K, "OUTPUT_BUDGET", 8 * 8 * (16 * 10 + 6 * 8 * 9 + 2 * 8 + 10 * 9))
    monkeypatch.setattr(K, "_CHUNK", 3)
    res = vnlkit.solve(m, T)
    res.disk_poses
    assert "hole_positions" not in res.__dict__["_kernel_outputs"]
    assert {"tendon_lengths", "contact_forces", "contact_moments"} <= set(res.__dict__)
    for name in GEOMETRY + CONTACTS:
        np.testing.assert_array_equal(getattr(res, name), ref[name], err_msg=name)
    assert "hole_positions" in res.__dict__["_kernel_outputs"]
    small = vnlkit.solve(m, T[:8])
    small.tendon_lengths
    assert {"disk_poses", "hole_positions"} <= set(small.__dict__)  # within the budget: everything at once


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
    assert rg._compiled("disk_poses") is None
    np.testing.assert_array_equal(rg.tendon_lengths, kin.tendon_lengths(g, rg.joint_angles))


# ------------------------------------------------------------------------------------ compiled clearance
def test_the_kernel_uses_the_references_tolerances():
    from vnlkit import _kernels_outputs as K

    assert K._TOL == F.TOL and K._GJK_ITERS == F._GJK_ITERS
    assert [tuple(r[1:1 + r[0]]) for r in K._SUBSETS] == F._SUBSETS


def _ellipses():
    m = vnlkit.load("paper-6")
    faces = ([(vnlkit.Circle(0.006), vnlkit.Circle(0.009))] * 3 + [(vnlkit.Ellipse(0.0065, 0.005),
                                                                    vnlkit.Circle(0.007))] * 6)
    return m.replace(faces=faces, disk_lengths=np.full(10, 0.014))


@pytest.mark.parametrize("name", ["paper-1", "paper-6", "ellipses"])
def test_compiled_clearance_equals_the_numpy_gjk_epa_within_their_tolerances(name):
    """Every pair the kernel computes equals the numpy GJK/EPA within TOL (TOL_DEPTH where they
    overlap: both are certified brackets of the same value); every pair it skips is, by the reference, at
    least the row's clearance less TOL and not colliding; the clearance and colliding disks are the same."""
    m = _ellipses() if name == "ellipses" else vnlkit.load(name)
    rng = np.random.default_rng(11)
    T = rng.uniform(0.2, 1.0, (4, m.n_tendons))
    T[:, 0] *= np.linspace(1, 12, 4)  # strong on one side: loops
    if name == "paper-1":  # disk 9 through the base; the 308 degree loop (tests/test_feasibility.py)
        T = np.array([[3.0, 1.0], [2.5, 1.0], [1.0, 1.0], [1.5, 1.0]])
    if name == "ellipses":  # angles across the contact range (solving would first build the faces' tables)
        phi = rng.uniform(-0.9, 0.9, (4, m.n_joints)) * m.contact_range
    else:
        res = vnlkit.solve(m, T)
        phi = np.where(res.valid[:, None], res.joint_angles, np.nan)
    phi[2] = np.nan  # a row with a non-finite angle
    got = F.compiled_pair_clearances(m, phi)
    ref = F.pair_clearances(m, phi)  # (NaN: pairs its capsule pruning proves neither nearest nor colliding)
    assert np.isnan(got[2]).all() and np.isnan(ref[2]).all()
    done = ~np.isnan(got)
    assert not (done & np.isnan(ref)).any()  # the kernel computes no pair the capsules rule out
    tol = np.where(ref <= 0, F.TOL_DEPTH, F.TOL)
    assert (np.abs(got - ref)[done] <= tol[done]).all()
    best = np.fmin.reduce(ref, axis=-1, initial=np.inf, keepdims=True)
    rows = np.isfinite(phi).all(axis=-1)
    skipped = ~done & rows[:, None] & ~np.isnan(ref)  # (the facing faces' start finishes most pairs it opens
    assert (ref[skipped] > 0).all()                     # at their first step: it may skip none the capsules keep)
    assert (ref >= best - F.TOL)[skipped].all()
    c_got, hit_got, disks_got = F.collision(m, phi)
    c_ref = np.where(rows, best[:, 0], np.nan)  # as collision(kernel="numpy") makes them from the reference
    disks_ref = np.zeros_like(disks_got)
    for (i, j), hit in zip(F.disk_pairs(m), (ref <= 0).T):
        disks_ref[hit, i] = disks_ref[hit, j] = True
    np.testing.assert_allclose(c_got, c_ref, rtol=0, atol=F.TOL_DEPTH)
    np.testing.assert_array_equal(hit_got, c_ref <= 0)
    np.testing.assert_array_equal(disks_got, disks_ref)
    if name == "paper-1":
        assert hit_got[0] and tuple(np.flatnonzero(disks_got[0])) == (0, 9)
        assert c_got[0] == pytest.approx(-0.010, abs=1e-8)  # the capsules' full overlap (test_feasibility)


def test_equilibrium_feasibility_outputs_use_the_compiled_clearance():
    m = vnlkit.load("paper-6")
    res = vnlkit.solve(m, _rows(m, rows=8))
    c_ref, hit_ref, _ = F.collision(m, np.where(res.valid[:, None], res.joint_angles, np.nan), kernel="numpy")
    np.testing.assert_allclose(res.clearance, c_ref, rtol=0, atol=F.TOL)
    assert np.isnan(res.clearance[[3, 7]]).all() and not res.feasible[[3, 7]].any()
    np.testing.assert_array_equal(res.collides, hit_ref)
    ok = res.valid & res.in_contact_range.all(-1) & ~hit_ref & ~(res.contact_normal_forces < 0).any(-1)
    np.testing.assert_array_equal(res.feasible, ok)


def test_each_kernel_keeps_one_signature():
    """Read-only, strided or differently typed inputs are converted: no second compilation (numba's first
    compile of a kernel costs seconds; the suite pays it once)."""
    from vnlkit import _kernels_outputs as K

    m = vnlkit.load("paper-6")
    T = np.broadcast_to(np.array([1.0, 2.0, 1.0, 0.5, 1.0, 2.0, 0.3, 1.0]), (3, 8))  # read-only
    vnlkit.solve(m, T).feasible  # the trust pass first: it calls _clearance_rows from compiled code
    res = vnlkit.solve(m, T[:, ::1])
    res.disk_poses
    res.clearance
    K.outputs_batch(m, res.joint_angles[:, ::2].repeat(2, axis=1)[:, :9], T, res.status.astype(np.int64))
    K.clearance_batch(*F._disk_table(m), np.asfortranarray(res.disk_poses))
    for name in ("_outputs_rows", "_clearance_rows", "_trust_rows"):
        assert len(K._compiled(name).signatures) == 1, name


def test_facing_faces_start_certifies_the_tied_nearest_pairs_in_one_step_each():
    """paper-6's last case: the nearest pairs, (6, 8) and (7, 9), are tied (to 1e-15 m) and nearest at the
    rulings of their facing circular faces, which GJK on the rims approaches only linearly (24 steps before).
    Started from the faces' nearest points, each of the eight (i, i+2) pairs finishes at its first step (its
    duality gap below TOL) and no other pair is opened; the values are the numpy reference's (within TOL)."""
    m = vnlkit.load("paper-6")
    res = vnlkit.solve(m, vnlkit.paper_cases("paper-6")[-1].tensions)
    vals, steps = F.compiled_pair_clearances(m, res.joint_angles, res.disk_poses, return_steps=True)
    ref = F.pair_clearances(m, res.joint_angles, prune=False)
    near = np.array([j == i + 2 for i, j in F.disk_pairs(m)])
    assert int(steps) == 8 and (~np.isnan(vals) == near).all()
    np.testing.assert_allclose(vals[near], ref[near], rtol=0, atol=F.TOL)
    assert float(res.clearance) == pytest.approx(float(ref.min()), abs=F.TOL)


def test_compiled_support_is_the_references_where_the_face_ruling_is_the_answer():
    """A direction normal to a face's rolling axis (``a = 0`` exactly: a disk at the identity pose, a face of
    orientation 0, no along component): every point of a ruling of the face is a support point; the kernel's
    (started at the middle of the arc) has the numpy bisection's support value, also where the answer is the
    end of the arc (a direction steeper than the face)."""
    from vnlkit import _kernels_outputs as K

    m = vnlkit.load("paper-6")
    D, _ = F._disk_table(m)
    Dk = F._Disks(m)
    sup = getattr(K._support, "py_func", K._support)
    R, o = np.eye(3), np.zeros(3)
    cases = [(i, side) for i in range(m.n_disks) for side in (0, 1) if Dk.kind[i, side] == 1 and Dk.theta[i, side] == 0]
    assert len(cases) >= 4
    for i, side in cases:
        for b in (-0.95, -0.32, 0.0, 0.5, 0.99):  # across component; the rest axial, toward the face
            d = np.array([0.0, b, (1.0 if side == 1 else -1.0) * np.sqrt(1 - b * b)])
            got = np.array(sup(D, i, R, o, *d, np.zeros(3)))
            ref = F._support(Dk, np.array([i]), R[None], o[None], d[None])[0]
            assert float(d @ got) == pytest.approx(float(d @ ref), abs=1e-15), (i, side, b)


def test_a_single_rows_outputs_and_trust_checks_come_from_one_call_and_equal_the_batch_paths():
    """One row (no batch axis): the first read of any output fills the outputs and the clearance, collides,
    feasible of ``_every_one`` at once; they equal the batch paths' row (``outputs_batch`` and ``trust_rows``,
    themselves checked against numpy above) to the bit (a bad single row raises: only good rows).  Where a pair overlaps
    (paper-1 at (3, 1) N, disks 0 and 9: test_feasibility) the trust checks come from the numpy EPA, as a
    batch's do."""
    from vnlkit import _kernels_outputs as K

    for name, rows in (("paper-6", _rows(vnlkit.load("paper-6"), rows=8)), ("paper-1", [[3.0, 1.0], [2.5, 1.0]])):
        m = vnlkit.load(name)
        batch = vnlkit.solve(m, rows)
        for b, row in enumerate(np.asarray(rows, float)):
            if batch.status[b]:
                continue
            one = vnlkit.solve(m, row)
            one.tendon_lengths  # any output: all of them, and the trust checks where no pair overlaps
            stored = "_collision_" in one.__dict__  # (clearance, collides, colliding disks; feasible reads them)
            assert stored == (name == "paper-6" or b == 1), (name, b)
            for key in K.NAMES + ("clearance", "collides", "feasible"):
                np.testing.assert_array_equal(getattr(one, key), getattr(batch, key)[b], err_msg=f"{name} {b} {key}")
            assert F.colliding_disks(one) == F.colliding_disks(batch, (b,))
            assert np.shape(one.clearance) == () and isinstance(one.feasible, np.bool_)
    assert F.colliding_disks(vnlkit.solve("paper-1", [3.0, 1.0])) == (0, 9)
    # read-only or strided single rows: converted, the one signature kept
    T = np.broadcast_to(np.array([1.0, 2.0, 1.0, 0.5, 1.0, 2.0, 0.3, 1.0, 9.0]), (2, 9))[0, :8]
    vnlkit.solve("paper-6", T).feasible
    vnlkit.solve("paper-6", np.array([1.0, 2.0, 1.0, 0.5, 1.0, 2.0, 0.3, 1.0] * 2)[::2]).disk_poses
    assert len(K._compiled("_every_one").signatures) == 1
