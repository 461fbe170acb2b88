"""Mutation survivors of ``vnlkit._friction`` (scripts/mutation), each killed by a small check.

Expected values: docs/model.md section 8 -- the capstan law on a sliding branch ``t_jk = T_j exp(-s_j mu_j beta_jk)``
with, for two equal circles, ``beta_jk = sum_{i<k} |phi_i| + |phi_k|/2`` (computed by hand here), and disk i's
capstan turn ``b_ji = a_U(joint i) + a_L(joint i+1)`` from the edge turns.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import _friction


def _flat_joint():
    """One joint of flat faces (curve radius 50 mm: contact range 0.2003 rad), two tendons in the y-z plane."""
    return vnlkit.Manipulator.from_segments([dict(joints=1, curve_radius=0.05, tendon_sets=[
        dict(count=2, first_angle=np.pi / 2)])])


# a (2, 2) batch of paper-1 tensions: straight, bent, a negative tension (flagged), bent the other way
_T_BATCH = np.array([[[1.0, 1.0], [2.0, 1.0]], [[-1.0, 1.0], [1.0, 3.0]]])
_T_BATCH_BAD = np.array([[False, False], [True, False]])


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
    assert res.iterations[2] == res.iterations[4] == 0 and res.iterations[1] > 0  # from the last state: done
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


def test_the_branch_result_class_is_built_once_and_named_equilibrium(monkeypatch):
    # a fresh class cache (the cache is per process): the class is built on first use, kept, and presents
    # itself as vnlkit.Equilibrium (docs: a sliding branch is an Equilibrium)
    monkeypatch.setattr(_friction, "_CLASSES", {})
    cls = _friction._branch_class()
    assert issubclass(cls, vnlkit.Equilibrium) and cls is not vnlkit.Equilibrium
    assert cls.__name__ == cls.__qualname__ == "Equilibrium"
    assert _friction._CLASSES == {"branch": cls} and _friction._branch_class() is cls
    m = vnlkit.load("paper-6")
    res = vnlkit.solve(m, np.ones((2, 8)), friction=0.1)
    assert type(res) is cls and type(vnlkit.solve(m, np.ones(8), friction=0.1)) is cls
    # its stability is the branch Jacobian's: the least eigenvalue of its symmetric part
    K = res._extra["stiffness"]
    ev = np.linalg.eigvalsh(0.5 * (K + np.swapaxes(K, -1, -2)))[..., 0]
    np.testing.assert_array_equal(res._stability[1], ev)


def test_plane_spans_have_the_documented_shape():
    # docs: v and w are (..., n_tendons, n_joints, 2), in each joint's plane
    m = vnlkit.load("paper-2")
    v, w = _friction._plane_spans(m, np.full((3, m.n_joints), 0.1))
    assert v.shape == w.shape == (3, m.n_tendons, m.n_joints, 2)


def test_path_errors_name_what_was_received():
    # the messages as solve_path words them (the module's own wording)
    m = vnlkit.load("paper-1")
    with pytest.raises(ValueError, match=r"^Expected `kernel` to be 'auto' or 'numpy', got 'numba'$"):
        vnlkit.solve_path(m, np.ones((2, 2)), kernel="numba")
    with pytest.raises(vnlkit.ShapeError, match=r"\(n_steps, n_tendons\), not neither$"):
        vnlkit.solve_path(m)
    with pytest.raises(vnlkit.ShapeError, match=r"\(n_steps, n_tendons\), not both$"):
        vnlkit.solve_path(m, np.ones((2, 2)), np.zeros((2, 2)))
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to have shape \(n_steps, 2\), got \(2,\)$"):
        vnlkit.solve_path(m, [1.0, 1.0])
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `displacements` to have shape \(n_steps, 2\), got \(3, 3\)$"):
        _friction.solve_path(m, displacements=np.zeros((3, 3)))
    with pytest.raises(vnlkit.TensionError, match=r"^tensions\[1\]: joint 1 is left with no tension"):
        vnlkit.solve_path(m, [[1.0, 1.0], [0.0, 0.0]], friction=0.1)
    for bad in (0.0, -1e-6, np.inf):
        with pytest.raises(vnlkit.SolveError, match=rf"^`stick_compliance` must be positive, got {bad}$"):
            vnlkit.solve_path(m, np.ones((2, 2)), friction=0.1, stick_compliance=bad)


def test_the_private_path_defaults_to_the_public_ones():
    # _friction.solve_path called as its docstring example does (no kernel): vnlkit.solve_path's defaults
    m = vnlkit.load("paper-1")
    T = np.stack([np.linspace(1.0, 1.5, 3), np.ones(3)], axis=-1)
    a = _friction.solve_path(m, T, friction=0.1)
    b = vnlkit.solve_path(m, T, friction=0.1)
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    np.testing.assert_array_equal(a.iterations, b.iterations)


def test_the_private_path_passes_every_option_on_with_displacements():
    # with displacements _friction.solve_path hands everything to vnlkit.solve_path: the same answer, bit for bit,
    # for options that each change it (loads, stick compliance, tol, stiffnesses, pretensions: each one set back
    # to its default changes the angles here, checked when this test was written), and the same failure where the
    # options leave a step unfinished (4 Newton iterations, no split; with the default max_iter or max_split it
    # finishes)
    mk = vnlkit.load("paper-1").replace(tendon_stiffnesses=[4e3, 6e3], tendon_pretensions=[0.8, 0.8])
    d = np.zeros((3, 2))
    d[:, 0] = [0, 3e-4, 2e-4]  # in and partly back: holes stick at the reversal
    opts = dict(loads=vnlkit.Loads(tip_force=(0.0, 0.02, 0.0)), friction=0.1, stick_compliance=3e-6, tol=1e-9,
                max_iter=60, max_split=8, stiffnesses=[5e3, 5e3], pretensions=[1.0, 1.2], kernel="numpy")
    a = _friction.solve_path(mk, displacements=d, **opts)
    b = vnlkit.solve_path(mk, displacements=d, **opts)
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    np.testing.assert_array_equal(a.tensions, b.tensions)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    short = dict(opts, max_iter=4, max_split=0)
    with pytest.raises(vnlkit.SolveError, match="did not converge") as e1:
        vnlkit.solve_path(mk, displacements=d, **short)
    with pytest.raises(vnlkit.SolveError, match="did not converge") as e2:
        _friction.solve_path(mk, displacements=d, **short)
    assert str(e1.value) == str(e2.value)


def test_a_path_takes_the_manipulators_loads_unless_given():
    # without friction each path state is the frictionless equilibrium (docs/model.md section 8), here under a
    # tip force: from the manipulator's loads by default, the keyword's when given (Loads() = none)
    L = vnlkit.Loads(tip_force=(0.0, 0.03, 0.0))
    m = vnlkit.load("paper-1")
    ml = m.replace(loads=L)
    T = np.stack([np.linspace(1.0, 1.5, 3), np.ones(3)], axis=-1)
    loaded = vnlkit.solve(m, T, loads=L).joint_angles
    free = vnlkit.solve(m, T).joint_angles
    np.testing.assert_allclose(vnlkit.solve_path(ml, T, friction=0.0).joint_angles, loaded, rtol=0, atol=1e-10)
    np.testing.assert_allclose(vnlkit.solve_path(m, T, loads=L, friction=0.0).joint_angles, loaded, rtol=0, atol=1e-10)
    np.testing.assert_allclose(vnlkit.solve_path(ml, T, loads=vnlkit.Loads(), friction=0.0).joint_angles, free,
                               rtol=0, atol=1e-10)
    assert np.abs(loaded - free).max() > 1e-3


def test_contact_loads_of_a_batch_are_nan_only_on_its_bad_rows():
    # a flagged row has no contact loads; the good rows keep theirs, each as its single-row solve
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(2).uniform(0.5, 3.0, (3, 8))
    T[1, 0] = -1.0
    res = vnlkit.solve(m, T, friction=0.1)
    assert res.status.tolist() == [0, 2, 0]
    assert np.isnan(res.contact_forces[1]).all() and np.isnan(res.contact_moments[1]).all()
    for i in (0, 2):
        one = vnlkit.solve(m, T[i], friction=0.1)
        np.testing.assert_allclose(res.contact_forces[i], one.contact_forces, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.contact_moments[i], one.contact_moments, rtol=0, atol=1e-14)


def test_path_system_jacobian_at_the_capstan_bounds():
    # test_friction.py checks the semismooth Jacobian against central differences with the capstans stuck; here
    # half of them are pushed past their lower bound and half past the upper (R = l + mu b, l - mu b there), still
    # away from the switches, so the differences are the derivative
    m = vnlkit.load("paper-2")
    mu = np.array([0.1, 0.2, 0.15, 0.05])
    step = _friction._PathStep(m, mu, None, 1e-6)
    rng = np.random.default_rng(5)
    phi = rng.uniform(0.1, 0.3, m.n_joints) * rng.choice([-1, 1], m.n_joints)
    b = _friction._disk_turns(*vnlkit.edge_turns(m, phi))[0]
    side = np.where(rng.random(b.shape) < 0.5, -1.0, 1.0)
    ell = np.where(m.crossing, side * (mu[:, None] * b + 0.05), 0.0)  # 0.05 beyond a bound
    D_p = _friction._distal(m, vnlkit.span_terms(m, phi)[0])
    z = np.concatenate([phi, ell.ravel()])
    T = np.array([2.0, 1.0, 1.5, 1.0])
    R, J = step.system(z, T, ell, D_p, 1.0)
    caps = R[m.n_joints:].reshape(ell.shape)
    np.testing.assert_allclose(caps[m.crossing], (ell - side * mu[:, None] * b)[m.crossing], rtol=1e-12)
    assert (side[m.crossing] < 0).any() and (side[m.crossing] > 0).any()
    h = 1e-8
    fd = np.stack([(step.system(z + h * e, T, ell, D_p, 1.0)[0] - step.system(z - h * e, T, ell, D_p, 1.0)[0])
                   / (2 * h) for e in np.eye(z.size)], axis=-1)
    np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-7)


def test_a_path_uses_the_compiled_step_exactly_where_documented(monkeypatch):
    # vnlkit.solve_path's docstring: without loads on equal circles kernel="auto" solves each step with the
    # compiled kernel (tensions or, with displacements, the elastic input), falling back to the numpy reference;
    # kernel="numpy", loads or other faces never call it
    from vnlkit import _kernels_friction

    calls = []
    real = _kernels_friction.path_step

    def spy(*args):
        calls.append(args)
        return real(*args)

    monkeypatch.setattr(_kernels_friction, "path_step", spy)
    m = vnlkit.load("paper-1")
    T = np.stack([np.linspace(1.0, 1.5, 3), np.ones(3)], axis=-1)
    vnlkit.solve_path(m, T, friction=0.1)
    assert len(calls) == 3 and all(c[2] is not None and c[10] is None for c in calls)  # T given, no elastic input
    calls.clear()
    mk = m.replace(tendon_stiffnesses=[5e3, 5e3], tendon_pretensions=[1.0, 1.0])
    vnlkit.solve_path(mk, displacements=np.array([[0.0, 0.0], [2e-4, 0.0]]), friction=0.1)
    assert len(calls) == 2 and all(c[2] is None and c[10] is not None for c in calls)
    calls.clear()
    vnlkit.solve_path(m, T, friction=0.1, kernel="numpy")
    vnlkit.solve_path(m, T, friction=0.1, loads=vnlkit.Loads(tip_force=(0.0, 0.01, 0.0)))
    mixed = vnlkit.load("paper-2")
    mixed = mixed.replace(faces=tuple((vnlkit.Ellipse(6.5e-3, 4e-3), vnlkit.Circle(7e-3)) for _ in range(mixed.n_joints)))
    vnlkit.solve_path(mixed, np.ones((2, 4)), friction=0.1)
    assert calls == []
    # zero loads are no loads: the same (compiled) answer, bit for bit
    np.testing.assert_array_equal(vnlkit.solve_path(m, T, friction=0.1, loads=vnlkit.Loads()).joint_angles,
                                  vnlkit.solve_path(m, T, friction=0.1).joint_angles)
    assert len(calls) == 6


def test_a_paths_tol_is_in_newton_metres_and_its_outputs_have_the_documented_types():
    # tol (N m) bounds each step's reported residual; a looser one stops Newton earlier than the default (1e-12 of
    # the scale sum(T) x max offset)
    m = vnlkit.load("paper-1")
    T = np.stack([np.linspace(1.0, 1.5, 3), np.ones(3)], axis=-1)
    for kernel in ("auto", "numpy"):
        default = vnlkit.solve_path(m, T, friction=0.1, kernel=kernel)
        loose = vnlkit.solve_path(m, T, friction=0.1, tol=1e-5, kernel=kernel)
        assert np.all(loose.residual <= 1e-5) and loose.iterations.sum() < default.iterations.sum()
        # docstring: .slip (n_steps, n_tendons, n_joints, 2) int8; integer iteration counts
        assert default.slip.dtype == np.int8 and default.slip.shape == (3, 2, m.n_joints, 2)
        assert default.iterations.dtype.kind == "i"
    one = vnlkit.solve_path(m, [[1.5, 1.0]], friction=0.1)  # a one-step path: the first state from straight
    np.testing.assert_allclose(one.joint_angles[0], vnlkit.solve(m, [1.5, 1.0], friction=0.1).joint_angles,
                               rtol=0, atol=1e-9)


def test_a_paths_result_fields_and_actuator_work():
    # vnlkit.solve_path's docstring: method "path", the loads given, every step converged, per-step iterations and
    # residuals, the friction used, no sliding branch; actuator_work = -sum_j int T_j dl_j (trapezoidal, from
    # step 0), computed here from the reported tendon length changes; without friction nothing dissipates
    m = vnlkit.load("paper-1")
    T = np.stack([np.linspace(1.0, 1.6, 4), np.ones(4)], axis=-1)
    L = vnlkit.Loads(tip_force=(0.0, 0.02, 0.0))
    for mu, loads in ((0.1, None), (0.0, L)):
        res = vnlkit.solve_path(m, T, friction=mu, loads=loads, kernel="numpy")
        assert res.method == "path" and res.loads is loads and res.status.dtype == np.int8
        assert res.converged.dtype == bool and res.converged.all() and res.converged.shape == (4,)
        assert res.iterations.shape == res.residual.shape == (4,) and (res.iterations[1:] > 0).all()
        np.testing.assert_array_equal(res._extra["friction"], np.full(2, mu))
        assert res._extra["sliding"] is None and res._extra["path"].elastic_energy is None
        dl = res.tendon_length_changes
        W = np.concatenate([[0.0], np.cumsum(-np.sum(0.5 * (T[1:] + T[:-1]) * np.diff(dl, axis=0), axis=-1))])
        np.testing.assert_allclose(res.actuator_work, W, rtol=1e-9, atol=1e-15)
        if mu == 0:
            assert (res.dissipation == 0).all()
            # the contact loads with the path's loads: the frictionless equilibrium's (vnlkit.solve at mu = 0)
            ref = vnlkit.solve(m, T, loads=L)
            np.testing.assert_allclose(res.contact_forces, ref.contact_forces, rtol=0, atol=1e-9)


def test_a_displacement_paths_result_fields():
    # with displacements: a DisplacementEquilibrium with the displacements given, the tendons' k and T0, and slack
    # where the actuator tension is 0 N (tendon 0 paid out 1 mm, 5 N of stretch more than its 1 N pretension)
    mk = vnlkit.load("paper-6").replace(tendon_stiffnesses=[5e3] * 8, tendon_pretensions=[1.0] * 8)
    d = np.zeros((2, 8))
    d[1, 0], d[1, 4] = -1e-3, 2e-4
    res = vnlkit.solve_path(mk, displacements=d, friction=0.1, kernel="numpy")
    assert res.manipulator is mk
    np.testing.assert_array_equal(res.displacements, d)
    np.testing.assert_array_equal(res.stiffnesses, [5e3] * 8)
    np.testing.assert_array_equal(res.pretensions, [1.0] * 8)
    assert res.tensions[1, 0] == 0.0 and (res.tensions[1, 1:] > 0.1).all()
    np.testing.assert_array_equal(res.slack, res.tensions <= 0)
    assert res.slack[1, 0] and res.status.tolist() == [0, 0] and res.method == "path"
    np.testing.assert_allclose(res.elastic_energy, 0.5 * np.sum(res.tensions ** 2 / 5e3, axis=-1), rtol=1e-12)


def test_a_path_flags_exactly_its_steps_past_the_contact_range():
    # one joint of flat faces (curve radius 50 mm: contact range 0.2003 rad, the geometry's) pushed sideways at
    # the tip while both tendons are let off: the last step bends past the range and only it is flagged (the
    # status rule of vnlkit.Status: |phi| beyond the contact range), its angle kept
    m = _flat_joint()
    T = np.array([[1.0, 1.0], [0.6, 0.6], [0.3, 0.3]])
    for kernel in ("numpy", "auto"):
        res = vnlkit.solve_path(m, T, friction=0.1, loads=vnlkit.Loads(tip_force=(0.0, 0.4, 0.0)), kernel=kernel)
        assert res.status.tolist() == [0, 0, vnlkit.Status.OUT_OF_CONTACT_RANGE]
        assert abs(res.joint_angles[2, 0]) > m.contact_range[0] > abs(res.joint_angles[1, 0])


def test_a_paths_dissipation_counts_only_the_spans_a_tendon_crosses():
    # without friction nothing dissipates, on a layout whose tendons end at different disks (paper-6: the
    # entries past a tendon's last joint are not spans of it and add nothing)
    m = vnlkit.load("paper-6")
    T = np.linspace(1.0, 1.5, 3)[:, None] * np.linspace(0.5, 1.0, m.n_tendons)
    res = vnlkit.solve_path(m, T, friction=0.0, kernel="numpy")
    assert not m.crossing.all()
    np.testing.assert_array_equal(res.dissipation, np.zeros(3))


def test_a_step_newton_cannot_take_at_once_is_split_and_lands_on_the_same_state():
    # paper-1, mu = 0.1: with only 6 Newton iterations per attempt, the third step (tendon 2 from 1 N to 2.5 N)
    # fails from the last state and from the frictionless restart; split in halves (max_split deep) it is taken,
    # and a monotone step's end state does not depend on where it was split: the default path's state (which takes
    # every step at once, 6 and 15 iterations) to round-off; the failed attempts count in `iterations`.  One
    # split level is not enough: the error names the step and its residual
    m = vnlkit.load("paper-1")
    T = np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 2.5]])
    for kernel in ("numpy", "auto"):
        ref = vnlkit.solve_path(m, T, friction=0.1, kernel=kernel)
        split = vnlkit.solve_path(m, T, friction=0.1, kernel=kernel, max_iter=6, max_split=3)
        np.testing.assert_allclose(split.joint_angles, ref.joint_angles, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(split.slip, ref.slip)
        assert split.iterations[1] == ref.iterations[1] and split.iterations[2] > 2 * 6 + ref.iterations[2]
        # the default tol: 1e-12 of the scale sum(T) x max offset (N m)
        assert split.converged.all() and (split.residual <= 1e-12 * T.sum(-1) * np.max(m.tendon_offsets)).all()
        with pytest.raises(vnlkit.SolveError, match=r"step 2 did not converge \(residual [0-9.e-]+ N m\)"):
            vnlkit.solve_path(m, T, friction=0.1, kernel=kernel, max_iter=6, max_split=1)
        with pytest.raises(vnlkit.SolveError, match=r"step 1 did not converge"):
            vnlkit.solve_path(m, T, friction=0.1, kernel=kernel, max_iter=3, max_split=0)


def test_a_displacement_step_newton_cannot_finish_restarts_from_the_frictionless_shape():
    # paper-1 on springs (2 N/mm, 1 N pretension), mu = 0.1, tendon 1 pulled in 3 mm, then tendon 2 2.5 mm: with 2
    # Newton iterations an attempt, each step fails from the last state (2 iterations) and is taken from the
    # restart, the frictionless displacement equilibrium at that input (2 more): 4 a step, the numpy path's count;
    # the state is the default path's (4 and 3 iterations, from the last state) to the 2-iteration Newton's
    # accuracy
    m = vnlkit.load("paper-1").replace(tendon_stiffnesses=[2e3] * 2, tendon_pretensions=[1.0] * 2)
    D = np.array([[0.0, 0.0], [3e-3, 0.0], [3e-3, 2.5e-3]])
    ref = vnlkit.solve_path(m, displacements=D, friction=0.1, kernel="numpy")
    assert ref.iterations.tolist() == [0, 4, 3]
    for kernel in ("numpy", "auto"):
        res = vnlkit.solve_path(m, displacements=D, friction=0.1, kernel=kernel, max_iter=2, max_split=0)
        np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-10)
        np.testing.assert_allclose(res.tensions, ref.tensions, rtol=1e-8)
        if kernel == "numpy":
            assert res.iterations.tolist() == [0, 4, 4]


def test_friction_coefficients_are_checked_and_named():
    # vnlkit.solve(..., friction=): a number or one per tendon, each non-negative and finite (the error names the
    # first bad entry and its value); 0 everywhere is no friction (the frictionless answer)
    m = vnlkit.load("paper-1")
    for bad, msg in ((float("inf"), "friction[0]: must be non-negative and finite, got inf"),
                     (float("nan"), "friction[0]: must be non-negative and finite, got nan"),
                     (-0.1, "friction[0]: must be non-negative and finite, got -0.1"),
                     ([0.1, -0.2], "friction[1]: must be non-negative and finite, got -0.2"),
                     (np.array([np.inf, -1.0]), "friction[0]: must be non-negative and finite, got inf")):
        with pytest.raises(vnlkit.SolveError, match=r"^" + msg.replace("[", r"\[").replace("]", r"\]") + "$"):
            vnlkit.solve(m, [1.0, 1.0], friction=bad)
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `friction` to be a number or have shape \(2,\) "
                                                r"\(one per tendon\), got \(3,\)$"):
        vnlkit.solve(m, [1.0, 1.0], friction=[0.1, 0.1, 0.1])
    assert _friction.friction_coefficients(m, 0.0) is None and _friction.friction_coefficients(m, [0, 0]) is None
    np.testing.assert_array_equal(_friction.friction_coefficients(m, [0, 1]), [0.0, 1.0])
    assert _friction.friction_coefficients(m, [0, 1]).dtype == float
    np.testing.assert_array_equal(_friction.friction_coefficients(m, 0.25), [0.25, 0.25])


def test_the_compiled_branch_result_is_the_numpy_one_field_for_field():
    # vnlkit.solve with friction and no loads: the compiled branch (kernel 'auto') against the numpy Newton on the
    # same branch ('numpy'), for a (2, 2) batch with one negative-tension row and for single rows: the same numbers
    # (to 1e-12), status, flags and NaN rows; the kernel solves the branch in closed steps, so its iterations are 0
    # and its residual 0 (NaN on a flagged row); the result keeps the manipulator, the loads object and, where a
    # row is flagged, the input tensions
    m = vnlkit.load("paper-1")
    T = _T_BATCH.copy()
    zero = vnlkit.Loads()
    for sliding in (None, np.array([1.0, -1.0])):
        fast = vnlkit.solve(m, T, friction=0.1, sliding=sliding, loads=zero)
        ref = vnlkit.solve(m, T, friction=0.1, sliding=sliding, loads=zero, kernel="numpy")
        bad = _T_BATCH_BAD
        assert isinstance(fast, vnlkit.Equilibrium) and type(fast).__name__ == "Equilibrium"
        assert fast.method == ref.method == "friction"
        assert fast.manipulator is m and fast.loads is zero
        assert fast.status.shape == (2, 2) and fast.status.tolist() == ref.status.tolist()
        assert fast.status[1, 0] == vnlkit.Status.NEGATIVE_TENSION
        np.testing.assert_array_equal(fast.converged, ~bad)
        assert fast.iterations.dtype == np.int64 and fast.iterations.shape == (2, 2) and not fast.iterations.any()
        np.testing.assert_array_equal(fast.residual, np.where(bad, np.nan, 0.0))
        np.testing.assert_array_equal(fast.tensions, np.where(bad[..., None], np.nan, T))
        np.testing.assert_array_equal(fast.input_tensions, T)
        np.testing.assert_allclose(fast.joint_angles, ref.joint_angles, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.tip_pose, ref.tip_pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.contact_forces, ref.contact_forces, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(fast._extra["friction"], [0.1, 0.1])
        ok = ~bad
        np.testing.assert_allclose(fast._extra["span_tensions"][ok], ref._extra["span_tensions"][ok], rtol=1e-12)
        np.testing.assert_array_equal(fast._extra["sliding"][ok], ref._extra["sliding"][ok])
        assert fast._extra["sliding"].shape == (2, 2, 2) and fast._extra["stiffness"].shape == (2, 2, 9, 9)
        np.testing.assert_allclose(fast._extra["stiffness"][ok], ref._extra["stiffness"][ok], rtol=1e-8, atol=1e-12)
        good = vnlkit.solve(m, T[0], friction=0.1, sliding=sliding)
        assert good.input_tensions is None and good.loads is None and good.converged.all()
        np.testing.assert_array_equal(good.tensions, T[0])
        for row in ([2.0, 1.0], [1.0, 3.0]):
            one = vnlkit.solve(m, row, friction=0.1, sliding=sliding, loads=zero)
            one_ref = vnlkit.solve(m, row, friction=0.1, sliding=sliding, loads=zero, kernel="numpy")
            assert one.method == "friction" and one.manipulator is m and one.loads is zero
            assert one.converged is True and one.iterations == 0 and one.residual == 0.0
            assert one.status.shape == () and int(one.status) == 0 and one.input_tensions is None
            np.testing.assert_array_equal(one.tensions, row)
            np.testing.assert_allclose(one.joint_angles, one_ref.joint_angles, rtol=0, atol=1e-12)
            np.testing.assert_allclose(one.tip_pose, one_ref.tip_pose, rtol=0, atol=1e-12)
            np.testing.assert_allclose(one.contact_forces, one_ref.contact_forces, rtol=0, atol=1e-9)
            np.testing.assert_array_equal(one._extra["sliding"], one_ref._extra["sliding"])
            np.testing.assert_array_equal(one._extra["friction"], [0.1, 0.1])
            np.testing.assert_allclose(one._extra["span_tensions"], one_ref._extra["span_tensions"], rtol=1e-12)
            np.testing.assert_allclose(one._extra["stiffness"], one_ref._extra["stiffness"], rtol=1e-8, atol=1e-12)
    for kernel in ("auto", "numpy"):
        with pytest.raises(vnlkit.TensionError, match=r"^tensions\[0\] is -1 N; tensions must be >= 0$"):
            vnlkit.solve(m, [-1.0, 1.0], friction=0.1, kernel=kernel)
        # paper-6 with the four tendons that reach joint 7 (0, 2, 4, 6: vnlkit's crossing table) at 0 N
        six = vnlkit.load("paper-6")
        with pytest.raises(vnlkit.TensionError, match=r"^joint 7 is left with no tension: every tendon crossing it "
                                                      r"\(\[0, 2, 4, 6\]\) has zero tension, so its angle is undefined$"):
            vnlkit.solve(six, [0.0, 1.0] * 4, friction=0.1, kernel=kernel)
        for shape_bad, got in (([1.0, 1.0, 1.0], r"\(3,\)"), (1.0, r"\(\)"), ([[1.0]], r"\(1, 1\)")):
            with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to have shape \(\.\.\., 2\) \(one per "
                                                        r"tendon of paper-1\), got " + got + "$"):
                vnlkit.solve(m, shape_bad, friction=0.1, kernel=kernel)


def test_the_private_branch_solver_defaults_are_the_public_ones():
    # _friction.solve_friction's defaults (method 'auto', kernel 'auto', max_iter 60) are vnlkit.solve's: the same
    # numbers through the compiled branch, and through the numpy Newton with loads (its iteration count within 60)
    m = vnlkit.load("paper-1")
    mu = np.full(2, 0.1)
    a = _friction.solve_friction(m, [2.0, 1.0], mu)
    b = vnlkit.solve(m, [2.0, 1.0], friction=0.1)
    assert a.iterations == 0 and a.method == "friction"
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    L = vnlkit.Loads(tip_force=(0.0, 0.02, 0.0))
    c = _friction.solve_friction(m, [2.0, 1.0], mu, loads=L)
    d = vnlkit.solve(m, [2.0, 1.0], friction=0.1, loads=L, method="auto", kernel="auto", max_iter=60)
    np.testing.assert_array_equal(c.joint_angles, d.joint_angles)
    assert c.iterations == d.iterations
    with pytest.raises(ValueError, match=r"^method='recursion' is frictionless; with friction use method='auto'$"):
        _friction.solve_friction(m, [2.0, 1.0], mu, method="recursion")
    assert _friction.solve_friction(m, [2.0, 1.0], mu, loads=L, method="loaded").converged


def test_tensions_that_are_not_numbers_get_the_named_error_with_friction():
    # vnlkit._errors.as_real_array's error, as without friction (the numpy branch and solve_path said numpy's
    # "could not convert string to float" before)
    m = vnlkit.load("paper-1")
    for kernel in ("auto", "numpy"):
        with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be real numbers, got list \[1, 'x'\]$"):
            vnlkit.solve(m, [1, "x"], friction=0.1, kernel=kernel)
    for mu in (0.0, 0.1):
        with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be real numbers, got list \[\[1, 'x'\]\]$"):
            vnlkit.solve_path(m, [[1, "x"]], friction=mu)


def test_the_numpy_branch_result_fields_flags_and_batch():
    # vnlkit.solve with friction under loads (the numpy Newton on the branch, docs/model.md section 8): a (2, 2)
    # batch with a negative-tension row; every good row is its single solve (the same iterations and residual:
    # rows do not interact), the flagged row is NaN with its inputs kept; the residual (N m) is within the default
    # stopping rule's stall bound, 1e3 x 1e-13 x sum(T) x max offset; the result keeps the loads object
    m = vnlkit.load("paper-1")
    L = vnlkit.Loads(tip_force=(0.0, 0.02, 0.0))
    T = _T_BATCH.copy()
    bad = _T_BATCH_BAD
    res = vnlkit.solve(m, T, friction=0.1, loads=L)
    assert res.method == "friction" and res.loads is L and res.manipulator is m
    assert res.status.tolist() == [[0, 0], [vnlkit.Status.NEGATIVE_TENSION, 0]]
    np.testing.assert_array_equal(res.converged, ~bad)
    assert res.iterations.dtype == np.int64 and (res.iterations[~bad] > 0).all() and res.iterations[1, 0] == 0
    np.testing.assert_array_equal(res.input_tensions, T)
    np.testing.assert_array_equal(np.isnan(res.tensions).all(-1), bad)
    np.testing.assert_array_equal(np.isnan(res.residual), bad)
    off = np.max(m.tendon_offsets)
    assert (res.residual[~bad] <= 1e3 * 1e-13 * T.sum(-1)[~bad] * off).all()
    assert np.isnan(res.joint_angles[1, 0]).all() and np.isnan(res.min_eigenvalue[1, 0])
    for i in zip(*np.nonzero(~bad)):
        one = vnlkit.solve(m, T[i], friction=0.1, loads=L)
        assert one.converged is True and type(one.iterations) is int and type(one.residual) is float
        assert one.iterations == res.iterations[i] and one.residual == res.residual[i] and one.input_tensions is None
        np.testing.assert_array_equal(one.joint_angles, res.joint_angles[i])
        np.testing.assert_array_equal(one.tensions, T[i])
        assert one.min_eigenvalue == res.min_eigenvalue[i] and one.stable == res.stable[i]
    # the manipulator's own loads when none are given
    mL = m.replace(loads=L)
    own = vnlkit.solve(mL, T[0], friction=0.1)
    assert own.loads is mL.loads
    np.testing.assert_array_equal(own.joint_angles, res.joint_angles[0])
    # sliding=None: the directions of monotone loading from the *loaded* frictionless solve (straight without
    # loads at equal tensions: every length change 0, so +1 everywhere; the tip force bends it)
    dl = vnlkit.solve(m, [1.0, 1.0], loads=L).tendon_length_changes
    assert dl[0] * dl[1] < 0
    np.testing.assert_array_equal(vnlkit.solve(m, [1.0, 1.0], friction=0.1, loads=L)._extra["sliding"],
                                  np.where(dl <= 0, 1.0, -1.0))
    # the final balance is under the loads: the span tensions' moment is the load's, joint by joint
    # (the residual would be the unloaded balance's, 1e-4 N m, otherwise)
    assert abs(res.residual[0, 1]) < 1e-14


def test_the_numpy_branch_stability_is_the_compiled_ones():
    # without loads, kernel='numpy' runs the numpy Newton (iterations > 0 off the straight row) and its stability
    # (the symmetric part of the branch Jacobian's smallest eigenvalue, N m / rad) is the compiled branch's
    m = vnlkit.load("paper-1")
    T = _T_BATCH.copy()
    fast = vnlkit.solve(m, T, friction=0.1)
    ref = vnlkit.solve(m, T, friction=0.1, kernel="numpy")
    assert ref.iterations.tolist() == [[0, 4], [0, 5]] and not fast.iterations.any()
    np.testing.assert_allclose(ref.min_eigenvalue, fast.min_eigenvalue, rtol=1e-9, equal_nan=True)
    np.testing.assert_array_equal(ref.stable, fast.stable)
    assert ref.min_eigenvalue.shape == (2, 2) and ref.stable.shape == (2, 2) and ref.stable[0, 1]
    one = vnlkit.solve(m, [2.0, 1.0], friction=0.1, kernel="numpy")
    assert one.min_eigenvalue.shape == () and one.min_eigenvalue == ref.min_eigenvalue[0, 1]
    # the kernel names: 'numba' is the compiled one; anything else is refused by name
    nb = _friction.solve_friction(m, T, np.full(2, 0.1), kernel="numba")
    np.testing.assert_array_equal(nb.joint_angles, fast.joint_angles)
    with pytest.raises(ValueError, match=r"^Expected `kernel` to be one of 'auto', 'numba', 'numpy', got 'fast'$"):
        _friction.solve_friction(m, T, np.full(2, 0.1), kernel="fast")
    # a plain number for the coefficient (the private entry point checks it as vnlkit.solve does)
    plain = _friction.solve_friction(m, T, 0.1, kernel="numpy")
    assert plain._extra["friction"].shape == (2,)
    np.testing.assert_array_equal(plain._extra["friction"], [0.1, 0.1])
    np.testing.assert_array_equal(plain.joint_angles, ref.joint_angles)


def test_a_branch_newton_that_runs_out_of_iterations_is_flagged():
    # max_iter=1: the direct step from the frictionless answer and the continuation in mu (4, then 16 sub-steps,
    # one iteration each) all fail: 1 + 4 + 16 = 21 iterations; a single row raises with the residual and count,
    # a batch flags the rows NOT_CONVERGED (NaN) and keeps the bad-input row's own flag
    m = vnlkit.load("paper-1")
    L = vnlkit.Loads(tip_force=(0.0, 0.02, 0.0))
    with pytest.raises(vnlkit.SolveError, match=r"^the friction solve did not converge \(residual [1-9][0-9.]*e-0[5-8] "
                                                r"N m after 21 Newton iterations\)$"):
        vnlkit.solve(m, [2.0, 1.0], friction=0.1, loads=L, max_iter=1)
    T = np.array([[1.0, 1.0], [-1.0, 1.0], [1.0, 3.0]])
    res = vnlkit.solve(m, T, friction=0.1, loads=L, max_iter=1)
    NC = vnlkit.Status.NOT_CONVERGED
    assert res.status.tolist() == [NC, vnlkit.Status.NEGATIVE_TENSION, NC]
    assert not res.converged.any() and res.iterations.tolist() == [21, 0, 21]
    assert np.isnan(res.joint_angles).all() and np.isnan(res.residual[1])
    # a given tol (N m) stops Newton there: fewer iterations than the default's, the residual within it
    T3 = np.array([[1.0, 1.0], [2.0, 1.0], [1.0, 3.0]])  # (3 rows, 2 tendons)
    loose = vnlkit.solve(m, T3, friction=0.1, loads=L, tol=1e-6)
    tight = vnlkit.solve(m, T3, friction=0.1, loads=L)
    assert (loose.residual <= 1e-6).all() and (loose.iterations < tight.iterations).all()


def test_a_loaded_branch_past_the_contact_range_is_flagged_row_by_row():
    # one joint of flat faces (curve radius 50 mm: contact range 0.2003 rad) pushed sideways at the tip with
    # 0.52 N on both tendons: frictionless it balances inside the range (-0.1926 rad); sliding toward the actuators
    # at mu = 0.5 the friction answer bends past it (flagged, its angle kept, still converged); at 1 N it does not
    m = _flat_joint()
    L = vnlkit.Loads(tip_force=(0.0, 0.4, 0.0))
    T = [[0.52, 0.52], [1.0, 1.0]]
    assert vnlkit.solve(m, T, loads=L).status.tolist() == [0, 0]
    res = vnlkit.solve(m, T, friction=0.5, loads=L, sliding=[1.0, 1.0])
    assert res.status.tolist() == [vnlkit.Status.OUT_OF_CONTACT_RANGE, 0] and res.converged.all()
    assert abs(res.joint_angles[0, 0]) > m.contact_range[0] > abs(res.joint_angles[1, 0])


def test_the_branch_newton_takes_the_least_squares_step_on_a_singular_jacobian():
    # G = (s - 1, 2 (s - 1)), s = x0 + x1: a rank-1 Jacobian, so np.linalg.solve fails and each row takes the
    # minimum-norm (lstsq) step, equal in x0 and x1, capped at 0.2 a component: 0.2, 0.2, then 0.1 -> (0.5, 0.5)
    # in 3 iterations, exactly
    def fun(rows, p):
        s = p[:, 0] + p[:, 1]
        G = np.stack([s - 1.0, 2 * (s - 1.0)], axis=-1)
        return G, np.broadcast_to(np.array([[1.0, 1.0], [2.0, 2.0]]), (len(rows), 2, 2)).copy()

    x, ok, it, res = _friction._newton(fun, np.zeros((2, 2)), 1e-12)
    np.testing.assert_allclose(x, 0.5, rtol=0, atol=1e-15)
    assert ok.all() and it.tolist() == [3, 3] and (res <= 1e-15).all()


def test_sliding_directions_are_checked_and_broadcast_over_the_batch():
    # `sliding`: +1 / -1 per tendon, broadcast to the tensions' shape (docs/model.md section 8); the full shape,
    # one row for all, and a 3-D batch give each row its own branch -- the single solve of that row
    m = vnlkit.load("paper-1")
    T = np.array([[[1.0, 1.0], [2.0, 1.0], [1.0, 2.0]], [[1.5, 1.0], [1.0, 1.5], [2.0, 2.0]]])
    full = np.array([[[1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]], [[1.0, -1.0], [-1.0, -1.0], [1.0, 1.0]]])
    for kernel in ("auto", "numpy"):
        for s in (full, np.array([1.0, -1.0])):
            res = vnlkit.solve(m, T, friction=0.1, sliding=s, kernel=kernel)
            sb = np.broadcast_to(s, T.shape)
            np.testing.assert_array_equal(res._extra["sliding"], sb)
            for i in np.ndindex(2, 3):
                one = vnlkit.solve(m, T[i], friction=0.1, sliding=sb[i], kernel=kernel)
                np.testing.assert_allclose(res.joint_angles[i], one.joint_angles, rtol=0, atol=1e-13)
        T2 = T[0, :2]
        with pytest.raises(vnlkit.SolveError, match=r"^`sliding` must be \+1 \(toward the actuator\) or -1 \(away\) "
                                                    r"per tendon, got \[0.0, 1.0\]$"):
            vnlkit.solve(m, T2, friction=0.1, sliding=[0, 1], kernel=kernel)
        for s, got in (([1, 1, 1], r"\(3,\)"), ([[1, -1]] * 3, r"\(3, 2\)")):
            with pytest.raises(vnlkit.ShapeError, match=r"^Expected `sliding` to broadcast to the tensions' shape "
                                                        r"\(2, 2\), got " + got + "$"):
                vnlkit.solve(m, T2, friction=0.1, sliding=s, kernel=kernel)


def record_path_attempts(monkeypatch, fails=lambda i: i > 0):
    """Stand-ins for the path's compiled step and numpy Newton: each runs the real one and records the attempt
    (``compiled``, its ``start``, ``tol`` and ``max_iter``); attempt i (counted from 0 over both) is reported as
    failed where ``fails(i)`` -- by default every one after the first (step 0). Returns the records."""
    from vnlkit import _kernels_friction

    real_step, real_newton, seen = _kernels_friction.path_step, _friction._newton, []

    def path_step(m, x0, *a, **k):
        seen.append(dict(compiled=True, start=np.array(x0), tol=a[5], max_iter=a[6]))
        out = real_step(m, x0, *a, **k)
        return (out[0], False) + tuple(out[2:]) if fails(len(seen) - 1) else out

    def newton(fun, z0, tol, max_iter):
        seen.append(dict(compiled=False, start=z0[0].copy(), tol=float(np.asarray(tol)[0]), max_iter=max_iter))
        z, c, it, rr = real_newton(fun, z0, tol, max_iter=max_iter)
        return (z, np.zeros_like(c), it, rr) if fails(len(seen) - 1) else (z, c, it, rr)

    monkeypatch.setattr(_kernels_friction, "path_step", path_step)
    monkeypatch.setattr(_friction, "_newton", newton)
    return seen


def test_the_path_solver_splits_a_step_max_split_times_by_default(monkeypatch):
    # the path solver's documented defaults (vnlkit.solve_path's docstring): each attempt at a step gets 60 Newton
    # iterations, and a step is split at most 8 times. With every attempt after step 0 failing (a stand-in Newton),
    # step 1 fails 9 times, each time from the last state and from the frictionless restart (18 attempts), and
    # raises. Step 0 (equal tensions) is the straight start, taken by the first attempt.
    seen = record_path_attempts(monkeypatch)
    T = np.array([[1.0, 1.0], [2.0, 1.0]])
    with pytest.raises(vnlkit.SolveError, match=r"^solve_path: step 1 did not converge"):
        _friction.solve_path("paper-1", T, friction=0.1, kernel="numpy")
    assert [a["max_iter"] for a in seen] == [60] * (1 + 2 * 9)


def test_a_displacement_path_that_leaves_a_joint_slack_names_the_step_joint_and_tendons():
    # paper-4 on springs (2 N/mm, 0.5 N): tendons 5 and 7 paid out 2 mm and 1, 2, 3, 6 paid out too, so that at
    # step 1 every tendon crossing the distal joints 5-8 (1, 3, 5, 7) is slack; the proximal joints stay held by
    # tendons 0 and 4 (docs/model.md section 7, "Slack"). The path cannot go on: the error names the first such joint
    m = vnlkit.load("paper-4")
    m = m.replace(tendon_stiffnesses=np.full(8, 2e3), tendon_pretensions=np.full(8, 0.5))
    exact = np.array([1, -1, -1, -1, 0.3, -2.0, -0.3, -2.0]) * 1e-3
    for kernel in ("auto", "numpy"):
        with pytest.raises(vnlkit.SolveError) as err:
            vnlkit.solve_path(m, displacements=np.stack([np.zeros(8), exact / 2, exact]), friction=0.1,
                              kernel=kernel)
        assert str(err.value) == ("solve_path: at step 1 joint 5 is slack: every tendon crossing it ([1, 3, 5, 7]) "
                                  "carries 0 N, so its angle is undefined")


def path_restart_starts(monkeypatch, m, loads, **inputs):
    """A loaded numpy path whose first attempt at step 1 fails (a stand-in Newton): each attempt's start angles
    (step 0; step 1 from the last state; step 1 from the restart) and the result."""
    with monkeypatch.context() as mp:
        seen = record_path_attempts(mp, fails=lambda i: i == 1)
        res = vnlkit.solve_path(m, **inputs, friction=0.1, loads=loads, kernel="numpy")
    starts = [a["start"][:m.n_joints] for a in seen]
    assert len(starts) == 3 and res.status.tolist() == [0, 0]
    np.testing.assert_array_equal(starts[1], res.joint_angles[0])  # the last state first
    return starts, res


@pytest.mark.parametrize("kind", ["tensions", "displacements"])
def test_a_loaded_path_restarts_from_the_loaded_frictionless_shape(kind, monkeypatch):
    # the path's second attempt at a step starts from the frictionless equilibrium at the step's input, under the
    # path's loads (solve_path's docstring: "the last state, then a fresh start from the frictionless shape"),
    # for vnlkit.solve_path's tensions and springs (scripts/mutation runs this for _actuation too). A stand-in Newton
    # fails the first attempt at step 1; vnlkit.solve's or vnlkit.solve_displacements' equilibrium
    m = vnlkit.load("paper-1").replace(disk_masses=[0.003] * 10, tendon_stiffnesses=[2e3] * 2,
                                       tendon_pretensions=[1.0] * 2)
    load = vnlkit.Loads(gravity=(0.0, -9.81, 0.0))
    if kind == "tensions":
        T = np.array([[1.0, 1.0], [2.0, 1.0]])
        starts, _ = path_restart_starts(monkeypatch, m, load, tensions=T)
        want = vnlkit.solve(m, T[1], loads=load).joint_angles
        unloaded = vnlkit.solve(m, T[1], loads=vnlkit.Loads()).joint_angles
    else:
        D = np.array([[0.0, 0.0], [1e-3, 0.0]])
        starts, _ = path_restart_starts(monkeypatch, m, load, displacements=D)
        want = vnlkit.solve_displacements(m, D[1], loads=load).joint_angles
        unloaded = vnlkit.solve_displacements(m, D[1]).joint_angles
    np.testing.assert_allclose(starts[2], want, rtol=0, atol=1e-12)
    assert np.abs(want - unloaded).max() > 1e-3


@pytest.mark.parametrize("cut, n_calls", [((), 1), ((0,), 1 + 4), ((0, 2), 1 + 4 + 16), ((0, 4), 1 + 4 + 16)])
def test_the_friction_solves_continuation_takes_its_documented_sub_steps(cut, n_calls, monkeypatch):
    # vnlkit.solve's docstring (friction): Newton with max_iter (60) iterations from the frictionless answer to
    # tol = 1e-13 sum(T) max(offset) N m; where that fails, mu ramped in 4, then 16 equal sub-steps, each from the
    # last, a pass counting only if every sub-step converges. A stand-in cuts chosen Newton calls to one iteration
    # (they fail); tensions summing to 0.5 N (under 1 N: the tolerance is not floored there)
    m = vnlkit.load("paper-1")
    L = vnlkit.Loads(tip_force=(0.0, 0.002, 0.0))
    T = np.array([0.3, 0.2])
    direct = vnlkit.solve(m, T, friction=0.1, loads=L, kernel="numpy")
    real, calls = _friction._newton, []

    def newton(fun, phi0, tol, max_iter):
        calls.append(dict(tol=np.array(tol), max_iter=max_iter, phi0=phi0.copy()))
        return real(fun, phi0, tol, max_iter=1 if len(calls) - 1 in cut else max_iter)

    monkeypatch.setattr(_friction, "_newton", newton)
    res = vnlkit.solve(m, T, friction=0.1, loads=L, kernel="numpy")
    assert len(calls) == n_calls and int(res.status) == 0
    assert all(c["max_iter"] == 60 for c in calls)
    assert all(c["tol"].tolist() == [1e-13 * 0.5 * float(np.max(m.tendon_offsets))] for c in calls)
    base = vnlkit.solve(m, T, loads=L, kernel="numpy").joint_angles
    for first in [i for i in (0, 1, 5) if i < n_calls]:  # every pass starts from the frictionless answer
        np.testing.assert_array_equal(calls[first]["phi0"][0], base)
    np.testing.assert_allclose(res.joint_angles, direct.joint_angles, rtol=0, atol=1e-12)


def _scripted_branch_newton(G_at, tol, max_iter, x0=0.0):
    """_friction._newton on one unknown with J = 1 and G scripted by ``G_at`` (a dict; 100 elsewhere)."""
    def fun(rows, phi):
        G = np.array([[G_at.get(float(p[0]), 100.0)] for p in phi])
        return G, np.ones((len(phi), 1, 1))

    phi, conv, it, res = _friction._newton(fun, np.array([[x0]]), np.array([tol]), max_iter=max_iter, max_step=10.0)
    return float(phi[0, 0]), bool(conv[0]), int(it[0]), float(res[0])


@pytest.mark.parametrize("case", ["13th trial", "raise 10.5x early", "raise 4x at max_iter // 2",
                                  "raise 4x at 1 of 3", "equal residual late", "raise 5x then stuck",
                                  "equal residual early", "only a quarter", "never", "stall", "at stall x tol",
                                  "at tol"])
def test_the_branch_newtons_line_search_is_its_documented_rule(case):
    # _friction._newton's docstring: trials lam = 1, 1/4, 1/16, ... (12) until max|G| falls, or for the full step
    # in the first max_iter // 2 iterations stays below 10x; no accepted trial: stuck; the least residual visited
    # is returned, converged at <= tol, or <= 1000 tol when stuck or out of iterations. From x = 0 with G = 1 and
    # J = 1 (dx = -1), G scripted at the trial points: (G_at, tol, max_iter) -> (x, converged, iterations)
    q = 0.25
    G_at, tol, max_iter, want = {
        "13th trial": ({0.0: 1.0, -q ** 12: 0.5}, 1e-6, 5, (0.0, False, 1)),
        "raise 10.5x early": ({0.0: 1.0, -1.0: 10.5, -q: 0.5}, 1e-6, 4, (-q, False, 2)),
        "raise 4x at max_iter // 2": ({0.0: 1.0, -1.0: 0.5, -1.5: 2.0, -1.125: 0.1}, 1e-6, 2, (-1.125, False, 2)),
        "raise 4x at 1 of 3": ({0.0: 1.0, -1.0: 0.5, -1.5: 2.0, -1.125: 0.1}, 1e-6, 3, (-1.125, False, 3)),
        "equal residual late": ({0.0: 1.0, -1.0: 0.5, -1.5: 0.5, -2.0: 0.01}, 1e-6, 3, (-1.0, False, 2)),
        "raise 5x then stuck": ({0.0: 1.0, -1.0: 5.0}, 1e-6, 4, (0.0, False, 2)),
        "equal residual early": ({0.0: 1.0, -1.0: 1.0}, 1e-6, 4, (0.0, False, 2)),
        "only a quarter": ({0.0: 1.0, -q: 0.5}, 1e-6, 4, (-q, False, 2)),
        "never": ({0.0: 1.0}, 1e-6, 6, (0.0, False, 1)),
        "stall": ({0.0: 1.0}, 1.0 / 1000.5, 6, (0.0, False, 1)),
        "at stall x tol": ({0.0: 1.0}, 1e-3, 6, (0.0, True, 1)),
        "at tol": ({0.0: 1e-3}, 1e-3, 6, (0.0, True, 0)),
    }[case]
    x, conv, it, res = _scripted_branch_newton(G_at, tol, max_iter)
    assert (x, conv, it) == want and res == G_at[x]


def test_a_path_step_tries_the_compiled_and_the_numpy_solver_from_both_starts_in_order(monkeypatch):
    # solve_path (vnlkit.solve_path's docstring and the loop's comment): each attempt at a step goes from the last
    # state, then from the frictionless shape at the step's input; compiled first (no loads, equal circles), then
    # the numpy reference; every failure splits the step, at most max_split = 8 times. A given tol (N m) reaches
    # each solver as tol / scale, scale = the actuator tensions' sum x the largest tendon offset.
    m = vnlkit.load("paper-1")
    T = np.array([[1.5, 1.0], [2.0, 1.0]])
    last = vnlkit.solve_path(m, T[:1], friction=0.1, tol=1e-9).joint_angles[0]
    fresh = vnlkit.solve(m, T[1]).joint_angles
    seen = record_path_attempts(monkeypatch)
    with pytest.raises(vnlkit.SolveError, match=r"^solve_path: step 1 did not converge"):
        vnlkit.solve_path(m, T, friction=0.1, tol=1e-9)
    assert [s["compiled"] for s in seen] == [True] + [True, True, False, False] * 9
    n = m.n_joints
    for s, want in zip(seen[1:5], (last, fresh, last, fresh)):
        np.testing.assert_allclose(s["start"][:n], want, rtol=0, atol=1e-12)
        assert s["tol"] == pytest.approx(1e-9 / (3.0 * float(np.max(m.tendon_offsets))), rel=1e-15)
    assert np.abs(last - fresh).max() > 1e-3


def test_a_displacement_paths_tolerance_scale_and_slack_check_of_accepted_states_only(monkeypatch):
    # a failed attempt's state is not the step's answer: the slack check reads only accepted ones. paper-4 paid
    # out to a state whose distal joints are slack (the test above): with every attempt failing, the path splits
    # until it gives up ("did not converge"), not "joint 5 is slack"
    m = vnlkit.load("paper-4")
    m = m.replace(tendon_stiffnesses=np.full(8, 2e3), tendon_pretensions=np.full(8, 0.5))
    exact = np.array([1, -1, -1, -1, 0.3, -2.0, -0.3, -2.0]) * 1e-3
    # the scale of an elastic step: max(the actuator tensions' sum at the start state, the pretensions' sum) x the
    # largest offset; step 0 (no displacement) is straight, so the first attempt at step 1 starts there. Tendon 0
    # pulled 1 mm (3.6 N in all: below the pretensions' 4 N) or 3 mm (7.6 N: above)
    for pull in (0.0, 2e-3):
        target = exact + np.eye(8)[0] * pull
        with monkeypatch.context() as mp:
            seen = record_path_attempts(mp)
            with pytest.raises(vnlkit.SolveError, match=r"^solve_path: step 1 did not converge"):
                vnlkit.solve_path(m, displacements=np.stack([np.zeros(8), target]), friction=0.1, kernel="numpy",
                                  tol=1e-9)
        np.testing.assert_array_equal(seen[1]["start"][:m.n_joints], np.zeros(m.n_joints))
        T_act = vnlkit.elastic_tensions(m, target, np.zeros(m.n_joints)).sum()
        assert (T_act > 4.0) == (pull > 0)
        scale = max(T_act, m.tendon_pretensions.sum()) * float(np.max(m.tendon_offsets))
        assert seen[1]["tol"] == pytest.approx(1e-9 / scale, rel=1e-14)
    # tensions of a few tenths of a newton: no floor of 1 N (the scale's floor is 1e-12 N, for all-slack inputs)
    light = m.replace(tendon_pretensions=np.full(8, 0.05))
    target = np.array([1e-4, 0.0, 5e-5, 0.0, 0.0, 0.0, 0.0, 0.0])
    seen = record_path_attempts(monkeypatch)
    with pytest.raises(vnlkit.SolveError, match=r"^solve_path: step 1 did not converge"):
        vnlkit.solve_path(light, displacements=np.stack([np.zeros(8), target]), friction=0.1, kernel="numpy",
                          tol=1e-9)
    T_act = vnlkit.elastic_tensions(light, target, np.zeros(m.n_joints)).sum()
    assert T_act < 1.0
    assert seen[1]["tol"] == pytest.approx(1e-9 / (T_act * float(np.max(m.tendon_offsets))), rel=1e-14)
    # no pretension and nothing pulled: every tension is 0 (the scale's 1e-12 N floor keeps tol / scale finite);
    # the straight step 0 is solved and found slack
    monkeypatch.undo()
    loose = m.replace(tendon_pretensions=np.zeros(8))
    with pytest.raises(vnlkit.SolveError, match=r"^solve_path: at step 0 joint 1 is slack"):
        vnlkit.solve_path(loose, displacements=np.zeros((2, 8)), friction=0.1, kernel="numpy", tol=1e-9)


def test_the_friction_solves_frictionless_start_takes_the_kernel_loads_and_options_given(monkeypatch):
    # vnlkit.solve with friction starts from the frictionless equilibrium solved as asked: the same kernel, the
    # loaded solver's options (ramp_steps here), the loads given -- none when a zero Loads() overrides the file's
    from vnlkit._loads import is_zero

    real, seen = _friction.solve_frictionless, []

    def recorder(m, T, **kw):
        seen.append(kw)
        return real(m, T, **kw)

    monkeypatch.setattr(_friction, "solve_frictionless", recorder)
    m = vnlkit.load("paper-1").replace(disk_masses=[0.003] * 10)
    load = vnlkit.Loads(gravity=(0.0, -9.81, 0.0))
    vnlkit.solve(m, [2.0, 1.0], friction=0.1, loads=load, kernel="numpy", ramp_steps=3)
    assert seen[0]["kernel"] == "numpy" and seen[0]["ramp_steps"] == 3 and seen[0]["loads"] is load
    seen.clear()
    vnlkit.solve(m.replace(loads=load), [2.0, 1.0], friction=0.1, loads=vnlkit.Loads(), kernel="numpy")
    assert is_zero(seen[0]["loads"]) and seen[0]["kernel"] == "numpy"


def test_an_elastic_path_steps_jacobian_is_the_derivative_with_a_slack_tendon():
    # the path step's system on springs (docs/model.md section 8, "Displacement paths"): actuator tensions
    # max(0, k (c + dl(phi))), so a slack tendon adds nothing to the Jacobian; against central differences where no
    # capstan is at a switch and no tendon at the verge of slack (tendon 1 paid out 5 mm: slack)
    from test_friction import assert_path_system_jacobian, path_step_point

    m = vnlkit.load("paper-2")
    k = np.array([2e3, 1.5e3, 2.5e3, 1e3])
    step = _friction._PathStep(m, np.array([0.1, 0.2, 0.15, 0.05]), None, 1e-6, k)
    phi, z, ell_p, D_p = path_step_point(m)
    c = 1.0 / k + np.array([1e-3, -5e-3, 2e-3, 4e-3])
    T_act = step.actuator(c, vnlkit.span_terms(m, phi)[0])[0]
    assert T_act[1] == 0 and (T_act[[0, 2, 3]] > 0.5).all(), T_act
    assert_path_system_jacobian(step, z, c, ell_p, D_p)


def test_a_displacement_path_needs_one_taut_tendon_a_joint_and_names_the_first_slack_ones_tendons():
    # a joint is slack when no taut tendon crosses it (docs/model.md section 7): one taut tendon is enough. paper-1
    # on springs under gravity along -y, tendon 1 paid out 20 mm: slack (0 N), tendon 0 alone holds every joint
    # against gravity; the path goes on (status 0). Then a manipulator whose first segment has one joint (tendons
    # 0, 2 end on disk 1; 1, 3 cross all three joints), every tendon paid out 5 mm: joint 1 is named with the
    # tendons crossing it, not those of the next slack joint
    m = vnlkit.load("paper-1").replace(disk_masses=[0.003] * 10, tendon_stiffnesses=[2e3] * 2,
                                       tendon_pretensions=[1.0] * 2)
    res = vnlkit.solve_path(m, displacements=[[0.0, 0.0], [1e-3, -2e-2]], friction=0.1,
                            loads=vnlkit.Loads(gravity=(0.0, -9.81, 0.0)))
    assert res.status.tolist() == [0, 0] and res.tensions[1, 1] == 0.0 and res.tensions[1, 0] > 0.5
    short = vnlkit.Manipulator.from_segments([
        dict(joints=1, tendon_sets=[dict(count=2, first_angle=np.pi / 2, stiffness=2e3, pretension=1.0)]),
        dict(joints=2, tendon_sets=[dict(count=2, first_angle=np.pi / 2 + 0.3, stiffness=2e3, pretension=1.0)])])
    assert short.crossing[:, 0].all() and short.crossing[:, 1].tolist() == [False, True, False, True]
    with pytest.raises(vnlkit.SolveError) as err:
        vnlkit.solve_path(short, displacements=np.stack([np.zeros(4), np.full(4, -5e-3)]), friction=0.1)
    assert str(err.value) == ("solve_path: at step 1 joint 1 is slack: every tendon crossing it ([0, 1, 2, 3]) "
                              "carries 0 N, so its angle is undefined")
