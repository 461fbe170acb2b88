"""Mutation survivors of ``vnlkit._actuation`` (scripts/mutation), each killed by a small check.

Expected values: the constitutive law of docs/model.md section 7, ``T_j = max(0, T0_j + k_j (delta_j +
dl_j(phi)))`` and its inverse ``delta_j = (T_j - T0_j)/k_j - dl_j(phi)``, evaluated by hand here with
``vnlkit.tendon_length_changes`` (the world path, not the module's spans); the slack rule of the same section
(a joint every crossing tendon leaves slack is NaN and named); messages are the module's own wording.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import Status
from vnlkit._tensions import STATUS_MESSAGES


def planar(joints=2, k=2e3, T0=1.0):
    """``joints`` joints in one plane, an antagonistic pair (tendon 0 at +y, tendon 1 at -y)."""
    return vnlkit.Manipulator.from_segments([
        dict(joints=joints, tendon_sets=[dict(count=2, first_angle=np.pi / 2, stiffness=k, pretension=T0)])])


def two_segments():
    """Joints 1-2 crossed by tendons 0, 2 (ending on disk 2); joints 1-4 by 1, 3 (ending on disk 4)."""
    return vnlkit.Manipulator.from_segments([
        dict(joints=2, tendon_sets=[dict(count=2, first_angle=np.pi / 2, stiffness=2e3, pretension=1.0)]),
        dict(joints=2, tendon_sets=[dict(count=2, first_angle=np.pi / 2 + 0.3, stiffness=1e3, pretension=0.5)])])


def law(k, T0, delta, m, phi):
    """docs/model.md section 7: ``max(0, T0 + k (delta + dl(phi)))`` with the world path's length change."""
    return np.maximum(0.0, T0 + k * (delta + vnlkit.tendon_length_changes(m, phi)))


# ------------------------------------------------------------------------------------ the constitutive law
def test_elastic_tensions_take_the_given_stiffnesses_and_pretensions_and_zero_where_slack():
    m = planar()  # the file's k = 2 N/mm, T0 = 1 N
    k, T0 = np.array([5e3, 700.0]), np.array([0.4, 2.5])
    phi = np.array([0.2, -0.1])
    delta = np.array([1e-4, -9e-3])  # tendon 1 paid out far past its stretch: slack
    T = vnlkit.elastic_tensions(m, delta, phi, stiffnesses=k, pretensions=T0)
    np.testing.assert_allclose(T, law(k, T0, delta, m, phi), rtol=1e-12)
    assert T[1] == 0.0 and T[0] > 0
    # only one of them given: the other is the file's
    np.testing.assert_allclose(vnlkit.elastic_tensions(m, delta[:1].repeat(2), phi, stiffnesses=k),
                               law(k, np.ones(2), delta[:1].repeat(2), m, phi), rtol=1e-12)
    np.testing.assert_allclose(vnlkit.elastic_tensions(m, delta[:1].repeat(2), phi, pretensions=T0),
                               law(np.full(2, 2e3), T0, delta[:1].repeat(2), m, phi), rtol=1e-12)


# ------------------------------------------------------------------------------------------------ inverse
def test_displacements_for_angles_are_the_inverse_law_with_the_given_parameters():
    m = planar(3)
    phi = np.full(3, -0.1)  # (one antagonistic pair holds equal angles only)
    k, T0 = np.array([3e3, 1.5e3]), np.array([0.7, 1.3])
    sol = vnlkit.displacements_for_angles(m, phi, stiffnesses=k, pretensions=T0)  # default min_tension 0.1 N
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.1)
    np.testing.assert_allclose(sol.tensions, T, rtol=1e-12)
    assert sol.tensions.min() == pytest.approx(0.1, abs=1e-12)
    np.testing.assert_allclose(sol.displacements, (T - T0) / k - vnlkit.tendon_length_changes(m, phi), rtol=1e-12)
    np.testing.assert_array_equal(sol.joint_angles, phi)
    np.testing.assert_allclose(sol.tip_pose, vnlkit.tip_pose(m, phi), rtol=0, atol=1e-15)
    assert (sol.position_error, sol.orientation_error, sol.reachable) == (0.0, 0.0, True)


def test_displacements_for_angles_loads_none_means_none_not_the_files():
    bare = planar(1)  # (one joint: the pair holds any angle, under a tip force too)
    heavy = bare.replace(loads=vnlkit.Loads(tip_force=(0.0, 0.05, 0.0)))
    phi = np.array([-0.1])
    free = vnlkit.displacements_for_angles(bare, phi, min_tension=0.2)
    # the file's tip force by default; `Loads()` switches it off
    off = vnlkit.displacements_for_angles(heavy, phi, min_tension=0.2, loads=vnlkit.Loads())
    np.testing.assert_allclose(off.displacements, free.displacements, rtol=1e-12)
    on = vnlkit.displacements_for_angles(heavy, phi, min_tension=0.2)
    T = vnlkit.tensions_for_angles(heavy, phi, min_tension=0.2)
    np.testing.assert_allclose(on.tensions, T, rtol=1e-12)
    assert np.abs(on.tensions - free.tensions).max() > 1e-3


def test_displacements_for_tip_are_the_inverse_law_at_the_tip_solution():
    m = planar(2)
    phi = np.full(2, -0.1)
    pose = vnlkit.tip_pose(m, phi)
    k, T0 = np.array([3e3, 1.5e3]), np.array([0.7, 1.3])
    for R in (None, pose[:3, :3]):
        sol = vnlkit.displacements_for_tip(m, pose[:3, 3], R, 0.25, stiffnesses=k, pretensions=T0)
        ref = vnlkit.tensions_for_tip(m, pose[:3, 3], R, min_tension=0.25)
        np.testing.assert_allclose(sol.tensions, ref.tensions, rtol=1e-12)
        assert sol.tensions.min() == pytest.approx(0.25, abs=1e-12)
        np.testing.assert_allclose(sol.joint_angles, ref.joint_angles, rtol=0, atol=1e-15)
        np.testing.assert_allclose(sol.displacements, (ref.tensions - T0) / k
                                   - vnlkit.tendon_length_changes(m, ref.joint_angles), rtol=1e-12)
        np.testing.assert_allclose(sol.tip_pose, ref.tip_pose, rtol=0, atol=1e-15)
        assert (sol.position_error, sol.orientation_error, sol.reachable) == (
            ref.position_error, ref.orientation_error, ref.reachable)
        assert sol.reachable and sol.position_error < 1e-9
    # the options go to tensions_for_tip: a cap below the tensions the pose needs
    capped = vnlkit.displacements_for_tip(m, pose[:3, 3], None, 0.25, max_tension=0.26)
    ref = vnlkit.tensions_for_tip(m, pose[:3, 3], None, 0.25, max_tension=0.26)
    np.testing.assert_allclose(capped.tensions, ref.tensions, rtol=1e-12)
    assert capped.tensions.max() <= 0.26 + 1e-12 and sol.tensions.max() > 0.26
    # the file's parameters by default; its loads too, `Loads()` for none (one joint: any angle is held)
    m = planar(1)
    pose = vnlkit.tip_pose(m, [-0.1])
    heavy = m.replace(loads=vnlkit.Loads(tip_force=(0.0, 0.05, 0.0)))
    a = vnlkit.displacements_for_tip(heavy, pose[:3, 3], min_tension=0.2, loads=vnlkit.Loads())
    b = vnlkit.displacements_for_tip(m, pose[:3, 3], min_tension=0.2)
    np.testing.assert_allclose(a.displacements, b.displacements, rtol=1e-9)
    np.testing.assert_allclose(b.displacements, (b.tensions - 1.0) / 2e3
                               - vnlkit.tendon_length_changes(m, b.joint_angles), rtol=1e-12)
    c = vnlkit.displacements_for_tip(heavy, pose[:3, 3], min_tension=0.2)
    assert np.abs(c.tensions - b.tensions).max() > 1e-3


# ------------------------------------------------------------------------------------------------- errors
def test_errors_name_the_slack_joint_its_tendons_and_other_codes_by_their_message():
    m = two_segments()
    distal = m.tendon_end_disks == 4
    d = np.where(distal, -2e-3, 0.0)  # the distal pair paid out past its stretch: joints 3-4 slack
    one = vnlkit.solve_displacements(m, d)
    msg = ("joint 3 is slack: every tendon crossing it ([1, 3]) went slack (tendons [1, 3] carry 0 N), "
           "so its angle is undefined (NaN)")
    assert one.errors() == [((), msg)]
    assert vnlkit.solve_displacements(m, np.zeros(4)).errors() == []  # a single good row: nothing
    # a batch: a slack row, a good one, a non-converged one (one Newton step allowed), each with its own message
    D = np.stack([d, np.zeros(4), np.array([1.5e-3, -1e-3, 0.0, 0.0])])
    res = vnlkit.solve_displacements(m, D, kernel="numpy", max_iter=1)
    assert res.status.tolist() == [Status.SLACK_JOINT, Status.OK, Status.NOT_CONVERGED]
    assert res.errors() == [((0,), msg), ((2,), STATUS_MESSAGES[Status.NOT_CONVERGED])]


def test_round_off_slack_under_zero_loads_is_the_load_free_rule():
    # tests/test_actuation_roundoff.py's case (paper-4, k = 2 N/mm, T0 = 0.5 N, the MuJoCo cross-check): every
    # tendon ends at its round-off floor. `Loads()` applies nothing, so the load-free rule holds (docs/model.md
    # section 7, "Slack"): the slack tensions are 0 N, not NaN as under real loads
    m = vnlkit.load("paper-4")
    m = m.replace(tendon_stiffnesses=np.full(8, 2e3), tendon_pretensions=np.full(8, 0.5))
    D = np.array([1, -1, -1, -1, -2, -2, -2, -2]) * 1e-3
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve_displacements(m, D[None], loads=vnlkit.Loads(), kernel=kernel)
        assert res.status.tolist() == [Status.SLACK_JOINT]
        assert (res.tensions[0] == 0).all() and res.slack[0].all()


