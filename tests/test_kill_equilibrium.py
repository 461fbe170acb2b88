"""Mutation survivors of ``vnlkit._equilibrium`` (scripts/mutation): every output of a result against the
free functions that compute it, in any reading order, with the flagged-row rule.

Expected values: the kinematics (``vnlkit.disk_poses``, ``hole_positions``, ``tendon_lengths``, ...), the
contact loads (``_statics.contact_loads``, ``_loads.loaded_contacts``), the contact split of
``_feasibility.contact_feasibility`` and ``_loads.stability`` -- numpy paths, separate from the compiled pass
that serves the result; the flagged-row rule of docs/conventions.md; the repr's wording is the module's.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import vnlkit
from vnlkit import Circle, Ellipse, Loads, Status
from vnlkit._feasibility import contact_feasibility
from vnlkit._loads import loaded_contacts, stability
from vnlkit._statics import contact_loads
from vnlkit._tensions import STATUS_MESSAGES

from conftest import counted, forbidden
from test_kill_frictionless import beyond_range_manipulator

ORDERS = [("disk_poses", "hole_positions", "tendon_lengths", "contact_forces", "contact_moments"),
          ("contact_moments", "tendon_lengths", "contact_forces", "hole_positions", "disk_poses"),
          ("contact_normal_forces", "required_contact_friction", "disk_poses", "contact_forces")]


def _faces(m):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=[(Ellipse(0.0065, 0.005), Circle(0.007))] * m.n_joints,
                         disk_lengths=m.disk_lengths + 0.004)


def _reference(m, T, phi, bad, contacts=None):
    good = np.where(bad[..., None], np.nan, phi)
    f, M = contact_loads(m, np.nan_to_num(T), np.nan_to_num(phi)) if contacts is None else contacts
    f, M = np.where(bad[..., None, None], np.nan, f), np.where(bad[..., None, None], np.nan, M)
    n, t, mu = contact_feasibility(m, f, good)
    out = {"disk_poses": vnlkit.disk_poses(m, good), "hole_positions": vnlkit.hole_positions(m, good),
            "tendon_lengths": vnlkit.tendon_lengths(m, good), "contact_forces": f, "contact_moments": M,
            "tendon_length_changes": vnlkit.tendon_length_changes(m, good), "tip_pose": vnlkit.tip_pose(m, good),
            "contact_normal_forces": n, "contact_tangential_forces": t, "required_contact_friction": mu}
    for v in out.values():  # the rule: NaN in every float output of a flagged row (the base disk's pose too)
        v[bad] = np.nan
    return out


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("faces", [False, True])
def test_every_output_equals_its_free_function_in_any_order(order, faces):
    m = vnlkit.load("paper-6")
    m = _faces(m) if faces else m
    T = np.random.default_rng(4).uniform(0.2, 3.0, (2, 3, 8))
    T[0, 1, 2] = -1.0
    T[1, 2] = 0.0
    res = vnlkit.solve(m, T)
    bad = res.status != 0
    assert bad.tolist() == [[False, True, False], [False, False, True]]
    ref = _reference(m, T, res.joint_angles, bad)
    for name in order + tuple(ref):
        got = getattr(res, name)
        assert got.shape == ref[name].shape, name
        # round-off of sums of it: the contact outputs are combinations of the contact forces (up to 14 N here)
        of = ref["contact_forces"] if name.startswith("contact") else ref[name]
        scale = np.nanmax(np.abs(of[np.isfinite(of)]), initial=1.0)
        np.testing.assert_allclose(got, ref[name], rtol=0, atol=1e-13 * scale, err_msg=name)
        assert np.isnan(got[bad]).all(), name
        assert getattr(res, name) is got  # stored: the second read is the same array
    assert res.in_contact_range.shape == (2, 3, 9) and not res.in_contact_range[bad].any()
    np.testing.assert_array_equal(res.in_contact_range[~bad], np.abs(res.joint_angles[~bad]) <= m.contact_range)
    sep = res.contact_separates
    np.testing.assert_array_equal(sep, ref["contact_normal_forces"] < 0)
    assert not sep[bad].any()
    np.testing.assert_array_equal(res.feasible, res.valid & res.in_contact_range.all(-1) & ~res.collides
                                  & ~sep.any(-1))
    assert res.feasible[~bad].all() and not res.feasible[bad].any()
    assert res.shape == (2, 3) and res.valid.tolist() == (~bad).tolist()


def test_solver_given_contacts_are_used_and_the_geometry_is_still_compiled():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(5).uniform(0.2, 3.0, (3, 8))
    loads = Loads(tip_force=(0.02, 0.0, -0.01))
    res = vnlkit.solve(m, T, loads=loads)
    f, M = loaded_contacts(m, T, res.joint_angles, loads)
    ref = _reference(m, T, res.joint_angles, res.status != 0, contacts=(f, M))
    for name in ("contact_forces", "contact_moments", "contact_normal_forces", "required_contact_friction",
                 "disk_poses", "tendon_lengths"):
        of = ref["contact_forces"] if name.startswith("contact") else ref[name]
        scale = np.nanmax(np.abs(of[np.isfinite(of)]), initial=1.0)
        np.testing.assert_allclose(getattr(res, name), ref[name], rtol=0, atol=1e-13 * scale, err_msg=name)
    # the tendons-only contact loads differ: the result used the loaded ones
    assert np.abs(res.contact_forces - contact_loads(m, T, res.joint_angles)[0]).max() > 1e-3
    st, ev = stability(m, T, res.joint_angles, loads)
    np.testing.assert_array_equal(res.stable, st)
    np.testing.assert_allclose(res.min_eigenvalue, ev, rtol=1e-12)


def test_stability_uses_the_loads_only_when_there_are_some():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(6).uniform(0.2, 3.0, 8)
    res = vnlkit.solve(m, T, loads=Loads())
    st, ev = stability(m, T, res.joint_angles, None)
    assert bool(res.stable) == bool(st) and float(res.min_eigenvalue) == pytest.approx(float(ev), rel=1e-12)
    bad = vnlkit.solve(m, np.stack([T, -T]))
    assert bad.stable.tolist() == [True, False] and np.isnan(bad.min_eigenvalue[1])


def test_frictionless_results_have_no_friction_fields():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(7).uniform(0.2, 3.0, (2, 8))
    res = vnlkit.solve(m, T)
    assert res.friction is None and res.sliding is None
    np.testing.assert_array_equal(res.span_tensions, np.where(m.crossing, T[..., None], 0.0))
    for name in ("slip", "actuator_work", "dissipation"):
        with pytest.raises(AttributeError, match=rf"^`{name}` belongs to vnlkit.solve_path results$"):
            getattr(res, name)
    fr = vnlkit.solve(m, T, friction=0.2)
    np.testing.assert_allclose(fr.friction, 0.2)
    assert fr.sliding.shape == (2, 8) and fr.span_tensions.shape == (2, 8, 9)


def test_repr_says_what_the_result_is():
    m = vnlkit.load("paper-1")
    one = vnlkit.solve(m, [2.0, 1.0])
    deg = np.array2string(np.degrees(one.joint_angles), precision=3)
    assert repr(one) == f"Equilibrium(paper-1, closed_form, valid, joint angles (deg) {deg})"
    batch = vnlkit.solve(m, [[2.0, 1.0], [-1.0, 1.0], [1.0, 1.0]])
    assert repr(batch) == "Equilibrium(paper-1, closed_form, batch (3,), 2 of 3 rows valid)"
    loaded = vnlkit.solve(m, [[2.0, 1.0]], loads=Loads(tip_force=(0.0, 0.01, 0.0)))
    assert repr(loaded) == (f"Equilibrium(paper-1, loaded, batch (1,), 1 of 1 rows valid, converged True, "
                            f"residual <= {np.nanmax(loaded.residual):.1e} N m)")
    narrow = beyond_range_manipulator()
    out = vnlkit.solve(narrow, [0.0, 3.0])  # beyond the contact range (tests/test_kill_frictionless.py)
    assert int(out.status) == Status.OUT_OF_CONTACT_RANGE
    assert repr(out) == (f"Equilibrium(manipulator, decoupled, invalid "
                         f"({STATUS_MESSAGES[Status.OUT_OF_CONTACT_RANGE]}))")


@pytest.mark.parametrize("first", [(), ("in_contact_range",), ("in_contact_range", "tip_pose")])
def test_a_single_row_is_served_by_one_compiled_call_in_any_order(first, monkeypatch):
    # a single row's outputs and trust checks come from one compiled call (`_every_one`), stored as the cached
    # properties' values; an output read before by its numpy path (in_contact_range) keeps that value.  Every
    # output against its free function, and the trust checks against vnlkit._feasibility.collision, computed
    # before the numpy and compiled trust passes are made to fail: reading them again must not run them
    from vnlkit import _feasibility

    m = vnlkit.load("paper-6")
    T = np.random.default_rng(8).uniform(0.2, 3.0, 8)
    res = vnlkit.solve(m, T)
    ref = _reference(m, T, res.joint_angles, np.asarray(False))
    clear, collides = _feasibility.collision(m, res.joint_angles)[:2]
    in_range = np.abs(res.joint_angles) <= m.contact_range
    for name in first:
        getattr(res, name)
    monkeypatch.setattr(_feasibility, "trust_rows", forbidden("the batch trust pass"))
    monkeypatch.setattr(_feasibility, "collision", forbidden("the numpy collision check"))
    for name in ref:
        got = getattr(res, name)
        assert type(got) is np.ndarray and got.shape == ref[name].shape, name
        of = ref["contact_forces"] if name.startswith("contact") else ref[name]
        scale = np.nanmax(np.abs(of[np.isfinite(of)]), initial=1.0)
        np.testing.assert_allclose(got, ref[name], rtol=0, atol=1e-13 * scale, err_msg=name)
        assert getattr(res, name) is got, name
    np.testing.assert_array_equal(res.in_contact_range, in_range)
    assert float(res.clearance) == pytest.approx(float(clear), rel=1e-9) and float(res.clearance) > 0
    assert bool(res.collides) is bool(collides) is False
    assert bool(res.feasible)
    for name in ("clearance", "collides", "feasible"):
        got = getattr(res, name)
        assert np.shape(got) == () and np.asarray(got).dtype == (float if name == "clearance" else bool), name
        assert getattr(res, name) is got, name
    assert res._collision[2].shape == (m.n_disks,) and not res._collision[2].any()  # the colliding disks


def test_errors_of_single_rows_and_of_a_batch_name_the_bad_rows():
    # Equilibrium.errors(): [] for a valid single row, [((), message)] for a flagged one, and a batch's flagged rows
    # by index with the message of their own tensions (the wording is vnlkit._tensions')
    m = vnlkit.load("paper-1")
    assert vnlkit.solve(m, [2.0, 1.0]).errors() == []
    out = vnlkit.solve(beyond_range_manipulator(), [0.0, 3.0])
    assert out.errors() == [((), STATUS_MESSAGES[Status.OUT_OF_CONTACT_RANGE])]
    batch = vnlkit.solve(m, [[2.0, 1.0], [-1.0, 1.0], [1.0, np.inf], [0.0, 0.0]])
    assert batch.errors() == [((1,), "tensions[0] is -1 N; tensions must be >= 0"),
                              ((2,), "tensions[1] is inf; tensions must be finite"),
                              ((3,), "joint 1 is left with no tension: every tendon crossing it ([0, 1]) has zero "
                                     "tension, so its angle is undefined")]


def test_a_result_built_without_input_tensions_describes_its_rows_from_its_tensions():
    # input_tensions defaults to None (a result built by hand, or by code that keeps the given tensions in
    # `tensions`): errors() then describes a tension-flagged row from `tensions` (docs of Equilibrium.errors)
    m = vnlkit.load("paper-1")
    T = np.array([[2.0, 1.0], [-1.5, 1.0], [0.0, 0.0]])
    phi = np.vstack([vnlkit.solve(m, T[0]).joint_angles, np.full((2, m.n_joints), np.nan)])
    status = np.array([Status.OK, Status.NEGATIVE_TENSION, Status.SLACK_JOINT], dtype=np.int8)
    eq = vnlkit.Equilibrium(m, T, phi, status)
    assert eq.input_tensions is None
    assert eq.errors() == [((1,), "tensions[0] is -1.5 N; tensions must be >= 0"),
                           ((2,), "joint 1 is left with no tension: every tendon crossing it ([0, 1]) has zero "
                                  "tension, so its angle is undefined")]
    single = vnlkit.Equilibrium(m, np.array([1.0, -2.0]), np.full(m.n_joints, np.nan),
                                np.int8(Status.NEGATIVE_TENSION))
    assert single.errors() == [((), "tensions[1] is -2 N; tensions must be >= 0")]


def test_every_status_code_has_its_message():
    # errors() and repr read STATUS_MESSAGES[code] for every flagged row: each status has its own message
    codes = {v for k, v in vars(Status).items() if k.isupper()}
    assert set(STATUS_MESSAGES) == codes and len(codes) == 9
    assert len(set(STATUS_MESSAGES.values())) == len(codes) and all(STATUS_MESSAGES.values())


@pytest.mark.parametrize("order", [("clearance", "collides", "feasible"), ("feasible", "collides", "clearance"),
                                   ("disk_poses", "collides", "feasible", "clearance")])
def test_a_batch_runs_the_compiled_trust_pass_once(order, monkeypatch):
    # a batch's trust checks come from one compiled pass over the compiled outputs' rows
    # (`_feasibility.trust_rows`), never from the numpy `collision`: the values against that numpy path computed
    # first, the flagged rows False / NaN
    from vnlkit import _feasibility

    m = vnlkit.load("paper-6")
    T = np.random.default_rng(9).uniform(0.2, 3.0, (2, 3, 8))
    T[1, 1, 0] = np.nan
    res = vnlkit.solve(m, T)
    bad = res.status != 0
    good = np.where(bad[..., None], np.nan, res.joint_angles)
    clear, collides = _feasibility.collision(m, good)[:2]
    once, real_collision = counted(_feasibility.trust_rows), counted(_feasibility.collision)
    monkeypatch.setattr(_feasibility, "trust_rows", once)
    monkeypatch.setattr(_feasibility, "collision", forbidden("the numpy collision check"))
    for name in order:
        getattr(res, name)
    assert len(once.calls) == 1
    np.testing.assert_allclose(res.clearance[~bad], clear[~bad], rtol=1e-9)
    assert np.isnan(res.clearance[bad]).all() and (res.clearance[~bad] > 0).all()
    np.testing.assert_array_equal(res.collides, collides)
    np.testing.assert_array_equal(res.feasible, ~bad)
    # solver-given contacts (a loaded batch): the numpy collision check serves, the compiled trust pass does not
    monkeypatch.setattr(_feasibility, "collision", real_collision)
    loaded = vnlkit.solve(m, np.nan_to_num(T, nan=1.0), loads=Loads(tip_force=(0.01, 0.0, 0.0)))
    assert loaded.clearance.shape == (2, 3) and len(once.calls) == 1 and len(real_collision.calls) == 1


def test_the_flagged_row_rule_holds_for_a_read_only_array_and_leaves_the_callers_arrays():
    # docs/conventions.md: a flagged row holds NaN in every float output; the solver's read-only angle array
    # (a view of a kernel's buffer, say) is copied, not written, and the caller's tensions are never written
    from vnlkit._equilibrium import Equilibrium

    m = vnlkit.load("paper-1")
    phi = np.full((2, m.n_joints), 0.1)
    phi.flags.writeable = False
    T = np.array([[2.0, 1.0], [-1.0, 1.0]])
    f, M = np.ones((2, m.n_joints, 3)), np.ones((2, m.n_joints, 3))
    res = Equilibrium(m, T, phi, np.array([0, Status.NEGATIVE_TENSION], dtype=np.int8), method="closed_form",
                      _contacts=(f, M))
    res.__dict__["tip_pose"] = np.ones((2, 4, 4))
    res._flag_rows()
    assert (phi == 0.1).all() and not phi.flags.writeable and T[1, 0] == -1.0 and (f == 1).all()
    assert res.joint_angles is not phi and res.joint_angles.dtype == float
    assert np.isnan(res.joint_angles[1]).all() and (res.joint_angles[0] == 0.1).all()
    assert np.isnan(res.tensions[1]).all() and res.tensions[0].tolist() == [2.0, 1.0]
    assert np.isnan(res.tip_pose[1]).all() and (res.tip_pose[0] == 1).all()
    assert np.isnan(res.contact_forces[1]).all() and (res.contact_forces[0] == 1).all()
    assert np.isnan(res.contact_moments[1]).all() and (res.contact_moments[0] == 1).all()
    writable = np.full((2, m.n_joints), 0.1)
    res = Equilibrium(m, T, writable, np.array([0, Status.NEGATIVE_TENSION], dtype=np.int8), method="closed_form")
    res._flag_rows()
    assert res.joint_angles is writable and np.isnan(writable[1]).all()  # in place (a lazy closure shares it)


def test_a_batch_runs_the_compiled_outputs_pass_once(monkeypatch):
    # the first output read fills every output in one compiled pass (`_kernels_outputs.outputs_batch`); the
    # contact outputs of a closed-form batch come from it too (not from the numpy contact loads), and a result
    # whose solver gave its contacts (the recursion) still takes its geometry from that pass
    from vnlkit import _equilibrium, _kernels_outputs

    m = vnlkit.load("paper-6")
    T = np.random.default_rng(10).uniform(0.2, 3.0, (4, 8))
    closed, rec = vnlkit.solve(m, T), vnlkit.solve(m, T, method="recursion")
    ref = _reference(m, T, closed.joint_angles, closed.status != 0)
    batch_pass = counted(_kernels_outputs.outputs_batch)
    monkeypatch.setattr(_kernels_outputs, "outputs_batch", batch_pass)
    monkeypatch.setattr(_equilibrium, "contact_loads", forbidden("the numpy contact loads"))
    for name in ("contact_forces", "disk_poses", "contact_moments", "hole_positions", "contact_normal_forces",
                 "tendon_lengths", "required_contact_friction", "contact_tangential_forces"):
        scale = np.nanmax(np.abs(ref["contact_forces" if name.startswith("contact") else name]), initial=1.0)
        np.testing.assert_allclose(getattr(closed, name), ref[name], rtol=0, atol=1e-13 * scale, err_msg=name)
    assert len(batch_pass.calls) == 1
    for name in ("disk_poses", "hole_positions", "tendon_lengths"):
        np.testing.assert_allclose(getattr(rec, name), ref[name], rtol=0, atol=1e-13, err_msg=name)
    assert len(batch_pass.calls) == 2
    assert rec.contact_forces is rec._contacts[0] or np.shares_memory(rec.contact_forces, rec._contacts[0])


def test_a_path_result_carries_its_slip_and_work():
    # vnlkit.solve_path: the hole states and the cumulative works (docs/model.md section 8): step 0 is straight and
    # still (no slide, no work), pulling a tendon in slides its holes and dissipates (>= 0, never decreasing), and
    # the actuators' work exceeds the dissipation by the stored work of the tendons, which is >= 0 here
    m = vnlkit.load("paper-1")
    T = np.stack([np.linspace(1.0, 2.0, 4), np.ones(4)], axis=-1)
    res = vnlkit.solve_path(m, T, friction=0.1)
    assert res.slip.shape == (4, 2, m.n_joints, 2) and res.slip.dtype == np.int8
    assert not res.slip[0].any() and res.slip[1:, 0].any()
    assert res.actuator_work.shape == res.dissipation.shape == (4,)
    assert res.actuator_work[0] == 0 and res.dissipation[0] == 0
    assert (np.diff(res.dissipation) >= 0).all() and res.dissipation[-1] > 0
    assert (res.actuator_work[1:] > res.dissipation[1:]).all()


def test_a_batch_too_large_for_every_output_keeps_the_one_asked_for(monkeypatch):
    # `OUTPUT_BUDGET` (bytes) bounds what the compiled outputs pass keeps: over it, the large outputs (disk poses,
    # hole positions) but the one asked for are skipped, and asking for a skipped one later runs the pass again for
    # it, keeping what the first pass gave.  A budget of 1 kB makes 3 rows of paper-6 "large"
    from vnlkit import _kernels_outputs

    m = vnlkit.load("paper-6")
    T = np.random.default_rng(11).uniform(0.2, 3.0, (3, 8))
    res = vnlkit.solve(m, T)
    ref = _reference(m, T, res.joint_angles, res.status != 0)
    monkeypatch.setattr(_kernels_outputs, "OUTPUT_BUDGET", 1024)
    batch_pass = counted(_kernels_outputs.outputs_batch)
    monkeypatch.setattr(_kernels_outputs, "outputs_batch", batch_pass)
    for name in ("disk_poses", "contact_forces", "tendon_lengths", "hole_positions", "contact_normal_forces"):
        scale = np.nanmax(np.abs(ref["contact_forces" if name.startswith("contact") else name]), initial=1.0)
        np.testing.assert_allclose(getattr(res, name), ref[name], rtol=0, atol=1e-13 * scale, err_msg=name)
    assert [tuple(k["skip"]) for k in batch_pass.calls] == [("hole_positions",), ("disk_poses",)]
    assert set(res._kernel_outputs) == set(_kernels_outputs.NAMES)  # the second pass keeps the first's disk poses
    np.testing.assert_array_equal(res._kernel_outputs["disk_poses"], res.disk_poses)
    # a single row is never "large"
    one = vnlkit.solve(m, T[0])
    np.testing.assert_allclose(one.hole_positions, ref["hole_positions"][0], rtol=0, atol=1e-13)
