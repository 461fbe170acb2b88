"""Mutation survivors of ``vnlkit._loaded`` (scripts/mutation): the loaded solver's options, flags and limits.

Expected values: the numpy Newton continuation and the compiled one (``_kernels_loaded``) are two
implementations of one algorithm, so they must agree on every row's angles, iteration count and flags for
every option (docs/model.md, "Loads"); converged states are checked against finite differences of a
potential built from kinematics alone (``test_loads.potential``); flags follow docs/conventions.md; the
reasons are the module's own sentences.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import Loads, Status
from vnlkit import _loaded
from vnlkit._loads import loaded_contacts, stability

from conftest import forbidden
from test_loads import fd_gradient, potential

LOADS = Loads(gravity=(0.0, 0.0, -9.81), tip_force=(0.02, 0.01, -0.01))


def _batch(m, rows=6, seed=0):
    return np.random.default_rng(seed).uniform(0.2, 3.0, (rows, m.n_tendons))


@pytest.mark.parametrize("options", [{}, {"ramp_steps": 4}, {"tol": 1e-9, "max_iter": 6}, {"max_jump": 0.05},
                                     {"min_step": 0.25, "ramp_steps": 2}])
def test_numpy_and_compiled_continuations_agree_for_every_option(options):
    m = vnlkit.load("paper-6")
    T = _batch(m)
    a = vnlkit.solve(m, T, loads=LOADS, kernel="numpy", **options)
    b = vnlkit.solve(m, T, loads=LOADS, **options)
    assert a.status.tolist() == b.status.tolist() == [0] * 6
    np.testing.assert_array_equal(a.iterations, b.iterations)
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-10)
    tol = options.get("tol", 1e-12)
    assert (a.residual < tol).all() and (b.residual < tol).all() and a.converged.all()
    # a stationary point of the potential (finite differences, h = 1e-6: to ~1e-9 N m)
    for r in (0, 3):
        g = fd_gradient(lambda x: potential(m, T[r], x, LOADS), a.joint_angles[r])
        assert np.abs(g).max() < 1e-8 + 10 * tol


def test_options_change_the_search_not_the_answer():
    m = vnlkit.load("paper-6")
    T = _batch(m, 3, 1)
    base = vnlkit.solve(m, T, loads=LOADS, kernel="numpy")
    ramped = vnlkit.solve(m, T, loads=LOADS, kernel="numpy", ramp_steps=5)
    assert (ramped.iterations > base.iterations).all()  # five load steps, each at least one Newton iteration
    assert (ramped.iterations >= 5).all()
    np.testing.assert_allclose(ramped.joint_angles, base.joint_angles, rtol=0, atol=1e-11)
    loose = vnlkit.solve(m, T, loads=LOADS, kernel="numpy", tol=1e-4)
    assert (loose.iterations < base.iterations).all() and (loose.residual < 1e-4).all()
    assert (loose.residual > 1e-14).any()


def test_flagged_rows_keep_the_solvers_record_and_nan_elsewhere():
    m = vnlkit.load("paper-6")
    T = _batch(m, 4, 2)
    T[1, 0] = -1.0
    T[3, 2] = np.nan
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, T, loads=LOADS, kernel=kernel)
        assert res.method == "loaded" and res.loads == LOADS
        assert res.status.tolist() == [0, Status.NEGATIVE_TENSION, 0, Status.NONFINITE_TENSION]
        assert res.converged.tolist() == [True, False, True, False]
        assert res.iterations[[1, 3]].tolist() == [0, 0] and (res.iterations[[0, 2]] > 0).all()
        assert np.isnan(res.residual[[1, 3]]).all() and (res.residual[[0, 2]] < 1e-12).all()
        assert res.reason.tolist() == [""] * 4
        assert np.isnan(res.joint_angles[[1, 3]]).all() and np.isnan(res.contact_forces[[1, 3]]).all()
        np.testing.assert_array_equal(res.input_tensions, T)
        good = vnlkit.solve(m, T[[0, 2]], loads=LOADS, kernel=kernel)
        np.testing.assert_allclose(res.joint_angles[[0, 2]], good.joint_angles, rtol=0, atol=1e-13)
        # the loaded contact loads at the returned angles
        f, M = loaded_contacts(m, T[[0, 2]], good.joint_angles, LOADS)
        np.testing.assert_allclose(res.contact_forces[[0, 2]], f, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(res.contact_moments[[0, 2]], M, rtol=1e-12, atol=1e-15)
        st, ev = stability(m, T[[0, 2]], good.joint_angles, LOADS)
        np.testing.assert_allclose(res.min_eigenvalue[[0, 2]], ev, rtol=1e-10)
        assert res.stable[[0, 2]].all() and not res.stable[[1, 3]].any()


def test_a_single_row_carries_scalars_and_an_empty_reason():
    m = vnlkit.load("paper-1")
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, [1.0, 2.0], loads=LOADS, kernel=kernel)
        assert res.reason == "" and res.status.shape == () and bool(res.converged)
        assert res.joint_angles.shape == (9,) and res.tip_pose.shape == (4, 4)
        assert int(res.iterations) > 0 and float(res.residual) < 1e-12


MOMENT = Loads(tip_moment=(1.0, 0.0, 0.0))  # 1 N m about paper-1's rolling axis: 100x what its tendons hold
REASON = ("no stable equilibrium found: the continuation held the stable branch to {lam} of the load; a "
          "trust-region descent of the potential at the full load, from there and from the load-free state, ran "
          "past |phi| = 360 deg (the loads do more work than the tendons can store); the load exceeds what the "
          "tendons can hold: at the last state tried its moment about joint 1 is 1 N m, the tendons crossing it "
          "make at most {cap} N m at any angle")


def test_an_impossible_load_gives_the_whole_reason_on_both_kernels():
    m = vnlkit.load("paper-1")
    T = np.array([[1.0, 1.0]])
    r = m.curve_radii[0]
    psi = np.arcsin(m.lateral_offsets[:, 0] / r)
    cap = r * abs(np.sum(T[0] * np.exp(1j * psi)))  # the tendon moment's amplitude (docs/model.md)
    out = []
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, T, loads=MOMENT, kernel=kernel)
        assert res.status.tolist() == [Status.NOT_CONVERGED] and not res.converged[0]
        assert np.isnan(res.joint_angles).all() and np.isnan(res.tip_pose).all()
        reason = res.reason[0]
        lam = reason.split("stable branch to ")[1].split(" of the load")[0]
        assert lam.endswith("%") and 0 < float(lam[:-1]) < 5  # 1 % of 1 N m is what the tendons hold
        assert reason == REASON.format(lam=lam, cap=f"{cap:.3g}")
        out.append(res)
        with pytest.raises(vnlkit.SolveError) as info:
            vnlkit.solve(m, T[0], loads=MOMENT, kernel=kernel)
        assert str(info.value) == "the loaded solve did not converge: " + reason
    np.testing.assert_array_equal(out[0].iterations, out[1].iterations)


def test_descent_limits():
    """_descend's documented limits: ``max_iter``, the ``bound`` on |phi| and the iteration count per row."""
    m = vnlkit.load("paper-1")
    T = np.array([[1.0, 1.0], [1.0, 1.0]])
    one = np.ones(2)
    far = np.zeros((2, 9))
    loads = Loads(tip_force=(0.0, 0.05, 0.0))
    x, conv, its, res, left = _loaded._descend(m, T, far, loads, one, 1e-12)
    assert conv.all() and (res < 1e-12).all() and not left.any() and (its > 2).all()
    np.testing.assert_allclose(x[0], vnlkit.solve(m, T[0], loads=loads).joint_angles, rtol=0, atol=1e-9)
    x2, conv2, its2, _, _ = _loaded._descend(m, T, far, loads, one, 1e-12, max_iter=2)
    assert not conv2.any() and (its2 == 2).all()
    # a step never leaves |phi| <= bound: under the impossible moment the rows stop at the bound, flagged
    x3, conv3, _, _, left3 = _loaded._descend(m, T, far, MOMENT, one, 1e-12, bound=0.5)
    assert left3.all() and not conv3.any() and (np.abs(x3) <= 0.5).all()
    # at scale 0 the loads vanish: the load-free closed form, found from straight
    x4, conv4, _, _, _ = _loaded._descend(m, T, far, MOMENT, np.zeros(2), 1e-12)
    assert conv4.all()
    np.testing.assert_allclose(x4[0], vnlkit.solve(m, T[0]).joint_angles, rtol=0, atol=1e-9)