# ------------------------------------------------------------------- the numpy Newton's safeguards (non-convex)
def tip_energy(m, k, T0, delta, phi, force):
    """docs/model.md section 7: ``sum k/2 max(0, T0/k + delta + dl(phi))^2 - f . p_tip``, ``phi`` (N, n)."""
    e = T0 / k + delta + vnlkit.tendon_length_changes(m, phi)
    return 0.5 * np.sum(k * np.maximum(e, 0.0) ** 2, axis=-1) - vnlkit.tip_pose(m, phi)[..., :3, 3] @ force


def test_a_compressed_soft_column_buckles_to_the_energy_minimum_through_the_safeguards():
    # an upright column of 2 joints pushed down at its tip (1.5 N, past its buckling load: the straight pose is a
    # saddle) and a little sideways: Newton from straight meets Hessians that are not positive definite (the
    # shift), steps longer than 0.25 rad (the cap) and a step that raises U (the line search); the answer is
    # the energy's lowest minimum, found here by scipy from 3 starts (the mirror-image minimum is higher)
    from scipy import optimize

    m = planar(2, T0=0.5)
    k, T0, delta = np.full(2, 2e3), np.full(2, 0.5), np.zeros(2)
    force = np.array([0.0, 0.005, -1.5])
    res = vnlkit.solve_displacements(m, delta, loads=vnlkit.Loads(tip_force=tuple(force)))
    assert int(res.status) == Status.OK and res.converged and res.stable

    def f(x):
        return float(tip_energy(m, k, T0, delta, x[None], force)[0])

    def jac(x, h=1e-5):  # central differences, all 4 points in one call
        P = x + h * np.concatenate([np.eye(2), -np.eye(2)])
        U = tip_energy(m, k, T0, delta, P, force)
        return (U[:2] - U[2:]) / (2 * h)

    best = min((optimize.minimize(f, x0, jac=jac, method="BFGS", options=dict(gtol=1e-9)) for x0 in
                (np.zeros(2), np.array([-0.4, 0.4]), np.array([0.4, -0.4]))), key=lambda r: r.fun)
    np.testing.assert_allclose(res.joint_angles, best.x, rtol=0, atol=1e-6)
    assert f(res.joint_angles) <= best.fun + 1e-12
    np.testing.assert_allclose(res.tensions, law(k, T0, delta, m, res.joint_angles), rtol=1e-12)
    assert abs(res.joint_angles[0]) > 0.4  # (25 deg: far from straight)
    # a batch row is solved as it is alone (its own shift, step cap, line search and iteration count)
    D = np.array([[0.0, 0.0], [3e-4, -1e-4], [0.0, 5e-4]])  # (the last one buckles the other way)
    batch = vnlkit.solve_displacements(m, D, loads=vnlkit.Loads(tip_force=tuple(force)))
    for i, one in enumerate([res] + [vnlkit.solve_displacements(m, d, loads=vnlkit.Loads(tip_force=tuple(force)))
                                     for d in D[1:]]):
        np.testing.assert_array_equal(batch.joint_angles[i], one.joint_angles)
        assert batch.iterations[i] == one.iterations and batch.status[i] == Status.OK
    assert batch.joint_angles[2, 0] > 0.3


def test_an_exact_axial_push_past_buckling_stays_straight_and_is_flagged_unstable():
    # the same column pushed exactly along its axis: by symmetry the gradient is 0 at straight for every load,
    # so Newton cannot leave it; the continuation refuses the unstable landing until its step reaches
    # `min_step` and then accepts it, flagged: `.stable` False, `.min_eigenvalue` the smallest eigenvalue of the
    # energy's Hessian at straight (finite differences here, h = 1e-4, error ~1e-7 relative)
    m = planar(3, T0=0.5)
    k, T0, delta = np.full(2, 2e3), np.full(2, 0.5), np.zeros(2)
    force = np.array([0.0, 0.0, -2.0])
    res = vnlkit.solve_displacements(m, delta, loads=vnlkit.Loads(tip_force=tuple(force)))
    assert int(res.status) == Status.OK and res.converged
    np.testing.assert_array_equal(res.joint_angles, np.zeros(3))
    h, E = 1e-4, np.eye(3)
    P = np.array([[s * h * E[i] + t * h * E[j] for s, t in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
                  for i in range(3) for j in range(3)])
    U = tip_energy(m, k, T0, delta, P.reshape(-1, 3), force).reshape(3, 3, 4)
    H = (U[..., 0] - U[..., 1] - U[..., 2] + U[..., 3]) / (4 * h * h)
    lam = np.linalg.eigvalsh(H)[0]
    assert lam < 0 and not res.stable
    assert float(res.min_eigenvalue) == pytest.approx(lam, rel=1e-5)
    # below the buckling load the same push leaves the straight column stable
    low = vnlkit.solve_displacements(m, delta, loads=vnlkit.Loads(tip_force=(0.0, 0.0, -0.2)))
    assert int(low.status) == Status.OK and low.stable


def test_iterations_are_the_newton_steps_taken():
    # one joint, tendon 0 pulled in 1 mm: Newton on the energy from straight (here with finite-difference
    # derivatives of the world path's energy) has residuals r0 = 7e-3, r1 = 1.8e-5, r2 = 1.9e-10 N m; a tolerance
    # between r_{i-1} and r_i takes i steps (the pretension state is straight: no steps there)
    m = planar(1)
    k, T0, delta = np.full(2, 2e3), np.full(2, 1.0), np.array([1e-3, 0.0])

    def U(p):
        return float(tip_energy(m, k, T0, delta, np.array([[p]]), np.zeros(3))[0])

    def dU(p, h=1e-4):
        return (U(p - 2 * h) - 8 * U(p - h) + 8 * U(p + h) - U(p + 2 * h)) / (12 * h)

    x, r = 0.0, []
    for _ in range(3):
        g = dU(x)
        r.append(abs(g))
        x -= g / ((dU(x + 1e-5) - dU(x - 1e-5)) / 2e-5)
    assert r[0] > 100 * r[1] and r[1] > 100 * r[2]  # quadratic convergence: the tolerances below are clear
    for i in (1, 2):
        res = vnlkit.solve_displacements(m, delta, kernel="numpy", tol=float(np.sqrt(r[i - 1] * r[i])))
        assert res.iterations == i and res.converged
        np.testing.assert_allclose(res.joint_angles, [x], atol=1e-8)


# --------------------------------------------------------------------------------------------- solve_path
def test_solve_path_passes_every_option_on_to_the_path_solver():
    # vnlkit.solve_path (in _actuation) forwards a tension path to the path solver (vnlkit._friction.solve_path):
    # called directly with the same option it gives the same numbers to the bit; each option changes the path
    # (this loading and partial unloading of a pair with friction sticks and slides: the compliance shows)
    import inspect

    from vnlkit import _friction

    m = planar(2)
    T = np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [2.6, 1.0], [2.0, 1.2]])
    base = vnlkit.solve_path(m, T, friction=0.2)
    for opt in (dict(loads=vnlkit.Loads(tip_force=(0.0, 0.01, 0.0))), dict(stick_compliance=1e-4), dict(tol=1e-6),
                dict(kernel="numpy"), dict(max_iter=3)):  # (3 Newton steps: some steps are split, some restarted)
        a = vnlkit.solve_path(m, T, friction=0.2, **opt)
        b = _friction.solve_path(m, T, friction=0.2, **opt)
        np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
        np.testing.assert_array_equal(a.iterations, b.iterations)
        assert not (np.array_equal(a.joint_angles, base.joint_angles) and np.array_equal(a.iterations,
                                                                                          base.iterations)), opt
    with pytest.raises(vnlkit.SolveError, match="did not converge"):  # one split is not enough with 3 steps
        vnlkit.solve_path(m, T, friction=0.2, max_iter=3, max_split=1)
    # no option given: the path solver's own defaults
    pub, pri = inspect.signature(vnlkit.solve_path).parameters, inspect.signature(_friction.solve_path).parameters
    for name in ("loads", "friction", "stick_compliance", "tol", "max_iter", "max_split", "stiffnesses",
                 "pretensions", "kernel"):
        assert pub[name].default == pri[name].default, name


def test_a_displacement_path_takes_the_given_stiffnesses_and_pretensions():
    # every step's actuator tensions are the law T = max(0, T0 + k (delta + dl(phi))) with the k and T0 given
    # (docs/model.md section 7; dl from the world path here), not the file's (2 N/mm, 1 N)
    m = planar(2)
    D = np.array([[0.0, 0.0], [2e-4, 0.0], [4e-4, -1e-4], [2e-4, 0.0]])
    k, T0 = np.array([3e3, 1.5e3]), np.array([0.7, 1.3])
    for kw, (kk, TT) in ((dict(stiffnesses=k), (k, np.ones(2))), (dict(pretensions=T0), (np.full(2, 2e3), T0)),
                         (dict(stiffnesses=k, pretensions=T0), (k, T0))):
        res = vnlkit.solve_path(m, displacements=D, friction=0.1, **kw)
        np.testing.assert_allclose(res.tensions, law(kk, TT, D, m, res.joint_angles), rtol=1e-10, atol=1e-12)
        np.testing.assert_array_equal(res.stiffnesses, kk)
        np.testing.assert_array_equal(res.pretensions, TT)


