"""Mutation survivors of ``vnlkit._inverse`` (scripts/mutation), each killed by a small check.

Expected values: messages are the module's own wording; the joint-moment balance and stiffness rows
(``a_jk = r sin(psi_jk + phi_k/2)``, ``b_jk = (r/2) cos(psi_jk + phi_k/2)``, docs/model.md) are evaluated
by hand in the test from the geometry arrays; estimated wrenches are checked against the least-squares
normal equations and the wrench that made the shape (a forward solve).
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit._inverse import moment_arms
from vnlkit._loads import generalized_forces


@pytest.fixture(scope="module")
def p1():
    return vnlkit.load("paper-1")  # 9 joints, r = 6 mm, tendons at 90 / 270 deg, d = 3.5 mm


def test_angle_and_bound_messages(p1):
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `joint_angles` to have shape \(9,\), got \(8,\)$"):
        vnlkit.tensions_for_angles(p1, np.zeros(8))
    with pytest.raises(vnlkit.ShapeError, match=r"^`joint_angles` must be finite, got \[0.0, nan, 0.0"):
        vnlkit.tensions_for_angles(p1, [0.0, np.nan] + [0.0] * 7)
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `joint_angles` to be real numbers, got str 'x'$"):
        vnlkit.tensions_for_angles(p1, "x")
    with pytest.raises(ValueError, match=r"^Expected `min_tension` >= 0, got -1$"):
        vnlkit.tensions_for_angles(p1, np.zeros(9), min_tension=-1)
    with pytest.raises(ValueError, match=r"^Expected `min_tension` >= 0, got nan$"):
        vnlkit.tensions_for_angles(p1, np.zeros(9), min_tension=np.nan)
    with pytest.raises(ValueError, match=r"^Expected `stiffness` > 0 and finite, got \[0.0\]$"):
        vnlkit.tensions_for_angles(p1, np.zeros(9), stiffness=[0.0])
    with pytest.raises(ValueError, match=r"^Expected `stiffness` > 0 and finite, got inf$"):
        vnlkit.tensions_for_angles(p1, np.zeros(9), stiffness=np.inf)


def test_moment_arms_by_hand(p1):
    phi = np.radians(np.linspace(-20, 10, 9))
    a, b = moment_arms(p1, phi)
    # tendon 0 at tau = 90 deg: y = d sin(90 deg - 0) = 3.5 mm, psi = asin(y / r); tendon 1: y = -3.5 mm
    psi = np.arcsin(np.array([0.0035, -0.0035]) / 0.006)[:, None]
    np.testing.assert_allclose(a, 0.006 * np.sin(psi + phi / 2), rtol=1e-14, atol=0)
    np.testing.assert_allclose(b, 0.003 * np.cos(psi + phi / 2), rtol=1e-14, atol=0)


def test_stiffness_rows_hold(p1):
    """With a wanted stiffness both the balance sum_j T_j a_jk = 0 and sum_j T_j b_jk = K hold (no loads)."""
    phi = np.radians(np.full(9, -15.0))
    T = vnlkit.tensions_for_angles(p1, phi, min_tension=0.1, stiffness=0.02)
    a, b = moment_arms(p1, phi)
    np.testing.assert_allclose(T @ a, 0.0, atol=1e-10)
    np.testing.assert_allclose(T @ b, 0.02, rtol=0, atol=1e-10)
    np.testing.assert_allclose(vnlkit.solve(p1, T).joint_angles, phi, atol=1e-10)


def test_unholdable_angles_message(p1):
    phi = np.radians([10.0, -10.0] * 4 + [10.0])  # one segment of two tendons: every joint bends alike
    with pytest.raises(vnlkit.InverseError) as info:
        vnlkit.tensions_for_angles(p1, phi, min_tension=0.5)
    e = info.value
    msg = str(e)
    assert msg.startswith("the tendon layout cannot hold these angles with every tension >= 0.5 N (smallest "
                          "residual of the balance ")
    near = vnlkit.solve(p1, e.tensions).joint_angles  # the nearest angles are the forward model's
    np.testing.assert_allclose(e.nearest_angles, near, rtol=0, atol=1e-12)
    assert msg.endswith(f"nearest reachable joint angles (deg): {np.round(np.degrees(near), 4).tolist()}")
    assert np.all(e.tensions >= 0.5)
    with pytest.raises(vnlkit.InverseError, match=r"^the tendon layout cannot hold these angles and stiffness "):
        vnlkit.tensions_for_angles(p1, phi, min_tension=0.5, stiffness=0.01)


def test_tip_target_messages(p1):
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `position` to be 3 finite numbers \(m\), got \[0.0, 0.1\]$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.1])
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `position` to be 3 finite numbers \(m\), got \[0.0, nan, 0.1\]$"):
        vnlkit.tensions_for_tip(p1, [0.0, np.nan, 0.1])
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `position` within 10 m of the base \(m\), got \[0.0, 0.0, 10.5\]$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.0, 10.5])
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `orientation` to have shape \(3, 3\), got \(3,\)$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.0, 0.1], orientation=np.ones(3))
    with pytest.raises(vnlkit.ShapeError, match=r"^`orientation` must be a rotation matrix$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.0, 0.1], orientation=2 * np.eye(3))
    with pytest.raises(vnlkit.ShapeError, match=r"^`orientation` must be a rotation matrix$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.0, 0.1], orientation=-np.eye(3))  # orthogonal, det -1


def test_estimate_messages_and_parts(p1):
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be 2 finite numbers >= 0, got \[1.0, -1.0\]$"):
        vnlkit.estimate_tip_force(p1, [1.0, -1.0], np.zeros(9))
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be 2 finite numbers >= 0, got \[1.0\]$"):
        vnlkit.estimate_tip_force(p1, [1.0], np.zeros(9))
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be 2 finite numbers >= 0, got \[1.0, inf\]$"):
        vnlkit.estimate_tip_force(p1, [1.0, np.inf], np.zeros(9))
    T = np.array([1.5, 0.5])
    F = np.array([0.0, 0.02, -0.01])
    phi = vnlkit.solve(p1, T, loads=vnlkit.Loads(tip_force=tuple(F))).joint_angles
    for moment in (False, True):
        est = vnlkit.estimate_tip_force(p1, T, phi, moment=moment, moment_noise=1e-3)
        J = vnlkit.tip_jacobian(p1, phi)
        A = (J if moment else J[:3]).T  # joint moments per unit wrench
        g = T @ moment_arms(p1, phi)[0]
        w = est.force if not moment else np.concatenate([est.force, est.moment])
        assert (est.moment is None) == (not moment)
        np.testing.assert_allclose(A.T @ (A @ w), A.T @ g, atol=1e-12)  # the normal equations
        np.testing.assert_allclose(A @ est.unobservable, 0.0, atol=1e-12)  # unobservable: no joint moment
        k = 6 if moment else 3
        assert est.observable.shape[0] == k and est.observable.shape[1] + est.unobservable.shape[1] == k
        np.testing.assert_allclose(est.covariance, 1e-6 * np.linalg.pinv(A.T @ A, rcond=1e-12), rtol=1e-6,
                                   atol=1e-12 * np.abs(est.covariance).max())
        assert est.residual == pytest.approx(np.abs(A @ w - g).max(), abs=1e-15)
        assert est.residual < 1e-10
    est = vnlkit.estimate_tip_force(p1, T, phi, moment=False)
    np.testing.assert_allclose(est.force @ est.observable, F @ est.observable, atol=1e-9)  # the seen part of F


def test_estimate_defaults_and_input(p1):
    T = np.array([1.0, 0.0])  # a slack tendon is a valid measurement
    phi = vnlkit.solve(p1, [1.0, 0.2]).joint_angles
    est = vnlkit.estimate_tip_force(p1, T, phi)  # defaults: a moment too, noise 1e-6 N m
    assert est.moment is not None and est.moment.shape == (3,)
    A = vnlkit.tip_jacobian(p1, phi).T
    np.testing.assert_allclose(est.covariance, 1e-12 * np.linalg.pinv(A.T @ A, rcond=1e-12), rtol=1e-6,
                               atol=1e-12 * np.abs(est.covariance).max())
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be real numbers, got str 'x'$"):
        vnlkit.estimate_tip_force(p1, "x", phi)


def test_estimate_rank_follows_rcond(p1):
    """The rank is the count of singular values of J^T above rcond times the largest (numpy's SVD in the
    test): planar paper-1, force only, has singular values ~ 0.067, 0.036 and 0 m."""
    T = np.array([1.5, 0.5])
    phi = vnlkit.solve(p1, T).joint_angles
    s = np.linalg.svd(vnlkit.tip_jacobian(p1, phi)[:3].T, compute_uv=False)
    assert s[0] < 1 and s[1] > 0.3 * s[0] and s[2] < 1e-12  # the premise of the rcond values below
    for rcond in (0.3, 0.6, 1e-9):
        est = vnlkit.estimate_tip_force(p1, T, phi, moment=False, rcond=rcond)
        r = int(np.sum(s > rcond * s[0]))
        assert est.observable.shape == (3, r) and est.unobservable.shape == (3, 3 - r), rcond


def test_estimate_with_fewer_joints_than_wrench_components():
    """Two joints, a 3-component force: at most 2 directions seen, the third (at least) unobservable."""
    m = vnlkit.Manipulator.from_segments([dict(joints=2, orientations=(0.0, np.pi / 2),
                                               tendon_sets=[dict(count=4)])])
    T = np.array([1.0, 0.5, 0.2, 0.7])
    phi = vnlkit.solve(m, T).joint_angles
    for moment, k in ((False, 3), (True, 6)):
        est = vnlkit.estimate_tip_force(m, T, phi, moment=moment)
        assert est.observable.shape == (k, 2) and est.unobservable.shape == (k, k - 2)
        basis = np.hstack([est.observable, est.unobservable])
        np.testing.assert_allclose(basis.T @ basis, np.eye(k), atol=1e-12)  # together an orthonormal basis


def test_tip_target_names_and_limits(p1):
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `position` to be real numbers, got str 'x'$"):
        vnlkit.tensions_for_tip(p1, "x")
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `orientation` to be real numbers, got str 'x'$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.0, 0.1], orientation="x")
    R = np.eye(3)
    R[0, 1] = 3e-9  # R R^T is off the identity by 3e-9 (off-diagonal): beyond the 1e-9 accepted
    with pytest.raises(vnlkit.ShapeError, match=r"^`orientation` must be a rotation matrix$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.0, 0.1], orientation=R)
    far = vnlkit.tensions_for_tip(p1, [0.0, 0.0, 10.0], starts=1)  # exactly 10 m: taken, and unreachable
    assert not far.reachable and far.position_error == pytest.approx(10.0 - 0.12, abs=0.2)


def test_orientation_tolerance_and_evaluation_count(p1, monkeypatch):
    """Planar paper-1 cannot turn its tip about z: a target turned 0.05 rad about z from a reached pose is
    reached in position (error ~ 0) but not in orientation (0.05 rad > the 1e-6 rad default tolerance); the
    first start (equal tensions: straight) does not move, the second (random) does.
    ``nfev`` counts the forward solves of the scipy path (counted here by wrapping vnlkit._solve.solve; the
    compiled path counts its own model evaluations)."""
    from scipy.spatial.transform import Rotation

    import vnlkit._solve as statics

    pose = vnlkit.solve(p1, [1.5, 0.5]).tip_pose
    target = pose[:3, :3] @ Rotation.from_rotvec([0.0, 0.0, 0.05]).as_matrix()
    calls = {"n": 0}
    real = statics.solve

    def counting(*a, **k):
        calls["n"] += 1
        return real(*a, **k)

    monkeypatch.setattr(statics, "solve", counting)
    sol = vnlkit.tensions_for_tip(p1, pose[:3, 3], orientation=target, starts=2, kernel="numpy")
    assert sol.position_error < 1e-9 and sol.orientation_error == pytest.approx(0.05, abs=1e-9)
    assert not sol.reachable
    assert sol.nfev == calls["n"] > 1
    assert vnlkit.tensions_for_tip(p1, pose[:3, 3], orientation=target, starts=2, orientation_tol=0.06).reachable


def test_a_tension_cap_below_the_first_guess(p1):
    """max_tension 0.8 N, below the first start's 1 N: starts are clipped into the bounds (scipy refuses
    an infeasible start) and the answer respects the cap; the target comes from a forward solve at (0.8, 0.3) N."""
    target = vnlkit.solve(p1, [0.8, 0.3]).tip_pose[:3, 3]
    sol = vnlkit.tensions_for_tip(p1, target, min_tension=0.1, max_tension=0.8, starts=3)
    assert np.all(sol.tensions <= 0.8 + 1e-12) and np.all(sol.tensions >= 0.1 - 1e-12)
    assert sol.reachable and sol.position_error < 1e-7


def test_tip_tensions_are_the_smallest_that_keep_the_shape(p1):
    """Without loads the shape depends on tension ratios only: the answer is scaled so its smallest tension is
    min_tension (and with min_tension 0 it is not scaled to nothing)."""
    target = vnlkit.solve(p1, [1.5, 0.5]).tip_pose[:3, 3]
    for lo in (0.1,):
        sol = vnlkit.tensions_for_tip(p1, target, min_tension=lo)
        assert sol.tensions.min() == pytest.approx(lo, rel=1e-12) and sol.reachable
        assert sol.tensions[0] / sol.tensions[1] == pytest.approx(3.0, rel=1e-6)  # the ratio that made the target
        assert sol.orientation_error == 0.0  # none asked
    sol = vnlkit.tensions_for_tip(p1, target, min_tension=0.0)
    assert sol.reachable and sol.tensions.max() > 0


def test_no_start_converged(p1, monkeypatch):
    import vnlkit._solve as statics

    def failing(*a, **k):
        raise vnlkit.SolveError("no equilibrium")

    monkeypatch.setattr(statics, "solve", failing)
    with pytest.raises(vnlkit.SolveError, match=r"^tensions_for_tip: no start converged$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.01, 0.11], starts=2, kernel="numpy")  # the scipy path


def test_starts_as_documented(p1, monkeypatch):
    """The docstring's search: scipy's least_squares, trust-region reflective, with the analytic Jacobian,
    from ``starts`` starting points -- equal tensions max(1, 2 min_tension) first, then that times
    uniform(0.5, 3) draws of numpy's default_rng(seed) -- clipped into [min_tension, max_tension]."""
    from types import SimpleNamespace

    from scipy import optimize

    seen = []

    def spy(fun, x0, **kw):  # records the start; "fits" nothing (cost 1: never reached, so every start runs)
        seen.append((np.array(x0), kw))
        return SimpleNamespace(x=np.array(x0), cost=1.0)

    monkeypatch.setattr(optimize, "least_squares", spy)
    target = [0.0, 0.05, 0.1]
    for lo, base, seed in ((0.1, 1.0, 0), (2.0, 4.0, 5)):
        seen.clear()
        vnlkit.tensions_for_tip(p1, target, min_tension=lo, starts=3, seed=seed, kernel="numpy")  # scipy's path
        assert len(seen) == 3
        rng = np.random.default_rng(seed)
        np.testing.assert_array_equal(seen[0][0], [base, base])
        for x0, _ in seen[1:]:
            np.testing.assert_array_equal(x0, np.maximum(base * rng.uniform(0.5, 3.0, 2), lo))
        for _, kw in seen:
            assert kw["method"] == "trf" and callable(kw["jac"]) and kw["bounds"][0].tolist() == [lo, lo]
    seen.clear()
    vnlkit.tensions_for_tip(p1, target, starts=1, kernel="numpy")
    assert len(seen) == 1
    seen.clear()
    vnlkit.tensions_for_tip(p1, target, kernel="numpy")  # the default: 12 starts
    assert len(seen) == 12 and seen[1][0].tolist() == (np.random.default_rng(0).uniform(0.5, 3.0, 2)).tolist()


