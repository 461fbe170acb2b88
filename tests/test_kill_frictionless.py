"""Mutation survivors of ``vnlkit._frictionless`` (scripts/mutation): which solver serves a call, and the
flagged-row rule on what each returns.

Expected values: the paths are compared with each other (the compiled kernel, the numpy pass, the paper's
recursion, the decoupled general-face solver and the general recursion are separate implementations); the
status codes and NaN/False rules are those of docs/conventions.md; messages are the module's own wording.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import vnlkit
from vnlkit import Circle, Ellipse, Loads, Status
from vnlkit._frictionless import solve_frictionless

from conftest import counted, forbidden, random_manipulator


def _bad_batch(m):
    """A (2, 3, n_tendons) batch: good rows, a negative, a NaN, a slack row and one out of vnlkit's range."""
    T = np.random.default_rng(1).uniform(0.2, 3.0, (2, 3, m.n_tendons))
    T[0, 1, 0] = -1.0
    T[1, 0, 1] = np.nan
    T[1, 2] = 0.0
    T[0, 2, 0] = 2e12
    return T


EXPECTED = [[0, Status.NEGATIVE_TENSION, Status.TENSION_OUT_OF_RANGE],
            [Status.NONFINITE_TENSION, 0, Status.SLACK_JOINT]]


@pytest.mark.parametrize("kw", [{}, {"kernel": "numpy"}, {"method": "recursion"},
                                {"method": "closed_form", "kernel": "numpy"}])
def test_every_load_free_circle_path_flags_the_same_rows_the_same_way(kw):
    m = vnlkit.load("paper-6")
    T = _bad_batch(m)
    res = solve_frictionless(m, T, **kw)
    ref = vnlkit.solve(m, T, method="recursion")  # the paper's recursion: a separate implementation
    assert res.status.tolist() == EXPECTED and res.status.dtype == np.int8
    bad = res.status != 0
    assert res.joint_angles.shape == (2, 3, 9) and res.tip_pose.shape == (2, 3, 4, 4)
    assert np.isnan(res.joint_angles[bad]).all() and np.isnan(res.tip_pose[bad]).all()
    assert np.isnan(res.tensions[bad]).all() and np.isnan(res.contact_forces[bad]).all()
    np.testing.assert_array_equal(res.tensions[~bad], T[~bad])
    np.testing.assert_array_equal(res.input_tensions, T)  # the given tensions, bad rows included
    np.testing.assert_allclose(res.joint_angles[~bad], ref.joint_angles[~bad], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.tip_pose[~bad], ref.tip_pose[~bad], rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.contact_forces[~bad], ref.contact_forces[~bad], rtol=0, atol=1e-11)
    assert res.method == kw.get("method", "closed_form").replace("auto", "closed_form")
    assert res.loads is None  # paper-6 has no [loads]: none given, none stored


def test_a_good_batch_keeps_no_input_tensions_and_the_given_zero_loads():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(2).uniform(0.2, 3.0, (4, 8))
    for kw in ({}, {"kernel": "numpy"}, {"method": "recursion"}):
        res = solve_frictionless(m, T, loads=Loads(), **kw)
        assert res.status.tolist() == [0] * 4 and res.valid.all()
        assert getattr(res, "input_tensions", None) is None
        assert res.loads == Loads()
        np.testing.assert_array_equal(res.tensions, T)


@pytest.mark.parametrize("kw", [{}, {"kernel": "numpy"}, {"method": "recursion"}])
def test_single_bad_rows_raise_the_rows_description(kw):
    m = vnlkit.load("paper-1")
    for T, start in [([-1.0, 1.0], "tensions[0] is -1 N; tensions must be >= 0"),
                     ([np.nan, 1.0], "tensions[0] is nan; tensions must be finite"),
                     ([0.0, 0.0], "joint 1 is left with no tension"), ([1.0, 2e12], "tensions[1] is 2e+12 N")]:
        with pytest.raises(vnlkit.TensionError) as info:
            solve_frictionless(m, T, **kw)
        assert str(info.value).startswith(start)


def test_a_wrong_tension_shape_is_named_on_the_kernel_paths():
    m = vnlkit.load("paper-1")
    for kw in ({}, {"kernel": "numpy"}):
        for bad in ([1.0, 2.0, 3.0], 1.0):
            with pytest.raises(vnlkit.ShapeError, match=r"tensions"):
                solve_frictionless(m, bad, **kw)