def test_kernel_numpy_runs_no_compiled_code_anywhere_in_the_loaded_solver(monkeypatch):
    """``kernel="numpy"`` is the reference path: the continuation, Newton, the snap-through descent and the
    no-equilibrium diagnosis all stay in numpy (each compiled entry point is replaced by one that fails), and
    the answers are those of the compiled path (checked elsewhere to 1e-12)."""
    from vnlkit import _kernels, _kernels_loaded

    from test_loads_robust import FOLD, _case

    cases = [_case(FOLD), (vnlkit.load("paper-1"), np.array([1.0, 1.0]), MOMENT),
             (vnlkit.load("paper-6"), _batch(vnlkit.load("paper-6"), rows=3)[0], LOADS)]
    ref = [vnlkit.solve(m, np.stack([T, T]), loads=loads) for m, T, loads in cases]  # compiled
    for owner, name in ((_kernels, "closed_form_batch"), (_kernels_loaded, "loaded_terms"),
                        (_kernels_loaded, "continuation")):
        monkeypatch.setattr(owner, name, forbidden(f"{name} on the numpy path"))
    for (m, T, loads), r in zip(cases, ref):
        res = vnlkit.solve(m, np.stack([T, T]), loads=loads, kernel="numpy")
        assert res.status.tolist() == r.status.tolist()
        np.testing.assert_allclose(res.joint_angles, r.joint_angles, rtol=0, atol=1e-10, equal_nan=True)


