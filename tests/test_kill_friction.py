"""Mutation survivors of ``vnlkit._friction`` (scripts/mutation), each killed by a small check.

Expected values: docs/model.md section 8 -- the capstan law on a sliding branch ``t_jk = T_j exp(-s_j mu_j beta_jk)``
with, for two equal circles, ``beta_jk = sum_{i<k} |phi_i| + |phi_k|/2`` (computed by hand here), and disk i's
capstan turn ``b_ji = a_U(joint i) + a_L(joint i+1)`` from the edge turns.
"""

from __future__ import annotations

import numpy as np

import vnlkit
from vnlkit import _friction


def test_branch_span_tensions_are_the_capstan_law_by_hand():
    m = vnlkit.load("paper-2")  # equal circles; tendons 0-3 cross every joint
    rng = np.random.default_rng(4)
    phi = rng.uniform(-0.3, 0.3, (3, m.n_joints))  # a batch of 3 shapes
    T = rng.uniform(0.5, 3.0, (3, m.n_tendons))
    mu = np.array([0.1, 0.2, 0.05, 0.3])
    s = np.array([1.0, -1.0, 1.0, -1.0])
    t = _friction.branch_span_tensions(m, T, phi, mu, s)
    a = np.abs(phi)
    beta = np.cumsum(a, axis=-1) - a / 2  # sum_{i<k} |phi_i| + |phi_k| / 2
    want = T[..., None] * np.exp(-(s * mu)[:, None] * beta[:, None, :])
    np.testing.assert_allclose(t, np.where(m.crossing, want, 0.0), rtol=1e-13)
    # one coefficient and one direction for every tendon broadcast the same way
    np.testing.assert_allclose(_friction.branch_span_tensions(m, T, phi, 0.2, -1.0),
                               T[..., None] * np.exp(0.2 * beta[:, None, :]) * m.crossing, rtol=1e-13)
    # a tendon that stops early carries nothing beyond its knot
    p6 = vnlkit.load("paper-6")
    t6 = _friction.branch_span_tensions(p6, np.ones(8), np.full(p6.n_joints, 0.1), 0.1, 1.0)
    assert (t6[~p6.crossing] == 0).all() and (t6[p6.crossing] > 0).all()


def test_disk_turns_are_the_upper_edge_below_plus_the_lower_edge_above():
    # mixed faces: the lower and upper edge turns (and rates) of one joint differ
    m = vnlkit.load("paper-2")
    m = m.replace(faces=tuple((vnlkit.Ellipse(6.5e-3, 4e-3), vnlkit.Circle(7e-3)) for _ in range(m.n_joints)))
    phi = np.linspace(-0.25, 0.3, m.n_joints)
    A, dA = vnlkit.edge_turns(m, phi)
    assert np.abs(A[..., 0] - A[..., 1]).max() > 1e-3 and np.abs(dA[..., 0] - dA[..., 1]).max() > 1e-3
    b, d_bottom, d_top = _friction._disk_turns(A, dA)
    n = m.n_joints
    for i in range(n):  # disk i: the upper edge of joint i (none for the base, i = 0), the lower edge of joint i+1
        np.testing.assert_array_equal(b[:, i], A[:, i, 0] + (A[:, i - 1, 1] if i else 0.0))
        np.testing.assert_array_equal(d_bottom[:, i], dA[:, i - 1, 1] if i else 0.0)
        np.testing.assert_array_equal(d_top[:, i], dA[:, i, 0])


def test_the_private_path_with_displacements_is_the_public_one():
    # _friction.solve_path hands displacements to vnlkit.solve_path (which checks them and knows the tendons)
    m = vnlkit.load("paper-1").replace(tendon_stiffnesses=[5e3, 5e3], tendon_pretensions=[1.0, 1.0])
    d = np.stack([np.linspace(0, 2e-4, 3), np.zeros(3)], axis=-1)
    a = _friction.solve_path(m, displacements=d, friction=0.1, kernel="numpy")  # (numpy: no compile)
    b = vnlkit.solve_path(m, displacements=d, friction=0.1, kernel="numpy")
    assert type(a) is type(b)
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    np.testing.assert_array_equal(a.tensions, b.tensions)
    # and the actuator tensions follow the law, max(0, T0 + k (delta + dl(phi))) (docs/model.md section 7)
    want = np.maximum(0.0, 1.0 + 5e3 * (d + vnlkit.tendon_length_changes(m, b.joint_angles)))
    np.testing.assert_allclose(b.tensions, want, rtol=1e-12)