# ------------------------------------------------------------------------------ displacements with friction
def test_friction_with_given_parameters_loads_and_options_of_the_frictionless_start():
    m = two_segments()
    d = np.array([3e-4, 1e-4, -1e-4, 0.0])
    k, T0 = np.array([3e3, 1.5e3, 2.5e3, 800.0]), np.array([0.7, 1.3, 0.9, 0.4])
    # the given k and T0 make the tensions: the law by hand (docs/model.md section 7, world path), and the same
    # numbers as a file that has them
    res = vnlkit.solve_displacements(m, d, friction=0.1, stiffnesses=k, pretensions=T0)
    assert int(res.status) == Status.OK
    np.testing.assert_allclose(res.tensions, law(k, T0, d, m, res.joint_angles), rtol=1e-12)
    np.testing.assert_array_equal(res.stiffnesses, k)
    np.testing.assert_array_equal(res.pretensions, T0)
    filed = vnlkit.solve_displacements(m.replace(tendon_stiffnesses=k, tendon_pretensions=T0), d, friction=0.1)
    np.testing.assert_array_equal(res.joint_angles, filed.joint_angles)
    # given loads act as the file's, are reported, and change the shape; `Loads()` switches the file's off
    loads = vnlkit.Loads(tip_force=(0.0, 0.01, 0.0))
    a = vnlkit.solve_displacements(m, d, loads=loads, friction=0.1)
    b = vnlkit.solve_displacements(m.replace(loads=loads), d, friction=0.1)
    free = vnlkit.solve_displacements(m, d, friction=0.1)
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    assert a.loads == loads and np.abs(a.joint_angles - free.joint_angles).max() > 1e-3
    assert float(a.residual) < 1e-9  # the reported residual is the balance with the loads
    from vnlkit import _friction  # the contacts of its span tensions, with the loads (the tip force on the last disk)

    f, _ = _friction.span_contact_loads(m, a.span_tensions, a.joint_angles, loads)
    f0, _ = _friction.span_contact_loads(m, a.span_tensions, a.joint_angles, None)
    np.testing.assert_allclose(a.contact_forces, f, rtol=1e-12, atol=1e-15)
    assert np.abs(f - f0).max() > 1e-3
    off = vnlkit.solve_displacements(m.replace(loads=loads), d, friction=0.1, loads=vnlkit.Loads())
    np.testing.assert_array_equal(off.joint_angles, free.joint_angles)
    # the frictionless start takes the options: where it cannot converge (one Newton step a stage; a continuation
    # whose first half-step jumps past max_jump with min_step 1/2) neither does the row with friction
    for opt in (dict(max_iter=1, min_step=0.5), dict(kernel="numpy", max_jump=1e-4, min_step=0.5)):
        assert vnlkit.solve_displacements(m, d[None], **opt).status.tolist() == [Status.NOT_CONVERGED]
        bad = vnlkit.solve_displacements(m, d[None], friction=0.1, **opt)
        assert bad.status.tolist() == [Status.NOT_CONVERGED] and bad.converged.tolist() == [False]


def test_friction_batch_rows_slack_nonfinite_and_the_sliding_of_an_unchanged_length():
    m = two_segments()
    distal = m.tendon_end_disks == 4
    d_slack = np.where(distal, -2e-3, 0.0)
    d_slack[0] = 3e-4  # joints 3-4 slack, 1-2 held by the proximal pair
    D = np.stack([d_slack, np.array([3e-4, 1e-4, -1e-4, 0.0]), np.array([np.nan, 0.0, 0.0, 0.0])])
    res = vnlkit.solve_displacements(m, D, friction=0.1)
    assert res.status.tolist() == [Status.SLACK_JOINT, Status.OK, Status.NONFINITE_DISPLACEMENT]
    assert np.isnan(res.joint_angles[0, 2:]).all() and (np.abs(res.joint_angles[0, :2]) > 1e-3).all()
    assert np.isnan(res.joint_angles[2]).all() and np.isnan(res.tensions[2]).all()
    for i in (0, 1):  # each good row is its own solve
        one = vnlkit.solve_displacements(m, D[i], friction=0.1)
        np.testing.assert_array_equal(one.joint_angles, res.joint_angles[i])
        np.testing.assert_array_equal(one.tensions, res.tensions[i])
    # the sliding direction from the sign of dl <= 0 (docs: a shortening path is drawn toward the actuator):
    # at zero displacement the column stays straight, dl = 0 exactly, every tendon slides toward its actuator
    zero = vnlkit.solve_displacements(m, np.zeros(4), friction=0.1)
    np.testing.assert_array_equal(zero.tendon_length_changes, np.zeros(4))
    np.testing.assert_array_equal(zero.sliding, np.ones(4))
    # a row the frictionless solve finishes but the friction balance does not (a pair at mu = 1.4 with 2 Newton
    # steps a stage: the direct step and the ramp in mu both fail): flagged in a batch, an error alone
    pair, d = planar(2), np.array([1.5e-3, 0.0])
    assert vnlkit.solve_displacements(pair, d[None], max_iter=2).status.tolist() == [Status.OK]
    bad = vnlkit.solve_displacements(pair, d[None], friction=1.4, max_iter=2)
    assert bad.status.tolist() == [Status.NOT_CONVERGED] and np.isnan(bad.joint_angles).all()
    assert bad.converged.tolist() == [False]
    with pytest.raises(vnlkit.SolveError, match="^the displacement solve with friction did not converge$"):
        vnlkit.solve_displacements(pair, d, friction=1.4, max_iter=2)


def test_displacements_for_tip_default_min_tension_and_an_unreachable_target():
    m = planar(2)
    pose = vnlkit.tip_pose(m, [-0.1, -0.1])
    sol = vnlkit.displacements_for_tip(m, pose[:3, 3])  # the default min_tension, 0.1 N (tensions_for_tip's)
    ref = vnlkit.tensions_for_tip(m, pose[:3, 3])
    assert sol.tensions.min() == pytest.approx(0.1, abs=1e-12)
    np.testing.assert_allclose(sol.tensions, ref.tensions, rtol=1e-12)
    # 5 cm sideways of a pose the pair can reach: not reachable, as tensions_for_tip says, with its error
    far = pose[:3, 3] + np.array([0.0, 0.05, 0.0])
    sol, ref = vnlkit.displacements_for_tip(m, far), vnlkit.tensions_for_tip(m, far)
    assert not ref.reachable and ref.position_error > 0.01
    assert (sol.reachable, sol.position_error) == (ref.reachable, ref.position_error)


def test_a_displacement_path_restarted_from_the_frictionless_shape_is_the_same_path():
    # with 2 Newton steps a step the last state cannot finish restarts from the frictionless solve at its input
    # (solve_displacements); the path is the same as with the default 60 (the state after each step is unique
    # given the one before it), its tensions the law with the k and T0 given (world path here)
    m = planar(2)
    D = np.array([[0.0, 0.0], [2e-4, 0.0], [4e-4, -1e-4], [2e-4, 0.0]])
    k, T0 = np.array([3e3, 1.5e3]), np.array([0.7, 1.3])
    # a file's loads switched off by `Loads()` (restarting from the shape they would bend is too far for 2
    # steps), and a loaded path (its restarts from the loaded frictionless shape)
    heavy = m.replace(loads=vnlkit.Loads(tip_force=(0.0, 0.2, 0.0)))
    light = m.replace(loads=vnlkit.Loads(tip_force=(0.0, 0.05, 0.0)))
    for mm, kw in ((m, {}), (m, dict(stiffnesses=k, pretensions=T0)), (heavy, dict(loads=vnlkit.Loads())),
                   (light, {})):
        ref = vnlkit.solve_path(mm, displacements=D, friction=0.1, **kw)
        res = vnlkit.solve_path(mm, displacements=D, friction=0.1, max_iter=2, **kw)
        np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-10)
        kk, TT = (k, T0) if "stiffnesses" in kw else (np.full(2, 2e3), np.ones(2))
        np.testing.assert_allclose(res.tensions, law(kk, TT, D, m, res.joint_angles), rtol=1e-10, atol=1e-12)
    # a non-finite displacement is named by its step and tendon (a path of 3 steps of 2 tendons); a single row
    # is not a path
    mk = planar(2)
    with pytest.raises(vnlkit.ActuationError, match=r"displacements\[2, 1\] is inf"):
        vnlkit.solve_path(mk, displacements=[[0, 0], [1e-4, 0], [0, np.inf]], friction=0.1)
    with pytest.raises(vnlkit.ShapeError, match=r"\(n_steps, 2\)"):
        vnlkit.solve_path(mk, displacements=[np.nan, 0.0], friction=0.1)


def _slack_and_taut_rows():
    """two_segments, a displacement row that slackens the distal tendons (the first one pulled) and a taut one."""
    m = two_segments()
    d_slack = np.where(m.tendon_end_disks == 4, -2e-3, 0.0)
    d_slack[0] = 3e-4
    return m, d_slack, np.array([3e-4, 1e-4, -1e-4, 0.0])


def test_friction_results_carry_the_solve_and_its_rows():
    # every field of a displacement result with friction, single and batch: the inputs as given, the solver's
    # record (a converged row's residual is its balance, per row), the contacts of its own span tensions
    from vnlkit import _friction

    m, d_slack, d = _slack_and_taut_rows()
    one = vnlkit.solve_displacements(m, d, friction=0.1)
    assert one.manipulator is m and one.method == "displacement" and one.loads is None
    assert one.converged is True and isinstance(one.iterations, int) and one.iterations > 0
    assert isinstance(one.residual, float) and one.residual < 1e-10
    assert one.friction is not None and np.all(np.asarray(one.friction) == 0.1)
    np.testing.assert_array_equal(one.sliding, np.where(vnlkit.tendon_length_changes(m, one.joint_angles) <= 0,
                                                        1.0, -1.0))
    np.testing.assert_array_equal(one.displacements, d)
    np.testing.assert_array_equal(one.stiffnesses, m.tendon_stiffnesses)
    np.testing.assert_array_equal(one.pretensions, m.tendon_pretensions)
    f, _ = _friction.span_contact_loads(m, one.span_tensions, one.joint_angles, None)
    np.testing.assert_allclose(one.contact_forces, f, rtol=1e-12, atol=1e-15)
    D = np.stack([d_slack, d, np.array([np.nan, 0.0, 0.0, 0.0])])
    res = vnlkit.solve_displacements(m, D, friction=0.1)
    assert res.converged.tolist() == [True, True, False]
    assert res.iterations.shape == (3,) and res.iterations[1] == one.iterations
    assert res.residual[1] == one.residual and res.residual[0] < 1e-10 and np.isnan(res.residual[2])
    assert res.slack[0].tolist() == (m.tendon_end_disks == 4).tolist() and not res.slack[2].any()
    assert [i for i, _ in res.errors()] == [(0,), (2,)]
    assert res.errors()[0][1].startswith("joint 3 is slack: every tendon crossing it ([1, 3]) went slack")