def test_a_failing_start_is_skipped(p1, monkeypatch):
    import vnlkit._solve as statics

    calls = {"n": 0}
    real = statics.solve

    def first_fails(*a, **k):
        calls["n"] += 1
        if calls["n"] == 1:
            raise vnlkit.SolveError("no equilibrium")
        return real(*a, **k)

    target = vnlkit.solve(p1, [1.5, 0.5]).tip_pose[:3, 3]
    monkeypatch.setattr(statics, "solve", first_fails)
    # scipy's search (the compiled one runs its own forward model, not vnlkit.solve): the first start's solve
    # fails at once; a later start reaches the target
    sol = vnlkit.tensions_for_tip(p1, target, kernel="numpy")
    assert sol.reachable and calls["n"] > 2


def _least_norm_by_enumeration(A, rhs, lo):
    """min ||T|| subject to A T = rhs, T >= lo, by trying every set of tendons held at lo (2^m small least-squares
    problems): the optimum's free tensions are the least-norm solution of the balance with the others at lo."""
    import itertools

    best = None
    for mask in itertools.product([False, True], repeat=A.shape[1]):
        S = np.array(mask)
        x = np.where(S, lo, 0.0)
        if (~S).any():
            x[~S] = np.linalg.lstsq(A[:, ~S], rhs - A[:, S] @ x[S], rcond=None)[0]
        if np.abs(A @ x - rhs).max() <= 1e-12 and np.all(x >= lo - 1e-12) and (best is None or x @ x < best @ best):
            best = x
    return best