def test_the_numpy_paths_slip_states_sit_at_their_capstan_bounds():
    # paper-6: tendons 1, 3, 5, 7 end on disk 6 (no ratio, no slip beyond it); tendon 0 pulled 1 -> 2 N and back,
    # so holes slide both ways and stick at the reversal. docs/model.md section 8: disk i's log ratio l_ji lies in
    # [-mu b_ji, mu b_ji], at the lower bound where the hole slides toward the actuator (+1), at the upper where
    # it slides away (-1); for equal circles b_ji = |phi_i|/2 + |phi_(i+1)|/2 (by hand here, phi_0 = 0)
    m = vnlkit.load("paper-6")
    mu = 0.1
    up = np.linspace(1.0, 2.0, 4)
    T = np.ones((7, 8))
    T[:, 0] = np.r_[up, up[::-1][1:]]
    res = vnlkit.solve_path(m, T, friction=mu, kernel="numpy")
    ell, slip = res._extra["path"].log_ratios, res.slip
    assert {-1, 0, 1} <= set(np.unique(slip).tolist())
    X = m.crossing
    half = np.abs(res.joint_angles) / 2
    b = half + np.concatenate([np.zeros((7, 1)), half[:, :-1]], axis=-1)  # (steps, disks 0..n-1)
    lo, hi = -mu * b[:, None, :], mu * b[:, None, :]
    state = slip[..., 0]  # disk i's capstan, seen at the lower edge of joint i+1
    np.testing.assert_array_equal(slip[:, :, :-1, 1], np.where(X[:, 1:], state[:, :, 1:], 0))
    assert (ell[:, ~X] == 0).all() and (state[:, ~X] == 0).all()
    tol = 1e-12
    assert (np.abs(np.where(state == 1, ell - lo, 0)) <= tol).all()
    assert (np.abs(np.where(state == -1, ell - hi, 0)) <= tol).all()
    inside = (ell >= lo - tol) & (ell <= hi + tol)
    assert inside[:, X].all()
    assert ((state == 1) | (state == -1))[:, X].any() and (state == 0)[:, X].any()


def test_the_numpy_paths_reported_residual_is_the_balance_with_loads():
    # each step solves sum_j t_jk g'_jk = Q_k (docs/model.md section 8): the reported residual of that balance is
    # at the solver's tolerance (1e-12 of the scale), with a tip force (Q != 0) as without
    m = vnlkit.load("paper-1")
    T = np.stack([np.linspace(1.0, 1.6, 3), np.ones(3)], axis=-1)
    for loads in (None, vnlkit.Loads(tip_force=(0.0, 0.05, 0.0))):
        res = vnlkit.solve_path(m, T, loads=loads, friction=0.1, kernel="numpy")
        assert res.status.tolist() == [0, 0, 0]
        assert np.max(res.residual) < 1e-9 * float(np.max(m.tendon_offsets)) * T.sum(axis=-1).max()


def test_the_paths_restart_shape_is_the_frictionless_equilibrium_under_the_same_loads():
    # solve_path restarts a failed step from the frictionless shape (docs/model.md section 8): under the step's
    # loads, and under none (not the file's) when it passes None; the reference is vnlkit.solve at mu = 0
    L = vnlkit.Loads(tip_force=(0.0, 0.05, 0.0))
    m = vnlkit.load("paper-1")
    T = np.array([1.5, 1.0])
    np.testing.assert_array_equal(_friction._frictionless(m, T, L), vnlkit.solve(m, T, loads=L).joint_angles)
    ml = m.replace(loads=L)  # loads in the manipulator: None means none, not these
    free = vnlkit.solve(m, T).joint_angles
    np.testing.assert_array_equal(_friction._frictionless(ml, T, None), free)
    assert np.abs(vnlkit.solve(ml, T).joint_angles - free).max() > 1e-3


def test_a_repeated_step_moves_nothing_and_every_hole_sticks():
    # docs/model.md section 8: a hole slides only where its trial ratio passes a capstan bound; a step that
    # repeats the last input keeps the shape (no Newton step is needed), so nothing slides, even at the holes
    # resting at a bound (u = l_prev = the bound exactly)
    m = vnlkit.load("paper-1")
    T = np.array([[1.0, 1.0], [1.5, 1.0], [1.5, 1.0], [1.2, 1.0], [1.2, 1.0]])
    res = vnlkit.solve_path(m, T, friction=0.1, kernel="numpy")
    slip = res.slip[..., 0]
    assert (slip[1] == 1).any() or (slip[1] == -1).any()  # loading: the holes slide
    assert (slip[3] != 0).any()  # unloading past the reversal: they slide back
    np.testing.assert_array_equal(res.joint_angles[2], res.joint_angles[1])
    np.testing.assert_array_equal(res.joint_angles[4], res.joint_angles[3])
    assert (res.slip[[2, 4]] == 0).all()
    ell = res._extra["path"].log_ratios
    X = m.crossing
    half = np.abs(res.joint_angles) / 2
    b = half + np.concatenate([np.zeros((len(T), 1)), half[:, :-1]], axis=-1)
    # (equal circles: disk i's turn |phi_i|/2 + |phi_(i+1)|/2, by hand) the held steps keep ratios at both bounds
    for s in (2, 4):
        at = np.isclose(np.abs(ell[s]), 0.1 * b[s], rtol=0, atol=1e-14) & X
        assert at.any()


def test_loading_in_sub_micrometre_steps_still_slides_every_hole():
    # the pulling branch (test_friction.py's test_loading_from_straight_is_the_pulling_branch) in steps so small
    # that each hole slides well under 1 micrometre a step: a slide of any size past the bound is sliding
    m = vnlkit.load("paper-1")
    T = np.stack([np.r_[1.0, np.linspace(1.5, 1.5001, 4)], np.ones(5)], axis=-1)
    res = vnlkit.solve_path(m, T, friction=0.1, kernel="numpy")
    branch = vnlkit.solve(m, T[-1], friction=0.1, kernel="numpy")
    for j in range(m.n_tendons):
        e = m.tendon_end_disks[j]
        assert np.all(res.slip[-1, j, :e, 0] == branch.sliding[j])
    dl = np.abs(np.diff(res.tendon_length_changes[1:], axis=0)).max()
    assert 0 < dl < 1e-6