def test_friction_stability_is_the_displacement_controlled_branch_stiffness():
    # docs/model.md sections 7-8: on a sliding branch the stiffness is d(balance)/d(phi) with the actuator
    # tensions following the angles (T = T0 + k (delta + dl(phi))). Here from the world geometry of
    # tests/test_friction.py (`world_moments`: each joint's moment about its contact line, capstans from the
    # world turns), by central differences (h = 1e-6, error ~1e-11 N m/rad against 2.8e-3)
    from test_friction import world_moments

    m = two_segments()
    d = np.array([3e-4, 1e-4, -1e-4, 0.0])
    k, T0, mu = m.tendon_stiffnesses, m.tendon_pretensions, np.full(4, 0.1)
    res = vnlkit.solve_displacements(m, d, friction=0.1)
    phi, s, h = res.joint_angles, res.sliding, 1e-6

    def M(p):
        return world_moments(m, law(k, T0, d, m, p), mu, s, p)

    K = -np.stack([(M(phi + h * e) - M(phi - h * e)) / (2 * h) for e in np.eye(4)], axis=1)
    lam = np.linalg.eigvalsh(0.5 * (K + K.T))[0]
    assert res.stable and float(res.min_eigenvalue) == pytest.approx(lam, rel=1e-6)
    # the stiffness itself is that Jacobian (not symmetric: achieved 1.6e-11 N m/rad on entries up to 0.08)
    np.testing.assert_allclose(res.tendon_stiffness_matrix, K, rtol=0, atol=2e-10)
    assert np.abs(K - K.T).max() > 1e-3
    # (held at fixed tensions the same shape is softer: min eigenvalue 2.4e-3, not the answer)
    batch = vnlkit.solve_displacements(m, np.stack([d, np.array([np.nan, 0.0, 0.0, 0.0])]), friction=0.1)
    assert batch.min_eigenvalue[0] == res.min_eigenvalue and np.isnan(batch.min_eigenvalue[1])
    assert batch.stable.tolist() == [True, False]
    np.testing.assert_array_equal(batch.tendon_stiffness_matrix[0], res.tendon_stiffness_matrix)
    assert batch.tendon_stiffness_matrix.shape == (2, 4, 4) and np.isnan(batch.tendon_stiffness_matrix[1]).all()


def test_compiled_batch_results_carry_the_solve_and_its_rows():
    # a batch on equal circles without loads (the compiled kernel): every row is the single-row solve, the
    # flagged rows say so, and the contact forces are the tension model's at the solved tensions (solve())
    m, d_slack, d = _slack_and_taut_rows()
    D = np.stack([d_slack, d, np.array([np.nan, 0.0, 0.0, 0.0])])
    for given in (None, vnlkit.Loads()):
        res = vnlkit.solve_displacements(m, D, loads=given)
        assert res.loads == given and res.method == "displacement"
        assert res.status.tolist() == [Status.SLACK_JOINT, Status.OK, Status.NONFINITE_DISPLACEMENT]
        assert res.converged.tolist() == [True, True, False]
        one = vnlkit.solve_displacements(m, d)
        assert res.iterations.shape == (3,) and res.iterations[1] == one.iterations > 0
        assert res.residual[1] == one.residual < 1e-12 and res.residual[0] < 1e-12
        np.testing.assert_array_equal(res.tip_pose[1], one.tip_pose)
        np.testing.assert_allclose(res.contact_forces[1], vnlkit.solve(m, res.tensions[1]).contact_forces,
                                   rtol=1e-9, atol=1e-12)
        assert np.isnan(res.contact_forces[2]).all()
        assert [i for i, _ in res.errors()] == [(0,), (2,)]
        assert res.errors()[0][1].startswith("joint 3 is slack: every tendon crossing it ([1, 3]) went slack")
    # a single row given as a list (not the lean ndarray path): plain Python scalars, as the lean path gives
    lst = vnlkit.solve_displacements(m, d.tolist())
    assert lst.converged is True and type(lst.iterations) is int and type(lst.residual) is float
    assert (lst.iterations, lst.residual) == (one.iterations, one.residual)


def test_friction_under_loads_past_the_contact_range_is_flagged():
    # one joint of flat faces (curve radius 50 mm: contact range 0.2003 rad, the geometry's) pushed sideways
    # at the tip: frictionless the rows stay inside the range; with friction, sliding toward the actuators,
    # the first bends past it (flagged, its angle kept, as the frictionless solve does) and the second not
    m = vnlkit.Manipulator.from_segments([dict(joints=1, curve_radius=0.05, tendon_sets=[
        dict(count=2, first_angle=np.pi / 2, stiffness=300.0, pretension=0.2)])])
    loads = vnlkit.Loads(tip_force=(0.0, 0.4, 0.0))
    D = np.array([[2e-4, 0.0], [8e-4, 0.0]])
    free = vnlkit.solve_displacements(m, D, loads=loads)
    assert free.status.tolist() == [Status.OK, Status.OK]
    res = vnlkit.solve_displacements(m, D, loads=loads, friction=0.3, sliding=np.ones((2, 2)))
    assert res.status.tolist() == [Status.OUT_OF_CONTACT_RANGE, Status.OK]
    assert abs(res.joint_angles[0, 0]) > m.contact_range[0] > abs(res.joint_angles[1, 0])


def test_displacements_that_are_not_numbers_get_the_named_error():
    # as for tensions (vnlkit._errors.as_real_array): strings, None and complex numbers are refused by name, with
    # and without friction, single solves and paths (numpy's "could not convert string to float" before)
    m = vnlkit.load("paper-1").replace(tendon_stiffnesses=[2e3] * 2, tendon_pretensions=[1.0] * 2)
    for call, got in ((lambda: vnlkit.solve_displacements(m, [1e-3, "x"]), r"list \[0.001, 'x'\]"),
                      (lambda: vnlkit.solve_displacements(m, [1e-3, None], friction=0.1), r"list \[0.001, None\]"),
                      (lambda: vnlkit.solve_path(m, displacements=[[0, 1j]]), "complex numbers"),
                      (lambda: vnlkit.solve_path(m, displacements=[[0, "x"]], friction=0.1), r"list \[\[0, 'x'\]\]")):
        with pytest.raises(vnlkit.ShapeError, match=r"^Expected `displacements` to be real numbers, got " + got + "$"):
            call()


def _paper2_springs():
    return vnlkit.load("paper-2").replace(tendon_stiffnesses=[2e3] * 4, tendon_pretensions=[1.0] * 4)


# a (2, 2) batch: tendon 0 pulled and the rest paid out (two slack), a non-finite row, a mixed row, and every
# tendon paid out 1 cm (all slack: every joint undefined)
_D_BATCH = np.array([[[1e-3, -1e-3, -1e-3, -1e-3], [np.nan, 0, 0, 0]],
                     [[2e-3, 0, -5e-4, 0], [-1e-2, -1e-2, -1e-2, -1e-2]]])