def test_bad_options_are_named():
    m = vnlkit.load("paper-1")
    with pytest.raises(ValueError, match=r"^Expected `kernel` to be one of 'auto', 'numba', 'numpy', got 'fast'$"):
        solve_frictionless(m, [1.0, 1.0], kernel="fast")
    with pytest.raises(ValueError, match=r"^Expected `method` to be one of 'auto', 'closed_form', 'recursion', "
                                         r"'loaded', got 'newton'$"):
        solve_frictionless(m, [1.0, 1.0], method="newton")
    with pytest.raises(ValueError, match=r"^method='recursion' is load-free \(the paper's model\); with loads use "
                                         r"'auto' or 'loaded', or pass loads=vnlkit.Loads\(\) to solve without them$"):
        solve_frictionless(m, [1.0, 1.0], method="recursion", loads=Loads(tip_force=(0, 0.01, 0)))
    with pytest.raises(TypeError, match=r"^options \['tol'\] apply only to loaded solves$"):
        solve_frictionless(m, [1.0, 1.0], tol=1e-9)


def test_loads_from_the_file_are_used_unless_others_are_given():
    m0 = vnlkit.load("paper-1")
    load = Loads(tip_force=(0.0, 0.01, 0.0))
    m = m0.replace(loads=load)
    T = [1.0, 1.0]
    a = solve_frictionless(m, T)  # the manipulator's loads
    b = solve_frictionless(m0, T, loads=load)
    c = solve_frictionless(m, T, loads=Loads())  # forced load-free
    assert a.method == b.method == "loaded" and c.method == "closed_form"
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-13)
    np.testing.assert_allclose(c.joint_angles, solve_frictionless(m0, T).joint_angles, rtol=0, atol=0)
    assert np.abs(a.joint_angles - c.joint_angles).max() > 1e-3
    # the numpy loaded path and the compiled one agree (two implementations of the Newton solve)
    d = solve_frictionless(m0, T, loads=load, kernel="numpy")
    np.testing.assert_allclose(d.joint_angles, b.joint_angles, rtol=0, atol=1e-10)


def _faces_manipulator():
    m = random_manipulator(np.random.default_rng(5), n_joints=3, n_tendons=3)
    c = float(m.disk_radii.max())
    faces = [(Circle(1.1 * c), Circle(1.6 * c)), (Ellipse(1.15 * c, 0.8 * c), Circle(1.3 * c)),
             (Ellipse(1.2 * c, 1.1 * c), Ellipse(1.1 * c, 1.4 * c))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=faces, disk_lengths=m.disk_lengths + 2 * c, tendon_end_disks=np.full(3, 3))


@pytest.mark.parametrize("kw, method", [({}, "decoupled"), ({"kernel": "numpy"}, "decoupled"),
                                        ({"method": "recursion"}, "recursion")])
def test_general_faces_paths_agree_and_flag_rows(kw, method):
    m = _faces_manipulator()
    T = np.array([[2.0, 0.7, 0.4], [-1.0, 1.0, 1.0], [0.3, 0.2, 1.9], [0.0, 0.0, 0.0]])
    res = solve_frictionless(m, T, **kw)
    ref = solve_frictionless(m, T, method="recursion")  # force balances, not virtual work
    assert res.method == method
    assert res.status.tolist() == [0, Status.NEGATIVE_TENSION, 0, Status.SLACK_JOINT]
    np.testing.assert_array_equal(res.input_tensions, T)
    assert np.isnan(res.joint_angles[[1, 3]]).all() and np.isnan(res.tip_pose[[1, 3]]).all()
    np.testing.assert_allclose(res.joint_angles[[0, 2]], ref.joint_angles[[0, 2]], rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.tip_pose[[0, 2]], vnlkit.tip_pose(m, ref.joint_angles[[0, 2]]), rtol=0, atol=1e-12)