@pytest.mark.parametrize("loaded", [False, True], ids=["no loads", "gravity"])
def test_least_norm_against_enumeration(loaded):
    """paper-6 (two segments, eight tendons) at angles it reaches: the tensions are the least-norm ones >= 0.1 N
    that hold them (agreement measured 4e-15 N)."""
    from vnlkit._loads import generalized_forces

    m = vnlkit.load("paper-6")
    loads = vnlkit.Loads(gravity=(0.0, -9.81, 0.0)) if loaded else None
    m = m.replace(disk_masses=[0.002] * 10) if loaded else m
    T0 = np.array([1.0, 0.3, 0.8, 0.2, 0.5, 0.9, 0.4, 0.6])
    phi = vnlkit.solve(m, T0, loads=loads if loaded else vnlkit.Loads()).joint_angles
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.1, loads=loads)
    A = moment_arms(m, phi)[0].T
    rhs = generalized_forces(m, loads, phi, jacobian=False)[0] if loaded else np.zeros(m.n_joints)
    np.testing.assert_allclose(T, _least_norm_by_enumeration(A, rhs, 0.1), rtol=0, atol=1e-11)


def test_defaults_and_the_nearest_tensions_are_the_bounded_fit(p1):
    phi = np.radians(np.full(9, -12.0))
    assert vnlkit.tensions_for_angles(p1, phi).min() == pytest.approx(0.1, rel=1e-9)  # default min_tension 0.1 N
    # without loads the balance A^T T = 0 is homogeneous: with min_tension 0 its least-norm solution is T = 0,
    # which holds no joint (no contact force, any angle balances): refused, naming the joints
    with pytest.raises(vnlkit.InverseError, match=r"joint\(s\) \[1, 2, 3, 4, 5, 6, 7, 8, 9\] carries 0 N") as info:
        vnlkit.tensions_for_angles(p1, phi, min_tension=0.0)
    np.testing.assert_array_equal(info.value.tensions, 0.0)
    # with a load to balance, 0 N is allowed as a bound: the shape the forward loaded solve gives for tensions
    # (1.0, 0.3) N under a tip force is held by those tensions again (the balance is inhomogeneous; paper-1's two
    # tendons are independent in it, so the answer is unique)
    loads = vnlkit.Loads(tip_force=(0.0, 0.01, 0.0))
    held = vnlkit.solve(p1, [1.0, 0.3], loads=loads).joint_angles
    T1 = vnlkit.tensions_for_angles(p1, held, min_tension=0.0, loads=loads)
    np.testing.assert_allclose(T1, [1.0, 0.3], rtol=0, atol=1e-12)  # 2e-14 N measured
    Q = generalized_forces(p1, loads, held, jacobian=False)[0]
    np.testing.assert_allclose(moment_arms(p1, held)[0].T @ T1, Q, rtol=0, atol=1e-10)
    bad = np.radians([10.0, -10.0] * 4 + [10.0])
    with pytest.raises(vnlkit.InverseError) as info:
        vnlkit.tensions_for_angles(p1, bad, min_tension=0.5)
    Tn = info.value.tensions
    A = moment_arms(p1, bad)[0].T / 0.006  # the balance per newton, scaled by r (as the fit is)
    g = A.T @ (A @ Tn)  # gradient of |A T|^2 / 2: zero on free tensions, >= 0 on those at the bound (KKT)
    free = Tn > 0.5 + 1e-9
    assert np.all(Tn >= 0.5 - 1e-12) and np.all(np.abs(g[free]) < 1e-9) and np.all(g[~free] > -1e-9)
    resid = float(info.value.args[0].split("smallest residual of the balance ")[1].split(")")[0])
    assert resid == pytest.approx(np.abs(A @ Tn).max() * 0.006, rel=1e-2)  # printed to 3 digits