def test_the_numpy_displacement_solve_is_the_compiled_one_field_for_field():
    # kernel='numpy' (the continuation of docs/model.md section 7) against the compiled batch, field for field, and
    # each solved row against the tension-controlled equilibrium at its reported actuator tensions (vnlkit.solve:
    # the same joint angles and contact loads, an independent path)
    m = _paper2_springs()
    S = vnlkit.Status
    fast = vnlkit.solve_displacements(m, _D_BATCH)
    ref = vnlkit.solve_displacements(m, _D_BATCH, kernel="numpy")
    good = np.array([[True, False], [True, False]])
    for res in (fast, ref):
        assert res.method == "displacement" and res.loads is None and res.manipulator is m
        assert res.status.tolist() == [[0, S.NONFINITE_DISPLACEMENT], [0, S.SLACK_JOINT]]
        np.testing.assert_array_equal(res.converged, [[True, False], [True, True]])
        assert res.iterations.dtype == np.int64 and res.iterations.shape == (2, 2)
        assert (res.iterations[good] > 0).all() and not res.iterations[~good].any()
        assert np.isnan(res.residual[0, 1]) and (res.residual[good] <= 1e-15).all() and res.residual[1, 1] == 0
        np.testing.assert_array_equal(res.displacements, _D_BATCH)
        np.testing.assert_array_equal(res.stiffnesses, [2e3] * 4)
        np.testing.assert_array_equal(res.pretensions, [1.0] * 4)
        np.testing.assert_array_equal(res.slack, [[[False, True, False, True], [False] * 4], [[False] * 4, [True] * 4]])
        assert np.isnan(res.joint_angles[~good]).all() and np.isfinite(res.joint_angles[good]).all()
        assert np.isnan(res.tensions[0, 1]).all() and (res.tensions[1, 1] == 0).all()
        for i in zip(*np.nonzero(good)):
            tc = vnlkit.solve(m, res.tensions[i])
            np.testing.assert_allclose(res.joint_angles[i], tc.joint_angles, rtol=0, atol=1e-11)
            np.testing.assert_allclose(res.contact_forces[i], tc.contact_forces, rtol=0, atol=1e-10)
            np.testing.assert_allclose(res.contact_moments[i], tc.contact_moments, rtol=0, atol=1e-12)
        assert res.errors() == [((0, 1), "displacements[0] is nan; displacements must be finite"),
                                ((1, 1), "joint 1 is slack: every tendon crossing it ([0, 1, 2, 3]) went slack (tendons "
                                         "[0, 1, 2, 3] carry 0 N), so its angle is undefined (NaN)")]
    np.testing.assert_allclose(ref.tensions, fast.tensions, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(ref.iterations, fast.iterations)
    # one float row with the default options: the lean single-row path, the same fields as a batch row
    one = vnlkit.solve_displacements(m, _D_BATCH[0, 0].copy())
    assert one.method == "displacement" and one.loads is None and one.manipulator is m
    assert one.converged is True and one.iterations == ref.iterations[0, 0] and type(one.residual) is float
    assert one.status.shape == () and int(one.status) == 0 and one.errors() == []
    np.testing.assert_array_equal(one.slack, [False, True, False, True])
    np.testing.assert_allclose(one.tensions, ref.tensions[0, 0], rtol=1e-12, atol=1e-15)
    tc = vnlkit.solve(m, one.tensions)
    np.testing.assert_allclose(one.joint_angles, tc.joint_angles, rtol=0, atol=1e-11)
    np.testing.assert_allclose(one.contact_forces, tc.contact_forces, rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match=r"^Expected `kernel` to be 'auto' or 'numpy', got 'fast'$"):
        vnlkit.solve_displacements(m, _D_BATCH, kernel="fast")
    nameless = vnlkit.Manipulator.from_segments([dict(joints=2, tendon_sets=[dict(count=2, stiffness=2e3,
                                                                                  pretension=1.0)])])
    for mk, who in ((m, "paper-2"), (nameless, "the manipulator")):
        with pytest.raises(vnlkit.ShapeError, match=rf"^Expected `displacements` to have shape \(\.\.\., "
                                                    rf"{mk.n_tendons}\) \(one per tendon of {who}\), got \(3,\)$"):
            vnlkit.solve_displacements(mk, [0.0] * 3, kernel="numpy")


def test_a_loaded_displacement_solve_is_the_loaded_tension_solve_at_its_tensions():
    # under a tip force (the numpy continuation): each solved row is vnlkit.solve at its actuator tensions under the
    # same loads (angles and contact loads); the all-slack row is undefined, tensions included (loads above a floppy
    # joint); the result keeps the loads object, or the manipulator's own loads when none are given
    m = _paper2_springs()
    L = vnlkit.Loads(tip_force=(0.0, 0.02, 0.0))
    res = vnlkit.solve_displacements(m, _D_BATCH, loads=L)
    assert res.loads is L and res.method == "displacement"
    assert res.status.tolist() == [[0, vnlkit.Status.NONFINITE_DISPLACEMENT], [0, vnlkit.Status.SLACK_JOINT]]
    assert np.isnan(res.tensions[1, 1]).all() and np.isnan(res.joint_angles[1, 1]).all()
    for i in ((0, 0), (1, 0)):
        tc = vnlkit.solve(m, res.tensions[i], loads=L)
        np.testing.assert_allclose(res.joint_angles[i], tc.joint_angles, rtol=0, atol=1e-11)
        np.testing.assert_allclose(res.contact_forces[i], tc.contact_forces, rtol=0, atol=1e-10)
        one = vnlkit.solve_displacements(m, _D_BATCH[i], loads=L)
        assert bool(one.converged) and int(one.iterations) == res.iterations[i] and one.residual == res.residual[i]
        np.testing.assert_array_equal(one.joint_angles, res.joint_angles[i])
    mL = m.replace(loads=L)
    own = vnlkit.solve_displacements(mL, _D_BATCH[0, 0])
    assert own.loads is mL.loads
    np.testing.assert_array_equal(own.joint_angles, res.joint_angles[0, 0])
    # one Newton iteration a stage is not enough for the tip-force row: the error gives the residual and the count
    with pytest.raises(vnlkit.SolveError, match=r"^the displacement solve did not converge \(residual 0\.0175 N m "
                                                r"after 11 Newton iterations\)$"):
        vnlkit.solve_displacements(m, _D_BATCH[1, 0], loads=L, max_iter=1)
    flagged = vnlkit.solve_displacements(m, _D_BATCH, loads=L, max_iter=1)
    assert flagged.status[1, 0] == vnlkit.Status.NOT_CONVERGED and not flagged.converged[1, 0]
    assert np.isnan(flagged.joint_angles[1, 0]).all() and np.isnan(flagged.tensions[1, 0]).all()


def test_the_tendon_springs_are_checked_by_name_and_index():
    # every stiffness positive and finite (N/m), every pretension non-negative and finite (N), one per tendon; the
    # first bad entry is named with its value and unit; a small positive stiffness (0.5 N/m) and zero pretensions
    # are a valid, if soft, actuator (the tensions 0.5 N/m x the stretch: below a mN here)
    m = vnlkit.load("paper-2")
    d = [1e-3, 0.0, 0.0, 0.0]
    k4 = [2e3] * 4
    for kw, err, msg in (
            (dict(stiffnesses=[2e3, 0.0, 2e3, 2e3]), vnlkit.ActuationError,
             "tendons[1]: stiffness must be positive and finite, got 0.0 N/m"),
            (dict(stiffnesses=[2e3, 2e3, np.inf, 2e3]), vnlkit.ActuationError,
             "tendons[2]: stiffness must be positive and finite, got inf N/m"),
            (dict(stiffnesses=[2e3] * 3), vnlkit.ShapeError,
             "Expected `stiffnesses` to have shape (4,) (one per tendon), got (3,)"),
            (dict(stiffnesses=k4, pretensions=[1.0, -1.0, 1.0, 1.0]), vnlkit.ActuationError,
             "tendons[1]: pretension must be non-negative and finite, got -1.0 N"),
            (dict(stiffnesses=k4, pretensions=[1.0, 1.0, 1.0, np.inf]), vnlkit.ActuationError,
             "tendons[3]: pretension must be non-negative and finite, got inf N"),
            (dict(stiffnesses=k4, pretensions=[1.0] * 3), vnlkit.ShapeError,
             "Expected `pretensions` to have shape (4,) (one per tendon), got (3,)"),
            (dict(), vnlkit.ActuationError,
             "tendons[0] has no stiffness (the manipulator paper-2 gives none): a displacement solve needs every "
             "tendon's `stiffness_N_per_mm` in the file (or `stiffnesses=` in N/m, --stiffness-N-per-mm)"),
            (dict(stiffnesses=[2e3, "stiff", 2e3, 2e3]), vnlkit.ShapeError,
             "Expected `stiffnesses` to be real numbers, got list [2000.0, 'stiff', 2000.0, 2000.0]"),
            (dict(stiffnesses=k4, pretensions=[1.0, None, 1.0, 1.0]), vnlkit.ShapeError,
             "Expected `pretensions` to be real numbers, got list [1.0, None, 1.0, 1.0]")):
        for kernel in ("auto", "numpy"):
            with pytest.raises(err) as info:
                vnlkit.solve_displacements(m, d, kernel=kernel, **kw)
            assert str(info.value) == msg
    nameless = vnlkit.Manipulator.from_segments([dict(joints=2, tendon_sets=[dict(count=2)])])
    with pytest.raises(vnlkit.ActuationError) as info:
        vnlkit.solve_displacements(nameless, [0.0, 0.0])
    assert str(info.value).startswith("tendons[0] has no stiffness (the manipulator gives none): a displacement")
    soft = vnlkit.solve_displacements(m, d, stiffnesses=[0.5] * 4, pretensions=[0.0] * 4)
    assert int(soft.status) == 0 and 0 < soft.tensions.max() < 1e-3
    np.testing.assert_array_equal(soft.stiffnesses, [0.5] * 4)


def _kernel_with_two_iterations(monkeypatch):
    """The compiled displacement kernel cut to 2 Newton iterations (it gives up on rows that need more): the list of
    the status codes of each call."""
    from vnlkit import _kernels_friction

    real = _kernels_friction.displacement_batch
    seen = []

    def two_iterations(mk, c2, k, tol=1e-13, max_iter=100):
        out = real(mk, c2, k, tol, 2)
        seen.append(out[3].tolist())
        return out

    monkeypatch.setattr(_kernels_friction, "displacement_batch", two_iterations)
    return seen


def test_rows_the_compiled_kernel_gives_up_on_are_solved_by_the_reference(monkeypatch):
    # the compiled displacement kernel hands a row it flags NOT_CONVERGED to the numpy reference (kernel='numpy').
    # Run with 2 Newton iterations instead of 100, the kernel gives up on the two bent rows (they take 4) and finishes
    # the straight row (0), the small mixed row (2 iterations), the non-finite and the all-slack rows; the mixed
    # batch must be the reference solve field for field, and a single row it gives up on as well
    m = _paper2_springs()
    D = np.concatenate([_D_BATCH, [[[0.0] * 4, [3e-4, 1e-4, 0.0, -2e-4]]]])  # (3, 2, 4)
    seen = _kernel_with_two_iterations(monkeypatch)
    res = vnlkit.solve_displacements(m, D)
    assert seen == [[6, 1, 6, 3, 0, 0]]  # the kernel's own codes (6 not converged): rows 0 and 2 handed over
    ref = vnlkit.solve_displacements(m, D, kernel="numpy")
    S = vnlkit.Status
    assert res.status.tolist() == ref.status.tolist() == [[0, S.NONFINITE_DISPLACEMENT], [0, S.SLACK_JOINT], [0, 0]]
    np.testing.assert_array_equal(res.converged, ref.converged)
    np.testing.assert_array_equal(res.iterations, ref.iterations)
    assert res.iterations.tolist() == [[4, 0], [4, 0], [0, 2]]
    np.testing.assert_array_equal(res.slack, ref.slack)
    for name in ("joint_angles", "tensions", "tip_pose", "residual"):
        np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=1e-12, atol=1e-15, err_msg=name)
    assert (res.residual[res.status == 0] < 1e-13).all()
    one = vnlkit.solve_displacements(m, _D_BATCH[0, 0].copy())  # the lean path, then the general one, then numpy
    alone = vnlkit.solve_displacements(m, _D_BATCH[0, 0], kernel="numpy")
    assert seen[1:] == [[6], [6]] and int(one.status) == 0 and bool(one.converged) and int(one.iterations) == 4
    np.testing.assert_allclose(one.joint_angles, alone.joint_angles, rtol=0, atol=1e-15)
    np.testing.assert_allclose(one.tip_pose, alone.tip_pose, rtol=0, atol=1e-15)
    np.testing.assert_allclose(one.tensions, alone.tensions, rtol=1e-12)
    assert float(one.residual) == float(alone.residual)