def beyond_range_manipulator():
    """One joint of two tall ellipses with a tendon 0.3 mm inside the 5.3 mm rim: pulled alone, its potential has
    no minimum inside the 95-deg contact range (found by a search over random ellipse pairs)."""
    c = 0.00535
    m = vnlkit.Manipulator(disk_lengths=np.array([0.0085, 0.0137]) + 4 * c, disk_radii=np.array([0.0053, c]),
                           joint_orientations=np.array([0.0]), curve_radii=np.array([0.00645]),
                           tendon_angles=np.array([np.pi / 2, -np.pi / 2]), tendon_offsets=np.array([0.0025, 0.005]),
                           tendon_end_disks=np.array([1, 1]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=[(Ellipse(0.0125, 0.0238), Ellipse(0.0101, 0.0246))])


def test_general_faces_beyond_the_contact_range_are_flagged_on_every_path():
    """The three solvers (virtual work compiled and in numpy, the force balance) flag the one-sided pull of
    :func:`beyond_range_manipulator` and agree on the other rows."""
    m = beyond_range_manipulator()
    T = np.array([[3.0, 0.0], [0.0, 3.0], [1.0, 1.0]])
    ref = None
    for kw in ({}, {"kernel": "numpy"}, {"method": "recursion"}):
        res = solve_frictionless(m, T, **kw)
        assert res.status.tolist() == [0, Status.OUT_OF_CONTACT_RANGE, 0], kw
        assert np.isnan(res.joint_angles[1]).all() and np.isnan(res.tip_pose[1]).all()
        np.testing.assert_array_equal(res.input_tensions, T)
        assert (np.abs(res.joint_angles[[0, 2]]) < m.contact_range).all()
        ref = res.joint_angles if ref is None else ref
        np.testing.assert_allclose(res.joint_angles, ref, rtol=0, atol=1e-10)
    one = solve_frictionless(m, T[1])  # a single row is flagged too (only bad tensions raise)
    assert int(one.status) == Status.OUT_OF_CONTACT_RANGE and np.isnan(one.joint_angles).all()


def test_text_for_tensions_is_named_on_every_path():
    for m in (vnlkit.load("paper-1"), _faces_manipulator()):
        for kw in ({}, {"kernel": "numpy"}, {"method": "recursion"}):
            with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be real numbers, got str 'abc'$"):
                solve_frictionless(m, "abc", **kw)


# --- which solver serves a call: each path is watched through the function it must (or must not) call ---

def _watch(monkeypatch, owner, name, forbid=False):
    """Replace ``owner.name`` by a wrapper that records each call's keyword arguments (or fails, ``forbid``)."""
    wrapper = forbidden(name) if forbid else counted(getattr(owner, name))
    monkeypatch.setattr(owner, name, wrapper)
    return getattr(wrapper, "calls", None)


def test_load_free_equal_circles_take_the_compiled_pass_unless_numpy_is_asked(monkeypatch):
    from vnlkit import _batch_numpy, _kernels
    m = vnlkit.load("paper-4")
    T = np.random.default_rng(3).uniform(0.2, 3.0, (5, 8))
    ref = solve_frictionless(m, T, method="recursion").joint_angles
    with monkeypatch.context() as mp:
        compiled = _watch(mp, _kernels, "closed_form_batch")
        _watch(mp, _batch_numpy, "closed_form_batch", forbid=True)
        for method in ("auto", "closed_form"):
            np.testing.assert_allclose(solve_frictionless(m, T, method=method).joint_angles, ref, rtol=0, atol=1e-12)
        assert len(compiled) == 2
    with monkeypatch.context() as mp:
        numpy_pass = _watch(mp, _batch_numpy, "closed_form_batch")
        _watch(mp, _kernels, "closed_form_batch", forbid=True)
        res = solve_frictionless(m, T, kernel="numpy")
        assert len(numpy_pass) == 1 and res.method == "closed_form"
        np.testing.assert_allclose(res.joint_angles, ref, rtol=0, atol=1e-12)


def test_the_tip_pose_of_the_one_pass_paths_is_the_kernels_not_recomputed(monkeypatch):
    """The closed-form and general-face kernels return the tip pose with the angles ("in one pass"): reading it does
    not run the kinematics again, and it is the kinematics' pose."""
    from vnlkit import _kinematics
    cases = [(vnlkit.load("paper-4"), np.random.default_rng(4).uniform(0.2, 3.0, (3, 8))),
             (_faces_manipulator(), np.array([[2.0, 0.7, 0.4], [0.3, 0.2, 1.9]]))]
    for m, T in cases:
        for kw in ({}, {"kernel": "numpy"}) if m.equal_circles else ({},):
            res = solve_frictionless(m, T, **kw)
            with monkeypatch.context() as mp:
                _watch(mp, _kinematics, "tip_pose", forbid=True)
                pose = res.tip_pose
            np.testing.assert_allclose(pose, vnlkit.tip_pose(m, res.joint_angles), rtol=0, atol=1e-12)


def test_general_faces_take_the_compiled_kernel_unless_numpy_is_asked(monkeypatch):
    from vnlkit import _kernels_faces
    m = _faces_manipulator()
    T = np.array([[2.0, 0.7, 0.4], [0.3, 0.2, 1.9], [1.0, 1.0, 1.0]])
    ref = solve_frictionless(m, T, method="recursion").joint_angles
    zero = Loads()
    with monkeypatch.context() as mp:
        calls = _watch(mp, _kernels_faces, "faces_batch")
        for method in ("auto", "closed_form"):
            res = solve_frictionless(m, T, method=method, loads=zero)
            assert res.method == "decoupled" and res.loads is zero  # the given (zero) loads are kept
            assert res.input_tensions is None  # a good batch keeps no copy of its input
            np.testing.assert_allclose(res.joint_angles, ref, rtol=0, atol=1e-10)
        assert calls == [{}, {}]  # the one pass with the tip pose (the angles alone: ``want_pose=False``)
    with monkeypatch.context() as mp:
        _watch(mp, _kernels_faces, "faces_batch", forbid=True)
        res = solve_frictionless(m, T, kernel="numpy", loads=zero)
        assert res.method == "decoupled" and res.loads is zero and res.input_tensions is None
        np.testing.assert_allclose(res.joint_angles, ref, rtol=0, atol=1e-10)


def test_loaded_solves_take_the_compiled_continuation_with_every_option(monkeypatch):
    import vnlkit._frictionless as fl
    m = vnlkit.load("paper-1")
    T = np.array([[1.0, 1.5], [2.0, 0.5]])
    load = Loads(tip_force=(0.0, 0.01, 0.0))
    every = dict(tol=1e-11, max_iter=40, ramp_steps=2, max_jump=0.3, min_step=1 / 512, max_snaps=4)
    with monkeypatch.context() as mp:
        calls = _watch(mp, fl, "solve_loaded_compiled")
        for method, opts in (("auto", {}), ("loaded", {}), ("auto", every), ("loaded", {"max_iter": 25})):
            res = solve_frictionless(m, T, loads=load, method=method, **opts)
            with mp.context() as numpy_only:
                numpy_only.setattr(fl, "solve_loaded_compiled", forbidden("the compiled continuation (numpy asked)"))
                ref = solve_frictionless(m, T, loads=load, kernel="numpy", **opts)  # the numpy Newton
            assert res.method == "loaded" and res.converged.all()
            np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-10)
        assert calls == [{}, {}, every, {"max_iter": 25}]  # the options reach the compiled solver