def test_moment_arms_on_general_faces_are_length_rates():
    """a_jk = d l_j / d phi_k and b_jk = d a_jk / d phi_k (docs/model.md), by central differences of
    tendon_length_changes, on unequal circles (the general-face path)."""
    from vnlkit._faces import Circle

    m = vnlkit.Manipulator(disk_lengths=[0.014] * 3, disk_radii=[0.005] * 3, curve_radii=None,
                           joint_orientations=[0.0, np.pi / 2],
                           faces=[(Circle(0.006), Circle(0.009)), (Circle(0.0065), Circle(0.007))],
                           tendon_angles=[0.0, np.pi / 2, np.pi, 3 * np.pi / 2], tendon_offsets=[0.003] * 4,
                           tendon_end_disks=[1, 2, 2, 2])
    phi, h = np.array([0.3, -0.2]), 1e-6
    a, b = moment_arms(m, phi)
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        lp, lm = vnlkit.tendon_length_changes(m, phi + e), vnlkit.tendon_length_changes(m, phi - e)
        np.testing.assert_allclose(a[:, k], (lp - lm) / (2 * h), rtol=0, atol=1e-10)
        ap, am = moment_arms(m, phi + e)[0][:, k], moment_arms(m, phi - e)[0][:, k]
        np.testing.assert_allclose(b[:, k], (ap - am) / (2 * h), rtol=0, atol=1e-9)
    assert np.all(a[~m.crossing] == 0) and np.all(b[~m.crossing] == 0)  # tendon 0 ends below joint 2


def test_the_tolerance_is_the_unscaled_misfit_of_the_balance(p1):
    """``tol`` is the largest misfit accepted, in N m, whatever the internal row scaling.  paper-1 at -20 deg with
    joint 5 bent 1e-12 rad more: every joint's balance wants the same tension ratio, and joint 5's differs by
    ~1e-12 (below the row-space rank threshold), so the least-norm tensions (the lower tendon at its bound, the
    other at the ratio -a_1/a_0 from a_jk = r sin(psi_j + phi/2), by hand) leave a misfit of ~3e-14 N m:
    accepted by the default 1e-10 and by tol=1e-13, refused by tol=1e-14."""
    phi = np.radians(np.full(9, -20.0))
    phi[4] += 1e-12
    a = moment_arms(p1, phi)[0]
    psi = np.arcsin(np.array([0.0035, -0.0035]) / 0.006)
    arm = 0.006 * np.sin(psi + np.radians(-20.0) / 2)  # the unperturbed joints' moment arms
    for tol in (1e-10, 1e-13):
        T = vnlkit.tensions_for_angles(p1, phi, min_tension=5.0, tol=tol)
        np.testing.assert_allclose(T, [5.0 * -arm[1] / arm[0], 5.0], rtol=1e-9, atol=0)
        misfit = np.abs(a.T @ T).max()
        assert 1e-14 < misfit <= 1e-13  # measured 2.9e-14 N m
    with pytest.raises(vnlkit.InverseError, match="smallest residual of the balance "):
        vnlkit.tensions_for_angles(p1, phi, min_tension=5.0, tol=1e-14)


def test_tip_argument_messages(p1):
    # the module's own wording; a rotation whose determinant rounds below 1 (Rodrigues' formula in floating
    # point: det - 1 = -3.3e-16) is a rotation; kernel "numba" is a documented choice
    from scipy.spatial.transform import Rotation

    target = vnlkit.solve(p1, [1.5, 0.5]).tip_pose
    with pytest.raises(ValueError, match=r"^Expected `kernel` to be one of 'auto', 'numba', 'numpy', got 'x'$"):
        vnlkit.tensions_for_tip(p1, target[:3, 3], kernel="x")
    for bad in (-1.0, np.inf):
        with pytest.raises(ValueError, match=rf"^Expected `min_tension` >= 0 and finite, got {bad}$"):
            vnlkit.tensions_for_tip(p1, target[:3, 3], min_tension=bad)
    with pytest.raises(ValueError, match=r"^Expected `max_tension` > `min_tension` \(0.5 N\), got 0.5$"):
        vnlkit.tensions_for_tip(p1, target[:3, 3], min_tension=0.5, max_tension=0.5)
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `initial` to be 2 finite tensions \(N\), got \[1.0\]$"):
        vnlkit.tensions_for_tip(p1, target[:3, 3], initial=[1.0])
    with pytest.raises(vnlkit.ShapeError,
                       match=r"^Expected `initial` to be 2 finite tensions \(N\), got \[1.0, nan\]$"):
        vnlkit.tensions_for_tip(p1, target[:3, 3], initial=[1.0, np.nan])
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `initial` to be real numbers, got list \['a', 1.0\]$"):
        vnlkit.tensions_for_tip(p1, target[:3, 3], initial=["a", 1.0])
    R = Rotation.from_rotvec([0.3, 0.2, 0.1]).as_matrix()
    assert np.linalg.det(R) < 1.0
    vnlkit.tensions_for_tip(p1, target[:3, 3], orientation=R, starts=1, orientation_tol=10.0, position_tol=1.0)
    assert vnlkit.tensions_for_tip(p1, target[:3, 3], kernel="numba").reachable