def test_friction_falls_back_on_continuation_in_the_coefficient(monkeypatch):
    # docs/model.md section 7, "With friction": Newton from the frictionless shape, and where that direct step fails,
    # the coefficients ramped in 4 (then 16) equal sub-steps, each from the last.  Newton is cut to one iteration on
    # chosen calls (a step that runs out of iterations); the ramped answer must be the direct one (the same branch),
    # and the iterations reported are every call's
    from vnlkit import _friction

    m = _paper2_springs()
    D = np.array([[2e-3, -1e-3, -1e-3, -1e-3], [3e-3, 0.0, -5e-4, 0.0]])
    direct = vnlkit.solve_displacements(m, D, friction=0.3)
    assert direct.status.tolist() == [0, 0] and direct.iterations.tolist() == [3, 3]
    real = _friction._newton

    def run(cut, rows=D):
        calls = []

        def newton(fun, phi0, tol, max_iter=60, **kw):
            out = real(fun, phi0, tol, max_iter=1 if len(calls) in cut else max_iter, **kw)
            calls.append((phi0.shape[0], bool(out[1].all()), out[2].tolist()))
            assert max_iter == 4 * 40  # each (sub-)step: 4 x max_iter iterations (40, the default)
            return out

        monkeypatch.setattr(_friction, "_newton", newton)
        return vnlkit.solve_displacements(m, rows, friction=0.3), calls

    for cut, n_calls in (({0}, 1 + 4), ({0, 2}, 1 + 4 + 16)):
        res, calls = run(cut)
        assert len(calls) == n_calls and [c[1] for c in calls] == [i not in cut for i in range(n_calls)]
        assert all(c[0] == 2 for c in calls)  # both rows in every call
        assert res.status.tolist() == [0, 0] and res.converged.tolist() == [True, True]
        np.testing.assert_array_equal(res.iterations, np.sum([c[2] for c in calls], axis=0))
        assert (res.iterations > direct.iterations).all()
        # (both converged to the solver's tolerance: achieved 1.8e-12 rad, 4e-12 relative)
        np.testing.assert_allclose(res.joint_angles, direct.joint_angles, rtol=0, atol=1e-11)
        np.testing.assert_allclose(res.tensions, direct.tensions, rtol=1e-10)
        np.testing.assert_allclose(res.span_tensions, direct.span_tensions, rtol=1e-10)
        assert (res.residual < 1e-12).all()
    res, calls = run(set(range(21)))  # every step runs out: not converged, flagged; one row raises
    assert len(calls) == 21 and res.status.tolist() == [vnlkit.Status.NOT_CONVERGED] * 2
    assert not res.converged.any() and np.isnan(res.joint_angles).all() and np.isnan(res.tensions).all()
    with pytest.raises(vnlkit.SolveError, match=r"^the displacement solve with friction did not converge$"):
        run(set(range(21)), D[0])


def test_elastic_tensions_name_inputs_that_are_not_numbers():
    m = planar()
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `displacements` to be real numbers, got list \[0\.001, 'x'\]$"):
        vnlkit.elastic_tensions(m, [1e-3, "x"], [0.0, 0.0])
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `joint_angles` to be real numbers, got list \[0\.0, None\]$"):
        vnlkit.elastic_tensions(m, [1e-3, 0.0], [0.0, None])
    # integers are numbers: the law at them (T0 + k (delta + dl), 0 where slack), as floats
    T = vnlkit.elastic_tensions(m, np.array([0, -1]), np.array([0, 0]))
    assert T.dtype == float and T.tolist() == [1.0, 0.0]


def test_a_friction_batch_keeps_its_shape_in_every_field():
    # a (2, 2) batch with friction: a slack row (its distal joints floppy), a taut one, a non-finite one, and the taut
    # one again; every per-row field has the batch shape, the counts are integers, and each row is its single solve
    m, d_slack, d = _slack_and_taut_rows()
    D = np.stack([np.stack([d_slack, d]), np.stack([np.array([np.nan, 0.0, 0.0, 0.0]), d])])
    res = vnlkit.solve_displacements(m, D, friction=0.1)
    S = vnlkit.Status
    assert res.status.tolist() == [[S.SLACK_JOINT, 0], [S.NONFINITE_DISPLACEMENT, 0]]
    for name in ("converged", "iterations", "residual", "stable", "min_eigenvalue"):
        assert np.shape(getattr(res, name)) == (2, 2), name
    assert res.iterations.dtype == np.int64 and res.converged.dtype == bool
    assert res.converged.tolist() == [[True, True], [False, True]]
    assert res._slack_joints.shape == (2, 2, 4) and res._slack_joints[0, 0].tolist() == [False, False, True, True]
    assert res.span_tensions.shape == (2, 2, 4, 4) and res.sliding.shape == (2, 2, 4)
    K = res.tendon_stiffness_matrix
    assert K.shape == (2, 2, 4, 4) and np.isnan(K[0, 0]).all() and np.isnan(K[1, 0]).all()
    assert [i for i, _ in res.errors()] == [(0, 0), (1, 0)]
    for i in ((0, 0), (0, 1), (1, 1)):
        one = vnlkit.solve_displacements(m, D[i], friction=0.1)
        assert int(one.status) == res.status[i] and one.iterations == res.iterations[i]
        assert one.residual == res.residual[i] and bool(one.stable) == bool(res.stable[i])
        np.testing.assert_array_equal(one.joint_angles, res.joint_angles[i])
        np.testing.assert_array_equal(one.tendon_stiffness_matrix, K[i])


# ------------------------------------------------------------------ the numpy Newton and continuation, step by step
def _record_newton(monkeypatch):
    """Every call of the numpy Newton (its arguments) with every energy evaluation it makes, in order."""
    from vnlkit import _actuation

    calls = []
    real_newton, real_eval = _actuation._newton, _actuation._Model.evaluate

    def newton(model, phi0, c, s, tol, max_iter, max_step):
        calls.append(dict(model=model, phi0=phi0.copy(), c=c.copy(), s=s.copy(), tol=tol, max_iter=max_iter,
                          max_step=max_step, evals=[]))
        out = real_newton(model, phi0, c, s, tol, max_iter, max_step)
        calls[-1]["out"] = tuple(np.copy(a) for a in out)  # (the caller updates its arrays in place)
        return out

    def evaluate(self, phi, c, s, hessian=True):
        out = real_eval(self, phi, c, s, hessian)
        if calls and "out" not in calls[-1]:
            calls[-1]["evals"].append(dict(phi=phi.copy(), hessian=hessian, U=out[0].copy(), G=out[1].copy(),
                                           H=None if out[2] is None else out[2].copy(), floor=self.floor.copy()))
        return out

    monkeypatch.setattr(_actuation, "_newton", newton)
    monkeypatch.setattr(_actuation._Model, "evaluate", evaluate)
    return calls, real_eval


def _check_newton_steps(call, real_eval):
    """docs/model.md section 7, "Solving": from each iterate x (one row here) with gradient G and Hessian H, the step
    dx solves (H + mu I) dx = -G, mu = 0 where the smallest eigenvalue lm of H's symmetric part exceeds 1e-9 of
    its mean |diagonal| d, else 1e-3 d - lm; dx is scaled so that no joint moves more than 0.25 rad; with a
    potential, t = 1, 1/2, 1/4, ... (at most 30 halvings) until U(x + t dx) <= U + 1e-4 t G.dx + 1e-13 |U|; the
    next iterate is x + t dx.  Returns how often the shift, the cap and a halving acted."""
    model, c, s = call["model"], call["c"], call["s"]
    its = [e for e in call["evals"] if e["hessian"]]
    seen = dict(shift=0, cap=0, halved=0)
    assert len(its) == int(call["out"][2][0]) + 1  # the iterates evaluated, the last one included
    for a, b in zip(its, its[1:]):
        G, H, U = a["G"], a["H"], a["U"]
        assert np.abs(G).max() >= max(call["tol"], float(a["floor"][0]))  # it went on: not converged yet
        Hs = 0.5 * (H + np.swapaxes(H, -1, -2))
        d = np.abs(np.diagonal(Hs, axis1=-2, axis2=-1)).mean(axis=-1)
        lm = np.linalg.eigvalsh(Hs)[..., 0]
        mu = np.where(lm > 1e-9 * d, 0.0, 1e-3 * d - lm)
        dx = -np.linalg.solve(H + mu[:, None, None] * np.eye(H.shape[-1]), G[..., None])[..., 0]
        big = np.abs(dx).max(axis=-1, keepdims=True)
        seen["shift"] += int(mu[0] > 0)
        seen["cap"] += int(big[0, 0] > call["max_step"])
        dx = dx * np.minimum(1.0, call["max_step"] / big)
        t = 1.0
        if model.potential:
            for _ in range(30):
                Ut = real_eval(model, a["phi"] + t * dx, c, s, hessian=False)[0]
                if Ut[0] <= U[0] + 1e-4 * t * float(G[0] @ dx[0]) + 1e-13 * abs(U[0]):
                    break
                t /= 2
        seen["halved"] += int(t < 1)
        np.testing.assert_allclose(b["phi"], a["phi"] + t * dx, rtol=1e-13, atol=1e-15)
    last = its[-1]
    conv = np.abs(last["G"]).max() < max(call["tol"], float(last["floor"][0]))
    assert bool(call["out"][1][0]) == conv
    return seen


@pytest.mark.parametrize("case", ["buckling column", "world-fixed moment", "no loads"])
def test_the_numpy_newton_and_continuation_take_the_documented_steps(case, monkeypatch):
    # every Newton step of the numpy path and every stage of its continuation against docs/model.md section 7
    # ("Solving"): the pretension state first (no loads, 4 x max_iter iterations, steps capped at 0.25 rad), then
    # lam from 1 / ramp_steps: a stage is accepted when Newton converges, no joint moves more than max_jump and it
    # does not land on an unstable equilibrium from a stable one (unless the step is down to min_step); an accepted
    # stage doubles the step (up to 1), a refused one halves it
    m, d = planar(2, T0=0.5), np.zeros(2)
    loads = {"buckling column": vnlkit.Loads(tip_force=(0.0, 0.005, -1.5)),
             "world-fixed moment": vnlkit.Loads(tip_moment=(0.02, 0.0, 0.0)), "no loads": None}[case]
    if loads is None:  # (unequal pretensions: the pretension state is bent, its stage takes steps)
        m, d = planar(3), np.array([1.5e-3, -2e-3])
        m = m.replace(tendon_pretensions=[1.5, 0.2])
    calls, real_eval = _record_newton(monkeypatch)
    ramp_steps = 1 if case == "buckling column" else 2  # (the default; the option)
    res = vnlkit.solve_displacements(m, d, loads=loads, kernel="numpy", ramp_steps=ramp_steps)
    assert int(res.status) == Status.OK and res.converged
    seen = dict(shift=0, cap=0, halved=0)
    for call in calls:
        for key, v in _check_newton_steps(call, real_eval).items():
            seen[key] += v
        assert call["max_step"] == 0.25 and call["phi0"].shape[0] == 1
    assert res.iterations == sum(int(c["out"][2][0]) for c in calls)
    # the stages
    first, ramp = calls[0], calls[1:]
    assert first["max_iter"] == 160 and not first["phi0"].any() and not first["s"].any()
    np.testing.assert_allclose(first["c"], [m.tendon_pretensions / m.tendon_stiffnesses])
    assert all(c["max_iter"] == 40 for c in ramp)
    lam, step, stable, phi = 0.0, 1.0 / ramp_steps, bool(first["out"][3][0] > 0), first["out"][0]
    refused = 0
    for c in ramp:
        target = min(1.0, lam + step)
        np.testing.assert_array_equal(c["phi0"], phi)
        np.testing.assert_allclose(c["c"], [m.tendon_pretensions / m.tendon_stiffnesses + target * d], rtol=1e-15)
        assert float(c["s"][0]) == (target if loads is not None else 0.0)
        x, cv, _, lm = c["out"]
        ok = bool(cv[0]) and np.abs(x - phi).max() <= 0.35 and (lm[0] > 0 or not stable or step <= 1 / 1024)
        if ok:
            lam, step, stable, phi = target, min(2 * step, 1.0), bool(lm[0] > 0), x
        else:
            step, refused = step / 2, refused + 1
    assert lam == 1.0
    if case == "buckling column":
        assert seen["shift"] and seen["cap"] and seen["halved"] and refused
    # the line search runs where the loads have a potential: no loads or forces, not a world-fixed moment
    assert all(c["model"].potential is (case != "world-fixed moment") for c in calls)