def test_without_numba_auto_falls_back_to_numpy_and_numba_is_refused(monkeypatch):
    from vnlkit import _kernels
    m = vnlkit.load("paper-1")
    ref = solve_frictionless(m, [1.0, 1.5]).joint_angles
    monkeypatch.setattr(_kernels, "AVAILABLE", False)
    np.testing.assert_allclose(solve_frictionless(m, [1.0, 1.5]).joint_angles, ref, rtol=0, atol=1e-12)
    with pytest.raises(ImportError) as err:
        solve_frictionless(m, [1.0, 1.5], kernel="numba")
    assert str(err.value) == "kernel='numba' needs numba: pip install 'vnlkit[fast]'"


def test_a_manipulator_by_name_or_file_is_loaded(tmp_path):
    T = np.array([1.0, 1.5])
    ref = solve_frictionless(vnlkit.load("paper-1"), T)
    path = tmp_path / "one.toml"
    vnlkit.save(vnlkit.load("paper-1"), path)
    for source in ("paper-1", path, str(path)):
        res = solve_frictionless(source, T)
        assert type(res.manipulator) is vnlkit.Manipulator and res.manipulator.n_joints == 9
        np.testing.assert_array_equal(res.joint_angles, ref.joint_angles)


def test_the_load_free_methods_refuse_loads_by_name():
    load = Loads(tip_force=(0.0, 0.01, 0.0))
    for m in (vnlkit.load("paper-1"), _faces_manipulator()):
        T = np.ones(m.n_tendons)
        for method in ("closed_form", "recursion"):
            for kw in ({}, {"kernel": "numpy"}):
                with pytest.raises(ValueError, match=rf"^method='{method}' is load-free \(the paper's model\)"):
                    solve_frictionless(m, T, method=method, loads=load, **kw)