def test_warm_start_and_count_on_the_compiled_path(p1, monkeypatch):
    """The docstring: ``initial`` (a solution or tensions) is tried first, clipped into the bounds, with little
    damping (a warm start); the other starts follow only if it does not reach, each clipped into the bounds;
    ``nfev`` counts the model evaluations the compiled solver reports, plus the final forward solve; the
    orientation target is passed on, and its error reported.  Recorded by wrapping vnlkit._kernels.tip_inverse."""
    import vnlkit._kernels as kernels

    real = kernels.tip_inverse
    seen = []
    fail_first = {"on": False}

    def spy(m, x0, lo, hi, p, R, length, rescale, stop, lam0=1e-3):
        out = real(m, x0, lo, hi, p, R, length, rescale, stop, lam0=lam0)
        seen.append(dict(x0=np.array(x0), lam0=lam0, R=R, nfev=out[2]))
        if fail_first["on"] and len(seen) == 1:
            out = out[:5] + (1,)  # report the warm start as failed: the search goes on
        return out

    monkeypatch.setattr(kernels, "tip_inverse", spy)
    target = vnlkit.solve(p1, [1.5, 0.5]).tip_pose[:3, 3]
    cold = vnlkit.tensions_for_tip(p1, target)
    assert cold.nfev == sum(s["nfev"] for s in seen) + 1 and cold.reachable
    cold_lam0 = seen[0]["lam0"]
    for initial in (cold, cold.tensions):
        seen.clear()
        warm = vnlkit.tensions_for_tip(p1, target, initial=initial)
        assert len(seen) == 1 and warm.reachable  # reached from the warm start alone
        np.testing.assert_array_equal(seen[0]["x0"], cold.tensions)
        assert seen[0]["lam0"] < cold_lam0
        assert warm.nfev == seen[0]["nfev"] + 1
    seen.clear()
    fail_first["on"] = True
    vnlkit.tensions_for_tip(p1, target, initial=[5.0, 0.01], min_tension=0.1, max_tension=1.5, starts=4)
    np.testing.assert_array_equal(seen[0]["x0"], [1.5, 0.1])  # clipped into [min_tension, max_tension]
    assert len(seen) >= 2 and all(s["lam0"] == cold_lam0 for s in seen[1:])
    assert all(np.all((s["x0"] >= 0.1) & (s["x0"] <= 1.5)) for s in seen)
    fail_first["on"] = False
    # an orientation target reaches the kernel; planar paper-1 cannot turn about z: the error is reported
    from scipy.spatial.transform import Rotation

    pose = vnlkit.solve(p1, [1.5, 0.5]).tip_pose
    turned = pose[:3, :3] @ Rotation.from_rotvec([0.0, 0.0, 0.05]).as_matrix()
    seen.clear()
    sol = vnlkit.tensions_for_tip(p1, pose[:3, 3], orientation=turned, starts=2)
    assert all(s["R"] is not None and np.array_equal(s["R"], turned) for s in seen)
    assert sol.orientation_error == pytest.approx(0.05, abs=1e-6) and not sol.reachable


def test_no_start_converged_on_the_compiled_path(p1, monkeypatch):
    import vnlkit._kernels as kernels

    real = kernels.tip_inverse
    monkeypatch.setattr(kernels, "tip_inverse", lambda *a, **k: real(*a, **k)[:5] + (1,))  # every start fails
    with pytest.raises(vnlkit.SolveError, match=r"^tensions_for_tip: no start converged$"):
        vnlkit.tensions_for_tip(p1, [0.0, 0.01, 0.11], starts=2)


def test_scipy_path_result_is_the_smallest_tensions_and_their_shape(p1):
    """kernel="numpy": the answer is scaled so its smallest tension is min_tension (the shape depends on tension
    ratios only), not scaled with min_tension 0; its joint angles and pose are the forward solve's."""
    target = vnlkit.solve(p1, [1.5, 0.5]).tip_pose[:3, 3]
    for lo in (0.5, 0.0):
        sol = vnlkit.tensions_for_tip(p1, target, min_tension=lo, kernel="numpy")
        assert sol.reachable and sol.tensions.max() > 0
        if lo:
            assert sol.tensions.min() == pytest.approx(lo, rel=1e-12, abs=0)
        res = vnlkit.solve(p1, sol.tensions)
        np.testing.assert_array_equal(sol.joint_angles, res.joint_angles)
        np.testing.assert_array_equal(sol.tip_pose, res.tip_pose)


def test_tensions_for_angles_on_general_faces():
    """Unequal circles (the general-face path, rows scaled by the disk radius): the angles that tensions make
    (a forward solve) are held by the tensions found, the balance sum_j T_j a_jk = 0 to 1e-10 N m."""
    from vnlkit._faces import Circle

    m = vnlkit.Manipulator(disk_lengths=[0.014] * 3, disk_radii=[0.005] * 3, curve_radii=None,
                           joint_orientations=[0.0, np.pi / 2],
                           faces=[(Circle(0.006), Circle(0.009)), (Circle(0.0065), Circle(0.007))],
                           tendon_angles=[0.0, np.pi / 2, np.pi, 3 * np.pi / 2], tendon_offsets=[0.003] * 4,
                           tendon_end_disks=[2, 2, 2, 2])
    phi = vnlkit.solve(m, [1.0, 0.4, 0.3, 0.6]).joint_angles
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.2)
    assert T.min() >= 0.2 - 1e-12
    np.testing.assert_allclose(moment_arms(m, phi)[0].T @ T, 0.0, rtol=0, atol=1e-10)


def test_a_target_within_tol_of_holdable_is_held_whatever_the_rank_threshold(p1):
    """paper-1 at -20 deg with joint 5 bent 1e-11 rad more: its balance keeps a singular value of 5e-12 (above the
    1e-12 rank threshold), and demanding that direction exactly made it infeasible, though the -20 deg tensions
    hold it to 6e-14 N m, far inside tol = 1e-10 N m. Held now, with the same tensions; 1e-6 rad off is not."""
    phi = np.radians(np.full(9, -20.0))
    T_ref = vnlkit.tensions_for_angles(p1, phi, min_tension=0.5)
    near = phi.copy()
    near[4] += 1e-11
    T = vnlkit.tensions_for_angles(p1, near, min_tension=0.5)
    np.testing.assert_allclose(T, T_ref, rtol=0, atol=1e-9)
    assert np.abs(moment_arms(p1, near)[0].T @ T).max() <= 1e-10
    far = phi.copy()
    far[4] += 1e-6
    with pytest.raises(vnlkit.InverseError, match="cannot hold these angles"):
        vnlkit.tensions_for_angles(p1, far, min_tension=0.5)


def test_the_files_loads_apply_unless_overridden_by_no_loads(p1):
    """A manipulator carrying `[loads]` (here a tip force) is inverted under them when `loads` is not given, and
    without them when `loads=vnlkit.Loads()` is given: the expected answers are the same calls on the load-free
    manipulator with the loads passed explicitly, or not at all."""
    L = vnlkit.Loads(tip_force=(0.0, 0.01, 0.0))
    m = p1.replace(loads=L)
    held = vnlkit.solve(p1, [1.0, 0.3], loads=L).joint_angles
    np.testing.assert_array_equal(vnlkit.tensions_for_angles(m, held, min_tension=0.0),
                                  vnlkit.tensions_for_angles(p1, held, min_tension=0.0, loads=L))
    target = vnlkit.solve(p1, [1.5, 0.5]).tip_pose[:3, 3]
    for kernel in ("auto", "numpy"):
        got = vnlkit.tensions_for_tip(m, target, loads=vnlkit.Loads(), kernel=kernel)
        ref = vnlkit.tensions_for_tip(p1, target, kernel=kernel)
        np.testing.assert_allclose(got.tensions, ref.tensions, rtol=1e-9, atol=0)
        np.testing.assert_allclose(got.tip_pose, ref.tip_pose, rtol=0, atol=1e-12)
        # the pose reported is the forward model's without loads for those tensions
        np.testing.assert_allclose(got.tip_pose, vnlkit.solve(p1, got.tensions).tip_pose, rtol=0, atol=1e-12)


