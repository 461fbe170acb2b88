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