def test_method_loaded_is_the_loaded_solver_with_or_without_loads(monkeypatch):
    import vnlkit._frictionless as fl
    m = vnlkit.load("paper-1")
    T = np.array([[1.0, 1.5], [2.0, 0.5]])
    free = solve_frictionless(m, T, method="recursion")
    for kw in ({}, {"kernel": "numpy"}):
        res = solve_frictionless(m, T, method="loaded", **kw)  # no loads: the loaded solver's answer is the paper's
        assert res.method == "loaded" and res.converged.all()
        np.testing.assert_allclose(res.joint_angles, free.joint_angles, rtol=0, atol=1e-12)
    load = Loads(tip_force=(0.0, 0.01, 0.0))
    opts = {"max_iter": 25, "ramp_steps": 2}
    ref = solve_frictionless(m, T, loads=load, **opts)
    with monkeypatch.context() as mp:
        calls = _watch(mp, fl, "solve_loaded")
        from vnlkit import _kernels_loaded
        _watch(mp, _kernels_loaded, "continuation", forbid=True)  # kernel='numpy' reaches no compiled code
        res = solve_frictionless(m, T, loads=load, method="loaded", kernel="numpy", **opts)
        assert res.method == "loaded"
        np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-10)
    assert calls == [dict(kernel="numpy", continued=None, **opts)]


def test_a_continuation_the_kernel_hands_back_is_not_run_again(monkeypatch):
    """A fold of the stable branch: the compiled continuation stops there and hands its rows to the numpy path with
    the continuation it ran, which finishes the snap-through from it (tests/test_kernels_loaded.py's case)."""
    import vnlkit._frictionless as fl
    from vnlkit import _kernels_loaded
    from test_kernels_loaded import FOLD, _case
    m, T, loads = _case(FOLD)
    T = np.stack([T, T])
    ref = solve_frictionless(m, T, loads=loads, kernel="numpy")
    with monkeypatch.context() as mp:
        runs = _watch(mp, _kernels_loaded, "continuation")
        handed = _watch(mp, fl, "solve_loaded")
        res = solve_frictionless(m, T, loads=loads)
    assert len(runs) == 1 and len(handed) == 1 and handed[0]["continued"] is not None
    assert res.status.tolist() == [0, 0] and res.iterations.tolist() == ref.iterations.tolist()
    np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-12)


def test_a_loaded_row_beyond_the_contact_range_is_flagged_on_both_kernels():
    m = vnlkit.load("paper-1")
    T = np.array([[0.2, 0.2], [5.0, 6.0]])
    load = Loads(tip_force=(0.0, 2.0, 0.0))  # 2 N sideways on 0.2 N tendons: past the 113-deg range (5 N: 57 deg)
    ok = solve_frictionless(m, T[1], loads=load, kernel="numpy")
    assert int(ok.status) == 0 and np.abs(ok.joint_angles).max() < m.contact_range[0]
    for kw in ({}, {"kernel": "numpy"}):
        res = solve_frictionless(m, T, loads=load, **kw)
        assert res.status.tolist() == [Status.OUT_OF_CONTACT_RANGE, 0]
        assert np.isnan(res.joint_angles[0]).all() and not res.valid[0]
        np.testing.assert_array_equal(res.input_tensions, T)
        np.testing.assert_allclose(res.joint_angles[1], ok.joint_angles, rtol=0, atol=1e-10)


def test_the_recursions_keep_their_own_contacts_and_the_given_loads(monkeypatch):
    """The recursions solve each joint's contact force and moment with its angle: the result keeps them (no second
    computation from the angles) and the loads given (zero)."""
    from vnlkit import _equilibrium, _kernels_outputs
    from vnlkit._statics import general_recursion, recursion
    zero = Loads()
    for m, T, solver in ((vnlkit.load("paper-6"), np.random.default_rng(6).uniform(0.2, 3.0, (2, 3, 8)), recursion),
                         (_faces_manipulator(), np.array([[2.0, 0.7, 0.4], [0.3, 0.2, 1.9]]), general_recursion)):
        for rows in (T, T.reshape(-1, m.n_tendons)[0]):  # a batch and a single row
            _, f, M, _ = solver(m, rows)
            res = solve_frictionless(m, rows, method="recursion", loads=zero)
            assert res.method == "recursion" and res.loads is zero and (res.status == 0).all()
            with monkeypatch.context() as mp:
                for owner, name in ((_equilibrium, "contact_loads"), (_kernels_outputs, "outputs_batch"),
                                    (_kernels_outputs, "every_one")):
                    _watch(mp, owner, name, forbid=True)
                forces, moments = res.contact_forces, res.contact_moments
            np.testing.assert_array_equal(forces, f)
            np.testing.assert_array_equal(moments, M)