def test_nearest_tensions_under_a_load_are_the_bounded_fit_and_the_reported_residual_is_theirs(p1):
    """An unreachable loaded target: the error's tensions minimise |A T - Q| over T >= min_tension (checked by the
    KKT conditions of that problem: the gradient A^T (A T - Q) is zero on the free tensions and >= 0 on those at
    the bound), and the residual the message reports is max |A T - Q| of those tensions (recomputed here)."""
    import re

    L = vnlkit.Loads(tip_force=(0.0, 0.01, 0.0))
    bad = np.radians([10.0, -10.0] * 4 + [10.0])
    with pytest.raises(vnlkit.InverseError) as info:
        vnlkit.tensions_for_angles(p1, bad, min_tension=0.2, loads=L)
    Tn = info.value.tensions
    A = moment_arms(p1, bad)[0].T
    Q = generalized_forces(p1, L, bad, jacobian=False)[0]
    g = A.T @ (A @ Tn - Q)
    free = Tn > 0.2 + 1e-9
    assert free.any()  # the load makes the fit leave the bound: the check is not vacuous
    np.testing.assert_allclose(g[free], 0.0, atol=1e-10 * np.abs(A.T @ Q).max())
    assert np.all(g[~free] >= -1e-10 * np.abs(A.T @ Q).max())
    reported = float(re.search(r"smallest residual of the balance ([0-9.e+-]+)\)", str(info.value)).group(1))
    assert reported == pytest.approx(np.abs(A @ Tn - Q).max(), rel=5e-3)  # printed to 3 significant digits
    # the nearest reachable angles are the forward model's under the same load for those tensions
    np.testing.assert_allclose(info.value.nearest_angles, vnlkit.solve(p1, Tn, loads=L).joint_angles, rtol=0, atol=1e-12)
    # and with the file's load overridden by no loads, the load-free forward model's
    with pytest.raises(vnlkit.InverseError) as info:
        vnlkit.tensions_for_angles(p1.replace(loads=L), bad, min_tension=0.2, loads=vnlkit.Loads())
    Tn = info.value.tensions
    np.testing.assert_allclose(info.value.nearest_angles, vnlkit.solve(p1, Tn).joint_angles, rtol=0, atol=1e-12)
    assert np.abs(info.value.nearest_angles - vnlkit.solve(p1, Tn, loads=L).joint_angles).max() > 1e-3


def test_the_inverse_solvers_raise_no_warnings(p1):
    """Every option the inverses hand to scipy is one it knows (an unknown one only warns, `OptimizeWarning`, and
    is ignored: a misspelt `ftol` would silently fall back to scipy's default); no other warning either."""
    import warnings

    L = vnlkit.Loads(tip_force=(0.0, 0.01, 0.0))
    held = vnlkit.solve(p1, [1.0, 0.3], loads=L).joint_angles
    target = vnlkit.solve(p1, [1.5, 0.5]).tip_pose
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        vnlkit.tensions_for_angles(p1, np.radians(np.full(9, -12.0)), min_tension=0.5)
        vnlkit.tensions_for_angles(p1, held, min_tension=0.0, loads=L)
        vnlkit.tensions_for_angles(p1, np.radians(np.full(9, -12.0)), stiffness=0.02)
        with pytest.raises(vnlkit.InverseError):
            vnlkit.tensions_for_angles(p1, np.radians([10.0, -10.0] * 4 + [10.0]), min_tension=0.2, loads=L)
        vnlkit.tensions_for_tip(p1, target[:3, 3], kernel="numpy")
        vnlkit.tensions_for_tip(p1, target[:3, 3], orientation=target[:3, :3], kernel="numpy", starts=1)
        vnlkit.estimate_tip_force(p1, [1.0, 0.3], held)


def test_reachable_tip_targets_are_met_to_the_inner_solves_tolerance():
    """The compiled tip solver runs each start to 1e-3 x `good` = 1e-3 x 0.1 x position_tol (1e-11 m at the
    default 1e-7 m) and stops at the first start within `good`: targets made by the forward model are met to
    1e-11 m (measured: at most 3e-13 m on these), not merely to position_tol."""
    cases = [("paper-1", [1.5, 0.5], False), ("paper-1", [1.5, 0.5], True), ("paper-1", [1.0, 1.2], True)]
    cases += [("paper-6", np.random.default_rng(s).uniform(0.2, 2.0, 8), False) for s in range(3)]
    for name, T0, oriented in cases:
        m = vnlkit.load(name)
        tp = vnlkit.solve(m, T0).tip_pose
        sol = vnlkit.tensions_for_tip(m, tp[:3, 3], orientation=tp[:3, :3] if oriented else None)
        assert sol.reachable and sol.position_error <= 1e-11, (name, T0, sol.position_error)


def _one_tendon():
    """Three joints bent by a single tendon (at +y): a tip moment about -x bends it the other way."""
    return vnlkit.Manipulator.from_segments([dict(joints=3, tendon_sets=[dict(count=1, first_angle=np.pi / 2)])])


def test_a_start_whose_own_shape_is_flagged_is_skipped(monkeypatch):
    # a one-tendon manipulator under a tip moment of -2 mN m about x: at 0.55 N the tendon cannot keep the joints
    # inside their contact range (the forward solve flags the row: NaN), at 2 N it holds them. A warm start at
    # 0.55 N is skipped (scipy's least_squares refuses a start whose residual is NaN), and the next start, equal
    # tensions of 1 N, reaches the shape made by 2 N: the one tension that makes it (one tendon: no smaller set)
    from scipy import optimize

    m = _one_tendon()
    load = vnlkit.Loads(tip_moment=[-0.002, 0.0, 0.0])
    assert int(vnlkit.solve(m, [0.55], loads=load).status) == vnlkit.Status.OUT_OF_CONTACT_RANGE
    target = vnlkit.solve(m, [2.0], loads=load).tip_pose[:3, 3]
    real, starts = optimize.least_squares, []

    def spy(fun, x0, **kw):
        starts.append(np.array(x0))
        return real(fun, x0, **kw)

    monkeypatch.setattr(optimize, "least_squares", spy)
    sol = vnlkit.tensions_for_tip(m, target, loads=load, initial=[0.55])
    assert sol.reachable and sol.position_error < 1e-9
    np.testing.assert_allclose(sol.tensions, [2.0], rtol=1e-9)
    assert [s.tolist() for s in starts] == [[1.0]]