def test_tip_displacements_refuse_tensions_that_hold_no_joint_with_the_given_bound(monkeypatch):
    # displacements_for_tip turns the tip search's tensions into displacements only if every joint is held
    # (vnlkit.tensions_for_angles' rule, docs/model.md section 7): a search with min_tension=0 may end with every
    # tendon crossing a joint at 0 N. A stand-in search returns such tensions (tendons 1 and 3, the only ones
    # crossing joints 3 and 4, at 0 N); the error names the joints and the bound as given.
    import vnlkit._inverse as inv

    m = two_segments()
    pose = np.eye(4)
    calls = []

    def search(m_, position, orientation, min_tension, loads, **options):
        calls.append((min_tension, options))
        return inv.TipSolution(np.array([1.0, 0.0, 1.0, 0.0]), np.zeros(m.n_joints), pose, 0.0, 0.0, True, 1)

    monkeypatch.setattr(inv, "tensions_for_tip", search)
    with pytest.raises(vnlkit.InverseError) as err:
        vnlkit.displacements_for_tip(m, [0.0, 0.0, 0.05], min_tension=0.0, starts=3)
    assert str(err.value).startswith("with min_tension=0 N every tendon crossing joint(s) [3, 4] carries 0 N")
    np.testing.assert_array_equal(err.value.tensions, [1.0, 0.0, 1.0, 0.0])
    assert calls == [(0.0, {"starts": 3})]


def test_solve_path_passes_its_documented_defaults_to_the_path_solver(monkeypatch):
    # vnlkit.solve_path's max_iter = 60 Newton iterations an attempt and max_split = 8 splits of a step (its
    # docstring), for tensions and for displacements: a stand-in Newton fails every attempt after step 0, so step 1
    # is attempted 9 times from the last state and from the restart (the frictionless tension or displacement
    # equilibrium) before it raises
    from test_kill_friction import record_path_attempts

    m = vnlkit.load("paper-1").replace(tendon_stiffnesses=[2e3] * 2, tendon_pretensions=[1.0] * 2)
    for inputs in (dict(tensions=[[1.0, 1.0], [2.0, 1.0]]), dict(displacements=[[0.0, 0.0], [1e-3, 0.0]])):
        with monkeypatch.context() as mp:
            seen = record_path_attempts(mp)
            with pytest.raises(vnlkit.SolveError, match=r"^solve_path: step 1 did not converge"):
                vnlkit.solve_path(m, **inputs, friction=0.1, kernel="numpy")
        assert [a["max_iter"] for a in seen] == [60] * (1 + 2 * 9), inputs


def test_rows_handed_to_the_reference_keep_the_given_stiffnesses_and_pretensions(monkeypatch):
    # as above, with stiffnesses= and pretensions= that are not the manipulator's: the rows the kernel gives up on
    # are solved by the reference with the same springs (the reference solve of the whole batch with them)
    m = _paper2_springs()
    k = np.array([3e3, 1.5e3, 2.5e3, 1e3])
    T0 = np.array([0.7, 1.2, 0.4, 0.9])
    assert not (np.allclose(k, m.tendon_stiffnesses) or np.allclose(T0, m.tendon_pretensions))
    seen = _kernel_with_two_iterations(monkeypatch)
    D = _D_BATCH[~np.isnan(_D_BATCH).any(axis=-1)]
    res = vnlkit.solve_displacements(m, D, stiffnesses=k, pretensions=T0)
    assert 6 in seen[0]  # some rows handed over
    ref = vnlkit.solve_displacements(m, D, kernel="numpy", stiffnesses=k, pretensions=T0)
    assert res.status.tolist() == ref.status.tolist()
    for name in ("joint_angles", "tensions"):
        np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=1e-12, atol=1e-15, err_msg=name)
    np.testing.assert_array_equal(res.stiffnesses, k)
    np.testing.assert_array_equal(res.pretensions, T0)


def test_the_continuations_documented_options_reach_it_with_and_without_friction(monkeypatch):
    # solve_displacements' numpy path runs the continuation with its options: the documented defaults (40 Newton
    # iterations a step, 1 ramp step, 0.35 rad largest jump, 1/1024 smallest step, tol 1e-13) or the ones given;
    # with friction the frictionless start is solved with the same options (the docstring)
    from vnlkit import _actuation

    real = _actuation._continuation
    seen = []

    def recorder(model, c0, dc, loads_on, **kw):
        seen.append(kw)
        return real(model, c0, dc, loads_on, **kw)

    monkeypatch.setattr(_actuation, "_continuation", recorder)
    m = _paper2_springs()
    D = np.array([1e-3, -1e-3, -1e-3, -1e-3])
    vnlkit.solve_displacements(m, D, kernel="numpy")
    assert seen == [dict(tol=1e-13, max_iter=40, ramp_steps=1, max_jump=0.35, min_step=1.0 / 1024)]
    given = dict(tol=1e-12, max_iter=30, ramp_steps=3, max_jump=0.2, min_step=1.0 / 512)
    for friction in (None, 0.05):
        seen.clear()
        vnlkit.solve_displacements(m, D, kernel="numpy", friction=friction, **given)
        assert seen == [given], friction


class _Scripted:
    """A stand-in energy for the numpy Newton: ``U, G, H`` of one row given by ``point(x) -> (U, G, H)`` (any
    numbers: they need not be consistent), no round-off floor, the symmetric part's smallest eigenvalue."""

    def __init__(self, point, potential=True):
        self.point, self.potential = point, potential

    def evaluate(self, phi, c, s, hessian=True):
        out = [self.point(x) for x in phi]
        U = np.array([o[0] for o in out], dtype=float)
        G = np.array([o[1] for o in out], dtype=float)
        H = np.array([o[2] for o in out], dtype=float) if hessian else None
        self.floor = np.zeros(len(phi))
        return U, G, H, None, None

    def min_eig(self, H, taut):
        return np.linalg.eigvalsh(0.5 * (H + np.swapaxes(H, -1, -2)))[..., 0]


def _scripted_newton(point, x0, potential=True, tol=1e-12, max_iter=5, max_step=10.0):
    from vnlkit._actuation import _newton

    x0 = np.atleast_1d(np.asarray(x0, float))[None]
    phi, conv, it, lam = _newton(_Scripted(point, potential), x0, np.zeros((1, 1)), np.zeros(1), tol, max_iter,
                                 max_step)
    return phi[0], bool(conv[0]), int(it[0])


@pytest.mark.parametrize("name", ["increase", "halved", "large U", "30 halvings", "at the threshold", "tiny slope"])
def test_the_numpy_newtons_line_search_is_the_documented_armijo_rule(name):
    # docs/model.md section 7 ("Solving"): t = 1, 1/2, 1/4, ... (at most 30 halvings) until
    # U(x + t dx) <= U + 1e-4 t G.dx + 1e-13 |U| (+ 1e-300, for U = 0), then x + t dx. One joint, G = g, H = 1 at the
    # start (dx = -g, slope -g^2) and G = 0 wherever the search lands; U at the trial points is scripted so that
    # each case sits between this rule and a near miss of it.
    g, U0, trials = {
        "increase": (1.0, 0.0, {-1.0: 0.5e-4, -0.5: -1.0}),  # U rises 0.5e-4 < 1e-4 |slope| at t = 1: refused
        "halved": (1.0, 0.0, {-1.0: 1.0, -0.5: -1e-4, -0.25: -1.0}),  # t = 1/2 needs 0.5e-4 of decrease, not 2e-4
        "large U": (1e-6, 1e6, {-1e-6: 1e6 + 5e-8, -0.5e-6: 0.0}),  # 1e-13 |U| = 1e-7 of slack: accepted
        "30 halvings": (1.0, 0.0, {}),  # every trial refused: the step after 30 halvings, t = 2^-30
        "at the threshold": (1.0, 0.0, {-1.0: -1e-4, -0.5: -1.0}),  # exactly U + 1e-4 t G.dx: accepted
        "tiny slope": (1e-160, 0.0, {-1e-160: 0.0, -0.5e-160: -1.0}),  # slope -1e-320, U = 0: the 1e-300 accepts
    }[name]
    want = {"increase": -0.5, "halved": -0.5, "large U": -1e-6, "30 halvings": -(2.0 ** -30),
            "at the threshold": -1.0, "tiny slope": -1e-160}[name]

    def point(x):
        x = float(x[0])
        if x == 0.0:
            return U0, [g], [[1.0]]
        return trials.get(x, 1.0), [0.0], [[1.0]]  # (1.0: above U0 + anything the rule allows, refused)

    x, conv, it = _scripted_newton(point, 0.0, tol=1e-200)
    assert float(x[0]) == want and conv and it == 1