def test_the_compiled_result_is_the_equilibrium_the_general_path_builds(monkeypatch):
    """``solve_loaded_compiled``: its guard hands shapes it cannot take to the general path (None, None), names
    text input, and builds the result field for field as the general path does (status int8, converged bool,
    reason ``""`` -- a str for one row, an object array for a batch -- and the tip pose from the kernel's pass)."""
    from vnlkit import _kinematics

    m = vnlkit.load("paper-6")
    T = _batch(m, rows=3)
    assert _loaded.solve_loaded_compiled(m, T[:, :5], LOADS) == (None, None)  # 5 tensions for 8 tendons
    assert _loaded.solve_loaded_compiled(m, np.float64(1.0), LOADS) == (None, None)
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be real numbers, got str 'abc'$"):
        _loaded.solve_loaded_compiled(m, "abc", LOADS)
    for rows in (T, T[0]):
        res, continued = _loaded.solve_loaded_compiled(m, rows, LOADS)
        ref = vnlkit.solve(m, rows, loads=LOADS, kernel="numpy")
        assert res is not None and continued is not None
        assert res.status.dtype == np.int8 and res.status.shape == rows.shape[:-1] and not res.status.any()
        assert res.converged.dtype == bool and res.converged.all()
        if rows.ndim == 1:
            assert type(res.reason) is str and res.reason == ""
        else:
            assert res.reason.dtype == object and res.reason.tolist() == ["", "", ""]
        with monkeypatch.context() as mp:
            mp.setattr(_kinematics, "tip_pose", forbidden("the tip pose's recomputation"))
            pose = res.tip_pose
        np.testing.assert_allclose(pose, ref.tip_pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-10)


def test_an_unreachable_tolerance_gives_the_plain_reason_on_both_kernels():
    """max|G| < 1e-30 N m is below round-off: every row ends NOT_CONVERGED next to the (stable) equilibrium, whose
    reason is the plain "stopped at" sentence with its residual, and no over-capacity clause (0.01 N is far inside
    what 1 N tendons hold)."""
    m = vnlkit.load("paper-1")
    load = Loads(tip_force=(0.0, 0.01, 0.0))
    head = ("no stable equilibrium found: the continuation held the stable branch to 0.0% of the load; a trust-region "
            "descent of the potential at the full load, from there and from the load-free state, stopped at max|G| = ")
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, [[1.0, 1.0]], loads=load, tol=1e-30, kernel=kernel)
        assert res.status.tolist() == [Status.NOT_CONVERGED]
        reason = res.reason[0]
        assert reason.startswith(head) and reason.endswith(" N m"), reason
        assert 0 < float(reason[len(head):-len(" N m")]) < 1e-12  # the round-off floor of the balance