def test_the_tip_searchs_jacobian_is_the_derivative_of_its_residual_under_loads(monkeypatch):
    # scipy's search is given the analytic Jacobian: the tip's rows of J_tip dphi/dT with dphi/dT = -K^-1 A^T (K
    # the loaded stiffness matrix: gravity and a tip force change it by 5e-3 N m/rad here). Taken from the call it
    # is handed and checked against central differences (h = 1e-6 N) of the residual it is handed, at tensions
    # whose tip orientation is the target's (where the rotation vector's derivative is the angular velocity's
    # exactly; away from it the search's small-angle Jacobian is a first-order approximation). Achieved: 3.6e-11
    # on entries up to 0.13 m/N.
    from scipy import optimize

    m = vnlkit.load("paper-6").replace(disk_masses=[0.002] * 10)
    load = vnlkit.Loads(gravity=(0.0, -9.81, 0.0), tip_force=[0.01, 0.0, -0.02])
    T = np.array([1.0, 0.3, 0.8, 0.2, 0.5, 0.9, 0.4, 0.6]) * 1.3
    pose = vnlkit.solve(m, T, loads=load).tip_pose
    handed = []

    def spy(fun, x0, jac=None, **kw):
        handed.append((fun, jac))
        raise vnlkit.SolveError("stop")  # the search itself is not needed: every start is then skipped

    monkeypatch.setattr(optimize, "least_squares", spy)
    with pytest.raises(vnlkit.SolveError, match="no start converged"):
        vnlkit.tensions_for_tip(m, pose[:3, 3] + [0.001, 0.0, 0.0], orientation=pose[:3, :3], loads=load, starts=1)
    fun, jac = handed[0]
    np.testing.assert_allclose(fun(T), [-0.001, 0, 0, 0, 0, 0], rtol=0, atol=1e-15)
    h = 1e-6
    fd = np.stack([(fun(T + h * e) - fun(T - h * e)) / (2 * h) for e in np.eye(m.n_tendons)], axis=1)
    np.testing.assert_allclose(jac(T), fd, rtol=0, atol=1e-9)