def test_the_numpy_newtons_shift_reads_the_symmetric_part_and_its_relative_threshold():
    # docs/model.md section 7: (H + mu I) dx = -G with mu = 0 where the smallest eigenvalue lm of H's symmetric
    # part exceeds 1e-9 of its mean |diagonal| d, else mu = 1e-3 d - lm; no line search without a potential.
    # (a) H = [[1, 0], [-4, 1]] (not symmetric): symmetric part [[1, -2], [-2, 1]], lm = -1, d = 1, mu = 1.001
    H = np.array([[1.0, 0.0], [-4.0, 1.0]])
    G = np.array([1.0, 1.0])
    mu = 1e-3 * 1.0 + 1.0
    want = -np.linalg.solve(H + mu * np.eye(2), G)
    x, _, _ = _scripted_newton(lambda x: (0.0, G if not x.any() else [0.0, 0.0], H), [0.0, 0.0], potential=False)
    np.testing.assert_allclose(x, want, rtol=1e-15)
    # (b) H = diag(2e6, 1e-6): positive definite, but lm = 1e-6 < 1e-9 d (d = 1e6): shifted by 1e-3 d - lm
    H = np.diag([2e6, 1e-6])
    G = np.array([0.0, 1e-4])
    mu = 1e-3 * np.abs(np.diag(H)).mean() - 1e-6
    want = -np.linalg.solve(H + mu * np.eye(2), G)
    x, _, _ = _scripted_newton(lambda x: (0.0 if not x.any() else -1.0, G if not x.any() else [0.0, 0.0], H),
                               [0.0, 0.0])
    np.testing.assert_allclose(x, want, rtol=1e-15)


def _reference_stages(lam0, stage, ramp_steps, max_jump, min_step):
    """docs/model.md section 7 ("Solving"), the continuation's rules for one row, written again with scalars:
    the start is stable where the pretension state's smallest eigenvalue lam0 is > 0 (or not finite); a stage to
    ``target = min(1, lam + step)`` is accepted when Newton converges, no joint moves more than ``max_jump`` and it
    does not go from a stable state to an unstable one (unless ``step <= min_step``); accepted: the step doubles (at
    most 1), refused: it halves, and the row fails below ``min_step``.  ``stage(target) -> (x, conv, lm)``."""
    stable = bool(lam0 > 0) if np.isfinite(lam0) else True
    lam, step, phi, targets = 0.0, 1.0 / ramp_steps, 0.0, []
    while lam < 1.0:
        target = min(1.0, lam + step)
        targets.append(target)
        x, conv, lm = stage(target)
        if conv and abs(x - phi) <= max_jump and (lm > 0 or not stable or step <= min_step):
            lam, stable, phi, step = target, lm > 0, x, min(2 * step, 1.0)
        else:
            step /= 2
            if step < min_step:
                return targets, False
    return targets, True


@pytest.mark.parametrize("lam0, stages, ramp_steps", [
    (0.5, {1.0: (0.1, True, -1.0)}, 1),  # a stable start refuses an unstable stage until it is small enough
    (-0.5, {1.0: (0.1, True, -1.0)}, 1),  # an unstable start accepts it
    (0.0, {1.0: (0.1, True, -1.0)}, 1),  # lam0 = 0 is not stable
    (np.nan, {1.0: (0.1, True, -1.0)}, 1),  # nor undefined: taken as stable
    (0.5, {1.0: (0.1, True, 0.0)}, 1),  # lm = 0 is not stable
    (0.5, {1.0: (0.35, True, 1.0)}, 1),  # a jump of exactly max_jump is accepted
    (0.5, {1.0: (0.36, True, 1.0), 0.5: (0.2, True, 1.0)}, 1),  # a larger one is not
    (0.5, {1.0: (0.1, True, -1.0), 0.5: (0.05, True, 1.0)}, 2),  # stable, then unstable from a stable state
    (0.5, {}, 4),  # every stage accepted: the step doubles from 1/4
    (0.5, {1.0: (0.1, False, 1.0)}, 1),  # Newton never converges at the end: the row fails below min_step
])
def test_the_continuations_stages_follow_the_documented_rules(lam0, stages, ramp_steps, monkeypatch):
    # a stand-in Newton hands back, for each stage's target, a chosen state (the joint's angle, converged, the
    # smallest eigenvalue; by default 0.1 x target, converged and stable); the targets the continuation asks for and
    # its verdict are the reference's
    from types import SimpleNamespace

    from vnlkit import _actuation

    calls = []

    def stage(target):
        return stages.get(target, (0.1 * target, True, 1.0))

    def newton(model, phi0, c, s, tol, max_iter, max_step):
        calls.append(dict(c=float(c[0, 0]), s=float(s[0]), max_iter=max_iter, max_step=max_step,
                          phi0=float(phi0[0, 0])))
        if len(calls) == 1:  # the pretension state: straight, its eigenvalue lam0
            return np.zeros((1, 1)), np.array([True]), np.array([3]), np.array([lam0])
        x, conv, lm = stage(float(c[0, 0]))
        return np.array([[x]]), np.array([conv]), np.array([2]), np.array([lm])

    monkeypatch.setattr(_actuation, "_newton", newton)
    model = SimpleNamespace(m=SimpleNamespace(n_joints=1))
    min_step = 1.0 / 64
    phi, ok, total = _actuation._continuation(model, np.zeros((1, 1)), np.ones((1, 1)), True, tol=1e-13,
                                              max_iter=40, ramp_steps=ramp_steps, max_jump=0.35, min_step=min_step)
    targets, want_ok = _reference_stages(lam0, stage, ramp_steps, 0.35, min_step)
    assert [c["c"] for c in calls[1:]] == targets and [c["s"] for c in calls[1:]] == targets
    assert bool(ok[0]) == want_ok and int(total[0]) == 3 + 2 * len(targets)
    assert calls[0]["max_iter"] == 160 and all(c["max_iter"] == 40 for c in calls[1:])
    assert all(c["max_step"] == 0.25 for c in calls)
    if want_ok:
        assert float(phi[0, 0]) == stage(1.0)[0]


def test_the_numpy_newtons_round_off_floor_is_the_documented_sum():
    # docs/model.md section 7 ("Solving"): the floor 8 eps sum_jk (k_j (|c_j| + sum_i (g_ji + g0_ji)) + T_j) |g'_jk|
    # over the taut tendons, by hand from the span terms, on rows with a slack tendon (tendon 1 paid out)
    from vnlkit import _faces
    from vnlkit._actuation import _Model

    m = _paper2_springs()
    k = m.tendon_stiffnesses
    phi = np.array([np.linspace(0.05, -0.1, m.n_joints), np.linspace(0.3, 0.02, m.n_joints)])
    c = m.tendon_pretensions / k + np.array([[1e-3, -5e-3, 0.0, 2e-4], [2e-3, -5e-3, 1e-3, 3e-3]])
    model = _Model(m, k, None)
    _, _, _, T, taut = model.evaluate(phi, c, np.zeros(2))
    g, g1, _ = _faces.span_terms(m, phi)
    g0 = _faces.span_terms(m, np.zeros((1, m.n_joints)))[0]
    e = c + (g - g0).sum(axis=-1)
    assert (e[:, 1] < 0).all() and (e[:, [0, 2, 3]] > 0).all() and (taut == (e > 0)).all()
    ulp = 8 * np.finfo(float).eps * np.where(e > 0, k * (np.abs(c) + (g + g0).sum(axis=-1)) + k * np.maximum(e, 0), 0)
    want = (ulp[:, :, None] * np.abs(g1)).sum(axis=(1, 2))
    np.testing.assert_allclose(model.floor, want, rtol=1e-14)


def test_stability_under_a_world_fixed_moment_reads_the_symmetric_part_of_the_stiffness():
    # a world-fixed tip moment makes the tangent stiffness dG/dphi non-symmetric (2.3e-3 of 0.064 N m/rad here):
    # .min_eigenvalue is the smallest eigenvalue of its symmetric part (the DisplacementEquilibrium docstring),
    # checked against central differences (h = 1e-6 rad) of the joint balance G (achieved 6.5e-13 N m/rad)
    from vnlkit._actuation import _Model

    m = _paper2_springs()
    load = vnlkit.Loads(tip_moment=(0.004, 0.003, 0.002))
    D = np.array([1e-3, -1e-3, 5e-4, -5e-4])
    res = vnlkit.solve_displacements(m, D, loads=load)
    assert int(res.status) == Status.OK
    model = _Model(m, m.tendon_stiffnesses, load)
    phi, c, s = res.joint_angles[None], (m.tendon_pretensions / m.tendon_stiffnesses + D)[None], np.ones(1)
    h, E = 1e-6, np.eye(m.n_joints)
    J = np.stack([(model.evaluate(phi + h * E[i], c, s)[1] - model.evaluate(phi - h * E[i], c, s)[1])[0] / (2 * h)
                  for i in range(m.n_joints)], axis=1)
    assert np.abs(J - J.T).max() > 1e-3
    want = np.linalg.eigvalsh(0.5 * (J + J.T))[0]
    assert float(res.min_eigenvalue) == pytest.approx(want, rel=0, abs=1e-10) and bool(res.stable)


def test_the_friction_newtons_tolerance_has_a_round_off_floor(monkeypatch):
    # with friction a row is converged at max|G| < max(tol, 1e-13 S d), S the larger of the frictionless start's
    # tension sum and the pretensions' sum, d the largest tendon offset (N m): with tol = 0 the floor alone stops
    # Newton, and the rows converge
    from vnlkit import _friction

    m = _paper2_springs()
    D = np.array([[2e-3, -1e-3, -1e-3, -1e-3], [3e-3, 0.0, -5e-4, 0.0]])
    start = vnlkit.solve_displacements(m, D)
    S = np.maximum(start.tensions.sum(axis=1), m.tendon_pretensions.sum())
    want = 1e-13 * S * np.max(m.tendon_offsets)
    real, seen = _friction._newton, []

    def newton(fun, phi0, tol, max_iter=60, **kw):
        seen.append(np.array(tol))
        return real(fun, phi0, tol, max_iter=max_iter, **kw)

    monkeypatch.setattr(_friction, "_newton", newton)
    res = vnlkit.solve_displacements(m, D, friction=0.3, tol=0.0)
    assert res.status.tolist() == [0, 0] and res.converged.all() and (res.residual < want).all()
    np.testing.assert_allclose(seen[0], want, rtol=1e-12)
