"""Mutation survivors of ``vnlkit._loads`` (scripts/mutation): the numpy load model, checked directly.

The solvers mostly reach the compiled residual (``_kernels_loaded``), so the numpy model is checked here on
its own, against computations that share no code with it:

* ``G`` against finite differences of a potential built from kinematics alone (tendon lengths times
  tensions, minus the work of gravity, tip force and point forces: ``test_loads.potential``), and ``K``
  against finite differences of ``G`` (docs/model.md, "Loads");
* a world moment ``M`` at the straight pose does the virtual work ``M . u_k`` on joint k, ``u_k`` its
  rolling axis ``(cos theta_k, sin theta_k, 0)``;
* the tendon capacity of two equal circles is the amplitude ``|sum_j T_j (h_jk + i y_jk)|`` of
  ``sum_j T_j r sin(psi_jk + phi/2)`` (docs/model.md); for other faces a dense sampling by hand;
* a tip force ``F`` changes every joint's contact force by ``-R_k^T F`` (the balance of everything above
  joint k, in disk k's paper frame ``R_k = world_R_disk(k) Rz(theta_k)``);
* messages are the module's own wording, the TOML table is the file format of docs/file-format.md.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

import vnlkit
from vnlkit import Circle, Ellipse, Loads, PointForce
from vnlkit._loads import (_point_loads, _residual, generalized_forces, is_zero, loaded_contacts, stability,
                           stiffness_matrix, tendon_capacity)
from vnlkit._statics import contact_loads

from test_loads import fd_gradient, potential

LOADS = Loads(gravity=(0.4, -0.3, -9.81), tip_force=(0.02, -0.01, 0.03),
              point_forces=(PointForce(3, (0.01, 0.0, 0.02), (0.001, 0.002, 0.003)),
                            PointForce(7, (0.0, -0.02, 0.01), (0.0, -0.003, 0.001)),
                            PointForce(0, (1.0, 1.0, 1.0))))  # on the base: no effect


def _state(seed=0):
    m = vnlkit.load("paper-6")
    rng = np.random.default_rng(seed)
    return m, rng.uniform(0.5, 2.0, 8), rng.uniform(-0.3, 0.3, 9)


def test_numpy_residual_is_the_gradient_of_the_potential_and_K_its_derivative():
    m, T, phi = _state()
    one = np.array(1.0)
    G, K = _residual(m, T, phi, LOADS, one, kernel="numpy")
    np.testing.assert_allclose(G, fd_gradient(lambda x: potential(m, T, x, LOADS), phi), rtol=0, atol=1e-9)
    dG = np.stack([fd_gradient(lambda x: _residual(m, T, x, LOADS, one, jacobian=False, kernel="numpy")[0][k], phi)
                   for k in range(9)])
    np.testing.assert_allclose(K, dG, rtol=0, atol=1e-8)
    # the scale multiplies the loads only: G(s) = g - s Q, linear in s
    G0, _ = _residual(m, T, phi, Loads(), one, kernel="numpy")
    Gh, Kh = _residual(m, T, phi, LOADS, np.array(0.25), kernel="numpy")
    np.testing.assert_allclose(Gh, G0 + 0.25 * (G - G0), rtol=0, atol=1e-15)
    K0 = _residual(m, T, phi, Loads(), one, kernel="numpy")[1]
    np.testing.assert_allclose(Kh, K0 + 0.25 * (K - K0), rtol=0, atol=1e-14)
    # batched over rows with a scale per row, and the compiled model: the same numbers
    P = np.stack([phi, 0.5 * phi, -phi])
    s = np.array([1.0, 0.5, 0.0])
    Gb, Kb = _residual(m, np.tile(T, (3, 1)), P, LOADS, s, kernel="numpy")
    for r in range(3):
        g, k = _residual(m, T, P[r], LOADS, np.array(s[r]), kernel="numpy")
        np.testing.assert_allclose(Gb[r], g, rtol=0, atol=1e-15)
        np.testing.assert_allclose(Kb[r], k, rtol=0, atol=1e-14)
    Gc, Kc = _residual(m, np.tile(T, (3, 1)), P, LOADS, s)
    np.testing.assert_allclose(Gc, Gb, rtol=0, atol=1e-13)
    np.testing.assert_allclose(Kc, Kb, rtol=0, atol=1e-12)


def test_a_world_moment_does_its_virtual_work_about_each_rolling_axis():
    m = vnlkit.load("paper-6")
    M = np.array([0.003, -0.002, 0.001])
    Q, D, F, W = generalized_forces(m, Loads(tip_moment=tuple(M)), np.zeros(9))
    th = m.joint_orientations
    np.testing.assert_allclose(Q, np.cos(th) * M[0] + np.sin(th) * M[1], rtol=0, atol=1e-16)
    np.testing.assert_allclose(F, 0.0, atol=0)
    np.testing.assert_allclose(W, np.tile(M, (9, 1)), rtol=0, atol=1e-16)
    # its Jacobian against finite differences at a bent pose (the moment is not conservative: no potential)
    phi = np.random.default_rng(3).uniform(-0.4, 0.4, 9)
    loads = Loads(tip_moment=tuple(M), tip_force=(0.0, 0.01, -0.02))
    _, D, _, _ = generalized_forces(m, loads, phi)
    dQ = np.stack([fd_gradient(lambda x: generalized_forces(m, loads, x, jacobian=False)[0][k], phi) for k in range(9)])
    np.testing.assert_allclose(D, dQ, rtol=0, atol=1e-10)
    Qn, Dn, _, _ = generalized_forces(m, loads, phi, jacobian=False)
    assert Dn is None


def test_general_faces_tendon_terms_are_length_rates():
    m = vnlkit.load("paper-1").replace(faces=[(Ellipse(0.0065, 0.005), Circle(0.007))] * 9)
    T = np.array([1.3, 0.6])
    phi = np.random.default_rng(4).uniform(-0.3, 0.3, 9)
    G, K = _residual(m, T, phi, Loads(), np.array(1.0), kernel="numpy")
    V = lambda x: vnlkit.tendon_lengths(m, x) @ T  # noqa: E731  (kinematics only)
    np.testing.assert_allclose(G, fd_gradient(V, phi), rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.diag(K), fd_gradient(lambda x: np.sum(  # K is diagonal without loads
        _residual(m, T, x, Loads(), np.array(1.0), jacobian=False, kernel="numpy")[0]), phi), rtol=0, atol=1e-8)
    np.testing.assert_allclose(K, np.diag(np.diag(K)), atol=0)
    np.testing.assert_allclose(stiffness_matrix(m, T, phi), K, rtol=0, atol=1e-15)


def test_stiffness_and_stability():
    m, T, phi = _state(5)
    K = stiffness_matrix(m, T, phi)  # tensions alone: diagonal, sum_j T_j r/2 cos(psi + phi/2) > 0
    psi = m.span_angles
    r = m.curve_radii
    diag = np.einsum("j,jk->k", T, np.where(m.crossing, r / 2 * np.cos(psi + phi / 2), 0.0))
    np.testing.assert_allclose(K, np.diag(diag), rtol=0, atol=1e-16)
    KL = stiffness_matrix(m, T, phi, LOADS)
    np.testing.assert_allclose(KL, _residual(m, T, phi, LOADS, np.array(1.0), kernel="numpy")[1], rtol=0, atol=1e-13)
    P = np.stack([phi, np.full(9, np.nan)])
    st, ev = stability(m, np.tile(T, (2, 1)), P, LOADS)
    sym = 0.5 * (KL + KL.T)
    np.testing.assert_allclose(ev[0], np.linalg.eigvalsh(sym)[0], rtol=1e-12)
    assert bool(st[0]) == (ev[0] > 0) and not st[1] and np.isnan(ev[1])
    # a large tip force on a lightly pulled manipulator: not stable where it buckles (smallest eigenvalue < 0)
    weak = Loads(tip_force=(0.0, 0.0, -50.0))
    st2, ev2 = stability(m, np.full(8, 0.01), np.zeros(9), weak)
    assert not st2 and ev2 < 0


def test_tendon_capacity_is_the_amplitude_of_the_tendon_moment():
    m, T, _ = _state(6)
    y = m.lateral_offsets
    h = np.sqrt(m.curve_radii**2 - y**2)
    amp = np.abs(T @ np.where(m.crossing, h + 1j * y, 0.0))
    # 1441 samples of |phi| <= 2 pi: the argument psi + phi/2 steps by pi/720, so the nearest sample is within
    # pi/1440 of the peak and the sampled amplitude within 1 - cos(pi/1440) = 2.38e-6 of it
    np.testing.assert_allclose(tendon_capacity(m, T), amp, rtol=2.5e-6)
    assert (tendon_capacity(m, T) <= amp * (1 + 1e-15)).all()  # samples never exceed the peak
    Tb = np.stack([T, 2 * T])
    np.testing.assert_allclose(tendon_capacity(m, Tb), np.stack([amp, 2 * amp]), rtol=2.5e-6)
    # other faces: the largest |sum_j T_j dg_j/dphi| over |phi| <= 2 pi, sampled densely by hand
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        g = m.replace(faces=[(Ellipse(0.0065, 0.005), Circle(0.007))] * 9)
    xs = np.linspace(-2 * np.pi, 2 * np.pi, 2881)  # twice the function's sampling
    by_hand = np.empty(9)
    for k, js in enumerate(g.joint_shapes):
        sel = np.flatnonzero(g.crossing[:, k])
        by_hand[k] = np.nanmax(np.abs(js.spans(g.lateral_offsets[sel, k], xs[None, :])[1][0] @ T[sel]))
    np.testing.assert_allclose(tendon_capacity(g, T), by_hand, rtol=1e-4)


def test_a_tip_force_shifts_every_contact_force_by_its_frame_transform():
    m, T, phi = _state(7)
    F = np.array([0.02, -0.01, 0.03])
    f0, m0 = contact_loads(m, T, phi)
    f1, m1 = loaded_contacts(m, T, phi, Loads(tip_force=tuple(F)))
    th = m.joint_orientations
    Rw = vnlkit.disk_poses(m, phi)[1:, :3, :3]
    Rz = np.zeros((9, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = np.cos(th), -np.sin(th), np.sin(th), np.cos(th), 1
    R = Rw @ Rz
    np.testing.assert_allclose(f1 - f0, -np.einsum("kba,b->ka", R, F), rtol=0, atol=1e-15)
    assert (m1[:, 0] == 0).all()
    # the moment change: minus the tip force's moment about each contact centre, in the paper frame
    _, _, _, _, _, c, _ = vnlkit._kinematics._contact_frames(m, phi)
    tip = vnlkit.tip_pose(m, phi)[:3, 3]
    dM = -np.einsum("kba,kb->ka", R, np.cross(tip - c, F))
    dM[:, 0] = 0.0
    np.testing.assert_allclose(m1 - m0, dM, rtol=0, atol=1e-15)
    # a row of NaN angles gives NaN loads; the others are untouched
    f2, m2 = loaded_contacts(m, np.tile(T, (2, 1)), np.stack([phi, np.full(9, np.nan)]), Loads(tip_force=tuple(F)))
    np.testing.assert_allclose(f2[0], f1, rtol=1e-15, atol=1e-16)
    assert np.isnan(f2[1]).all() and np.isnan(m2[1]).all()


def test_point_loads_as_arrays():
    m = vnlkit.load("paper-6")
    bodies, points, forces, moments = _point_loads(m, LOADS)
    masses = m.masses
    assert bodies.tolist() == list(range(1, 10)) + [9, 3, 7]
    np.testing.assert_allclose(forces[:9], masses[1:, None] * np.array(LOADS.gravity), rtol=0, atol=0)
    np.testing.assert_allclose(points[9], [0.0, 0.0, m.disk_lengths[9] / 2])
    np.testing.assert_allclose(points[10:], [[0.001, 0.002, 0.003], [0.0, -0.003, 0.001]])
    np.testing.assert_allclose(forces[9:], [[0.02, -0.01, 0.03], [0.01, 0.0, 0.02], [0.0, -0.02, 0.01]])
    assert moments.shape == (10, 3) and not moments.any()
    b, p, f, mo = _point_loads(m, Loads())
    assert b.shape == (0,) and p.shape == (0, 3) and f.shape == (0, 3)
    _, _, _, mo = _point_loads(m, Loads(tip_moment=(1.0, 2.0, 3.0)))
    assert mo[9].tolist() == [1.0, 2.0, 3.0] and not mo[:9].any()
    with pytest.raises(vnlkit.ShapeError, match=r"^point_forces\[0\]\.disk: must be a disk in 0\.\.9, got 10$"):
        _point_loads(m, Loads(point_forces=(PointForce(10, (0.0, 0.0, 1.0)),)))


def test_is_zero():
    assert is_zero(Loads())
    assert is_zero(Loads(point_forces=(PointForce(0, (1.0, 0.0, 0.0)), PointForce(4, (0.0, 0.0, 0.0)))))
    for loads in (Loads(gravity=(0, 0, -1)), Loads(tip_force=(0, 1e-9, 0)), Loads(tip_moment=(1e-9, 0, 0)),
                  Loads(point_forces=(PointForce(1, (0.0, 0.0, 1e-9)),))):
        assert not is_zero(loads)


@pytest.mark.parametrize("make, error, message", [
    (lambda: Loads(gravity=(0, 0)), vnlkit.ShapeError, "Expected `gravity` to have shape (3,), got (2,)"),
    (lambda: Loads(tip_force="abc"), vnlkit.ShapeError, "Expected `tip_force` to be 3 numbers, got 'abc'"),
    (lambda: Loads(tip_moment=(0, np.nan, 0)), vnlkit.SolveError, "`tip_moment` must be finite, got [0.0, nan, 0.0]"),
    (lambda: Loads(gravity=(0, 0, -2e6)), vnlkit.SolveError,
     "`gravity` [0.0, 0.0, -2000000.0] is beyond vnlkit's limit of 1e+06 per component"),
    (lambda: Loads(tip_force=(2e9, 0, 0)), vnlkit.SolveError,
     "`tip_force` [2000000000.0, 0.0, 0.0] is beyond vnlkit's limit of 1e+09 per component"),
    (lambda: PointForce(2, (0, 0, 1), (0, 0, 2e3)), vnlkit.SolveError,
     "`point` [0.0, 0.0, 2000.0] is beyond vnlkit's limit of 1000 per component"),
    (lambda: PointForce(2, (0, 0, 2e9)), vnlkit.SolveError,
     "`force` [0.0, 0.0, 2000000000.0] is beyond vnlkit's limit of 1e+09 per component"),
    (lambda: PointForce(-1, (0, 0, 1)), vnlkit.ShapeError, "Expected `disk` to be a disk index >= 0, got -1"),
    (lambda: PointForce(True, (0, 0, 1)), vnlkit.ShapeError, "Expected `disk` to be a disk index >= 0, got True"),
    (lambda: PointForce(1.0, (0, 0, 1)), vnlkit.ShapeError, "Expected `disk` to be a disk index >= 0, got 1.0"),
    (lambda: Loads(point_forces=[(1, (0, 0, 1))]), vnlkit.ShapeError,
     "Expected `point_forces[0]` to be a PointForce, got tuple"),
])
def test_load_messages(make, error, message):
    with pytest.raises(error) as info:
        make()
    assert str(info.value) == message


def test_limits_themselves_are_accepted_and_values_stored_as_floats():
    lo = Loads(gravity=(0, 0, -1e6), tip_force=(1e9, 0, 0), tip_moment=(0, -1e9, 0))
    assert lo.gravity == (0.0, 0.0, -1e6) and type(lo.gravity[2]) is float
    p = PointForce(np.int64(3), [0, 0, 1], [0, 0, 1e3])
    assert p.disk == 3 and type(p.disk) is int and p.point == (0.0, 0.0, 1000.0) and p.force == (0.0, 0.0, 1.0)
    assert Loads(point_forces=[p]).point_forces == (p,)


def test_toml_lines_are_the_file_format_in_its_units():
    lo = Loads(gravity=(0, 0, -9.81), tip_force=(0.5, 0, 0), tip_moment=(0, 0, 0.25),
               point_forces=(PointForce(3, (0.0, 1.0, 0.0), (0.001, 0.0, 0.0025)),))
    assert lo.toml_lines() == [
        "[loads]", "gravity_m_s2 = [0.0, 0.0, -9.81]", "tip_force_N = [0.5, 0.0, 0.0]", "tip_moment_Nm = [0.0, 0.0, 0.25]",
        "", "[[loads.point_forces]]", "disk = 3", "force_N = [0.0, 1.0, 0.0]", "point_mm = [1.0, 0.0, 2.5]", ""]
    # and back through the file reader: the same loads, SI again
    m = vnlkit.load("paper-1").replace(loads=lo)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "m.toml"
        vnlkit.save(m, path)
        assert vnlkit.load(path).loads == lo


def test_a_point_force_on_the_first_disk_counts():
    """Disk 1 is the first moving disk (0 is the base): a force there does virtual work through joint 1 only.
    Expected: the gradient of the potential (test_loads.potential, an independent energy) by differences."""
    m, T, phi = _state(3)
    L1 = Loads(point_forces=(PointForce(1, (0.0, 0.01, 0.0), (0.001, 0.0, 0.002)),))
    assert _point_loads(m, L1)[0].tolist() == [1]
    G, _ = _residual(m, T, phi, L1, np.array(1.0), kernel="numpy")
    np.testing.assert_allclose(G, fd_gradient(lambda x: potential(m, T, x, L1), phi), rtol=0, atol=1e-9)
    G0, _ = _residual(m, T, phi, Loads(), np.array(1.0), kernel="numpy")
    assert abs(G[0] - G0[0]) > 1e-5 and np.allclose(G[1:], G0[1:], rtol=0, atol=1e-15)


def test_stability_of_batched_rows_is_the_symmetric_parts_smallest_eigenvalue():
    """A constant world moment is not conservative, so K is not symmetric; stability reads the symmetric part's
    smallest eigenvalue, row by row in a batch (expected: numpy's eigvalsh of (K + K^T)/2, computed here per row)."""
    m, T, phi = _state(4)
    P = np.stack([phi, 0.5 * phi, -phi])
    TT = np.tile(T, (3, 1))
    loads = Loads(gravity=LOADS.gravity, tip_moment=(0.004, -0.003, 0.002))
    K = stiffness_matrix(m, TT, P, loads)
    assert np.abs(K - np.swapaxes(K, -1, -2)).max() > 1e-6  # not symmetric: the check is not vacuous
    stable, ev = stability(m, TT, P, loads)
    want = [np.linalg.eigvalsh(0.5 * (K[r] + K[r].T))[0] for r in range(3)]
    np.testing.assert_allclose(ev, want, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(stable, np.array(want) > 0)