def test_scipys_search_settings_stop_rule_and_best_fit_are_the_documented_ones(p1, monkeypatch):
    # tensions_for_tip's Notes: least_squares(trf, x_scale="jac", xtol = ftol = gtol = 1e-15, max_nfev = 200) from
    # each start; the fit of least cost is kept (the first of equal ones); the search stops at the first fit whose
    # residual norm sqrt(2 cost) is below 0.1 position_tol. A stand-in least_squares hands back chosen fits.
    from types import SimpleNamespace

    from scipy import optimize

    tol = 1e-7
    fits, seen = [], []

    def stand_in(fun, x0, **kw):
        seen.append(kw)
        return fits[len(seen) - 1]

    monkeypatch.setattr(optimize, "least_squares", stand_in)

    def fit(x, norm):  # a fit at tensions x whose residual norm is `norm` x tol
        return SimpleNamespace(x=np.array(x), cost=0.5 * (norm * tol) ** 2)

    target = vnlkit.solve(p1, [1.5, 0.5]).tip_pose[:3, 3]
    fits[:] = [fit([1.0, 2.0], 0.5), fit([1.0, 3.0], 0.099), fit([1.0, 4.0], 0.0)]
    sol = vnlkit.tensions_for_tip(p1, target, position_tol=tol, starts=3, kernel="numpy")
    assert len(seen) == 2  # 0.5 tol goes on, 0.099 tol stops
    np.testing.assert_allclose(sol.tensions, [0.1, 0.3], rtol=1e-15)  # the kept fit, scaled to min_tension
    for kw in seen:
        assert {k: kw[k] for k in ("method", "x_scale", "xtol", "ftol", "gtol", "max_nfev")} == dict(
            method="trf", x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    seen.clear()
    fits[:] = [fit([1.0, 2.0], 0.3), fit([1.0, 5.0], 0.3), fit([1.0, 4.0], 0.11)]
    sol = vnlkit.tensions_for_tip(p1, target, position_tol=tol, starts=3, kernel="numpy")
    assert len(seen) == 3  # none below 0.1 tol: every start runs; the first of the two equal best fits is kept
    np.testing.assert_allclose(sol.tensions, [0.1, 0.4], rtol=1e-15)
    seen.clear()
    fits[:] = [fit([1.0, 2.0], 0.3), fit([1.0, 5.0], 0.3), fit([1.0, 4.0], 0.5)]
    sol = vnlkit.tensions_for_tip(p1, target, position_tol=tol, starts=3, kernel="numpy")
    np.testing.assert_allclose(sol.tensions, [0.1, 0.2], rtol=1e-15)


def test_the_compiled_searchs_damping_and_stop_rule_are_the_documented_ones(p1, monkeypatch):
    # tensions_for_tip's Notes: each compiled Levenberg-Marquardt run starts with damping 1e-3 (1e-6 from
    # `initial`) and runs to 1e-3 g; the search stops at the first start whose residual is at most
    # g = 0.1 min(position_tol, L orientation_tol) (0.1 position_tol without an orientation), L the straight length.
    # A stand-in kernel records its arguments and hands back the real kernel's answer with a chosen residual.
    import vnlkit._kernels as kernels

    real = kernels.tip_inverse
    seen, residuals = [], []

    def stand_in(m, x0, lo, hi, p, R, length, rescale, stop, lam0=1e-3):
        out = real(m, x0, lo, hi, p, R, length, rescale, stop, lam0=lam0)
        seen.append(dict(stop=stop, lam0=lam0, length=length))
        return (out[0], residuals[len(seen) - 1]) + tuple(out[2:])

    monkeypatch.setattr(kernels, "tip_inverse", stand_in)
    pose = vnlkit.solve(p1, [1.5, 0.5]).tip_pose
    L = p1.straight_length
    for R, ptol, otol in ((None, 1e-7, 1e-9), (pose[:3, :3], 1e-4, 1e-6), (pose[:3, :3], 1e-9, 1.0)):
        g = 0.1 * (ptol if R is None else min(ptol, L * otol))
        seen.clear()
        residuals[:] = [1.01 * g, g, 0.0]
        vnlkit.tensions_for_tip(p1, pose[:3, 3], orientation=R, position_tol=ptol, orientation_tol=otol, starts=3)
        assert len(seen) == 2  # 1.01 g goes on, g stops
        assert all(s["stop"] == pytest.approx(1e-3 * g, rel=1e-15) and s["lam0"] == 1e-3 and s["length"] == L
                   for s in seen)
    seen.clear()
    residuals[:] = [0.0]
    vnlkit.tensions_for_tip(p1, pose[:3, 3], initial=[1.5, 0.5])
    assert len(seen) == 1 and seen[0]["lam0"] == 1e-6
    # none within g: every start runs and the first of equal residuals is kept (the real kernel's answers differ
    # from start to start: the shape fixes the tensions' ratios, not their size)
    answers = []

    def keeps(m, x0, *a, **k):
        out = stand_in(m, x0, *a, **k)
        answers.append(out[0].copy())
        return out

    monkeypatch.setattr(kernels, "tip_inverse", keeps)
    seen.clear()
    residuals[:] = [1.0, 1.0, 1.0]
    sol = vnlkit.tensions_for_tip(p1, pose[:3, 3], starts=3)
    assert len(seen) == 3
    np.testing.assert_array_equal(sol.tensions, answers[0])


def _paper6_least_norm_cases():
    """paper-6 at a shape it reaches, without loads (the least-norm tensions hold two tendons at the bound) and
    under gravity (8 tendons, 10 joints: the only tensions that hold it, every one free): (m, phi, loads, A, rhs)."""
    cases = []
    for loaded in (False, True):
        m = vnlkit.load("paper-6")
        loads = vnlkit.Loads(gravity=(0.0, -9.81, 0.0)) if loaded else None
        m = m.replace(disk_masses=[0.002] * 10) if loaded else m
        T0 = np.array([1.0, 0.3, 0.8, 0.2, 0.5, 0.9, 0.4, 0.6])
        phi = vnlkit.solve(m, T0, loads=loads if loaded else vnlkit.Loads()).joint_angles
        rhs = generalized_forces(m, loads, phi, jacobian=False)[0] if loaded else np.zeros(m.n_joints)
        cases.append((m, phi, loads, moment_arms(m, phi)[0].T, rhs))
    return cases


@pytest.mark.parametrize("case", [0, 1], ids=["two at the bound", "every one free"])
def test_each_half_of_the_least_norm_solve_finds_the_tensions_alone(case, monkeypatch):
    # tensions_for_angles' least-norm solve has two halves (its docstring's Notes): SLSQP on
    # min |T|^2 / 2 subject to A T = Q and T >= min_tension finds the active bounds, then the free tensions are the
    # exact least-norm solution with the bounds fixed. Each half alone must give the enumeration's answer: SLSQP's
    # own result (recorded) to 1e-12 N (achieved ~2e-14), and the second half from a stand-in SLSQP whose answer
    # is 1e-7 N off on the free tensions (the right active set, 0.15 of the way into the bound's band of 1e-9 x
    # max(1 N, the largest tension)) to
    # 1e-12 N (achieved 1.5e-13 N on tensions of 3 N: the enumeration's own round-off).
    from types import SimpleNamespace

    from scipy import optimize

    m, phi, loads, A, rhs = _paper6_least_norm_cases()[case]
    for lo in ((0.1, 1.0) if case == 0 else (0.05, 0.1)):  # (the held tensions of case 1 are 0.2 N to 1 N)
        ref = _least_norm_by_enumeration(A, rhs, lo)
        free = ref > lo + 1e-9
        assert free.sum() == (6 if case == 0 else 8)
        real, got = optimize.minimize, []

        def recorder(fun, x0, **kw):
            x = np.linspace(0.5, 1.5, m.n_tendons)
            assert fun(x) == 0.5 * x @ x and np.array_equal(kw["jac"](x), x) and kw["method"].lower() == "slsqp"
            (con,) = kw["constraints"]
            assert con["type"].lower() == "eq" and kw["options"] == {"ftol": 1e-15, "maxiter": 500}
            np.testing.assert_allclose(con["jac"](x) @ x - con["fun"](x), con["jac"](x) @ np.zeros_like(x)
                                       - con["fun"](np.zeros_like(x)), rtol=0, atol=1e-15)  # fun is affine, jac its slope
            assert [b for b in kw["bounds"]] == [(lo, None)] * m.n_tendons
            got.append(real(fun, x0, **kw))
            return got[-1]

        with monkeypatch.context() as mp:
            mp.setattr(optimize, "minimize", recorder)
            T = vnlkit.tensions_for_angles(m, phi, min_tension=lo, loads=loads)
        assert len(got) == 1 and got[0].success
        np.testing.assert_allclose(np.maximum(got[0].x, lo), ref, rtol=0, atol=1e-12 * max(1.0, lo))
        np.testing.assert_allclose(T, ref, rtol=0, atol=1e-12 * max(1.0, lo))

        band = 1e-9 * max(1.0, ref.max())  # the active band: relative to the largest tension (3.2 N at lo = 1 N)
        off = np.where(free, ref + 1e-7 * np.linspace(1.0, -1.0, m.n_tendons), lo + 0.15 * band)
        with monkeypatch.context() as mp:
            mp.setattr(optimize, "minimize", lambda *a, **k: SimpleNamespace(x=off.copy(), success=True))
            T = vnlkit.tensions_for_angles(m, phi, min_tension=lo, loads=loads)
        np.testing.assert_allclose(T, ref, rtol=0, atol=1e-12 * max(1.0, lo))


def test_tensions_all_at_the_bound_are_exactly_the_bound(p1, monkeypatch):
    # paper-1 straight, no loads: the least-norm tensions are min_tension on both tendons. From an SLSQP answer
    # anywhere inside the bound's band (a stand-in 4e-10 N above it) the second half returns the bound exactly.
    from types import SimpleNamespace

    from scipy import optimize

    assert vnlkit.tensions_for_angles(p1, np.zeros(p1.n_joints), min_tension=0.5).tolist() == [0.5, 0.5]
    monkeypatch.setattr(optimize, "minimize", lambda *a, **k: SimpleNamespace(x=np.array([0.5 + 4e-10] * 2)))
    assert vnlkit.tensions_for_angles(p1, np.zeros(p1.n_joints), min_tension=0.5).tolist() == [0.5, 0.5]


def test_a_load_no_tension_can_oppose_gets_the_documented_nearest_state():
    # one tendon (at +y) and a tip moment about -x that bends the joints the way the tendon pulls: holding them
    # straight needs a negative tension. The bounded fit of the balance is then T = 0 (scipy's trf returns
    # 1e-10 .. 1e-14 N, inside the bound: snapped to it); with min_tension = 0 no tension reduces the misfit, and
    # the nearest state is the one at 1 N (the fallback); with min_tension = 0.123 N it is at the bound, where the
    # 2 mN m moment has no equilibrium: the error still is the InverseError, with NaN angles and the tensions.
    m = _one_tendon()
    for moment in (-0.002, -0.0002):
        load = vnlkit.Loads(tip_moment=[moment, 0.0, 0.0])
        with pytest.raises(vnlkit.InverseError) as err:
            vnlkit.tensions_for_angles(m, np.zeros(3), min_tension=0.0, loads=load)
        near = vnlkit.solve(m, [1.0], loads=load).joint_angles
        assert err.value.tensions.tolist() == [1.0]
        np.testing.assert_array_equal(err.value.nearest_angles, near)
        assert str(err.value) == (
            f"the tendon layout cannot hold these angles with every tension >= 0 N (smallest residual of the balance "
            f"{abs(moment):.3g}); nearest reachable joint angles (deg): {np.round(np.degrees(near), 4).tolist()}")
    load = vnlkit.Loads(tip_moment=[-0.002, 0.0, 0.0])
    with pytest.raises(vnlkit.SolveError):
        vnlkit.solve(m, [0.1234567], loads=load)
    with pytest.raises(vnlkit.InverseError) as err:
        vnlkit.tensions_for_angles(m, np.zeros(3), min_tension=0.1234567, loads=load)
    assert err.value.tensions.tolist() == [0.1234567] and np.isnan(err.value.nearest_angles).all()
    assert str(err.value).endswith("); and no equilibrium under these loads at the nearest tensions ([0.123457] N)")
