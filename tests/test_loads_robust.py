"""The loaded solver never gives up where a stable equilibrium exists (and says why where none is found).

Cases the continuation alone gave up on (found by benchmarks/loaded_robustness.py-style random draws, kept
here as literal numbers): a fold of the stable branch (snap-through) and a joint held by a nearly slack
tendon next to joints held by newtons.  Each answer is checked against an independent oracle built from the
kinematics alone (the potential's finite-difference gradient and Hessian; scipy's BFGS minimiser of the
potential): a stationary point, stable, and one of the minima the minimiser finds.
"""

from __future__ import annotations

import importlib.util
import pathlib

import numpy as np
import pytest

import vnlkit
from vnlkit import Loads, Status
from vnlkit import _loaded, _loads

_spec = importlib.util.spec_from_file_location(
    "loaded_robustness", pathlib.Path(__file__).parent.parent / "benchmarks" / "loaded_robustness.py")
lr = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lr)

# snap-through: 9 joints, one tendon at 3.34 N, a 0.1 N tip force; the stable branch ends at 76 % of the load
FOLD = dict(
    m=dict(disk_lengths=[0.015925272625983915, 0.011989447249446361, 0.012124383104143668, 0.011615869296778946,
                         0.00838093602664698, 0.0053002016704692, 0.02603051036165645, 0.02202786768458097,
                         0.013582694078841887, 0.009264131793717843],
           disk_radii=[0.007819854563133371, 0.0062836289729023154, 0.006782966811824175, 0.006085734457347649,
                       0.0031173786076891755, 0.005042647292775379, 0.007423034262448851, 0.007468315135586263,
                       0.004236798326000811, 0.0047554600670980645],
           joint_orientations=[-1.9093925133391834, -1.6936481540439603, -1.6086038209495372, 0.9966797226656432,
                               2.9440418547992406, -1.3896057472416539, -0.07458462500117191, 0.8293731938762172,
                               -1.2852763492553831],
           curve_radii=[0.006356395573741588, 0.009911918714607188, 0.007071986526535182, 0.004352493152209166,
                        0.009241490420680048, 0.007525448800834513, 0.007008964076435382, 0.0055379979701904065,
                        0.009760557489518977],
           tendon_angles=[-1.5199001956220786], tendon_offsets=[0.002725562564300275], tendon_end_disks=[9]),
    T=[3.3431345258736673],
    loads=Loads(tip_force=(-0.09369385501084776, 0.024231927512745745, 0.016649033752745467)),
)

# nearly slack: joints 5-7 held by 1.7e-9 N only, joints 1-4 also by 4.7 N
SLACK = dict(
    m=dict(disk_lengths=[0.012758830791114246, 0.012927613967220713, 0.012094574596320733, 0.016306402790211966,
                         0.010833641901592809, 0.010154720237755467, 0.009985383441499626, 0.008771467973481602],
           disk_radii=[0.0033002735874966033, 0.004363431668520725, 0.00409885318078388, 0.0065901988861578244,
                       0.003449571801856801, 0.003183622396384392, 0.003940447161497196, 0.007474870502204906],
           joint_orientations=[-2.5400441435207197, -1.687549482687595, -0.6047820366869567, 1.3235949918659502,
                               -3.0418663237536654, 0.6656845316531386, 0.7847624259080126],
           curve_radii=[0.00743129645035614, 0.004944645224262134, 0.00407913096793823, 0.005623486718984623,
                        0.0044501974561106045, 0.004634897834756808, 0.009516791098475733],
           tendon_angles=[-2.7003033045499327, 2.6379187654205465, 3.0288972509098704, 2.4137482586868195,
                          2.714900690288106, 1.5414023706386644],
           tendon_offsets=[0.0009573321835443289, 0.0018168916056111226, 0.0011079905025265606,
                           0.0021411735860272806, 0.0020680939289557045, 0.0021733074292941286],
           tendon_end_disks=[7, 7, 2, 4, 3, 1]),
    T=[1.7331843650366684e-09, 0.0, 0.0, 4.74750596363204, 0.0, 0.0],
    loads=Loads(gravity=(8.055630802830552e-09, 4.060454881553239e-09, 8.67550456956369e-09),
                tip_force=(9.996937735437632e-11, 6.545523026632107e-11, 1.2458460690847862e-10)),
)


def _case(c):
    return vnlkit.Manipulator(**c["m"]), np.array(c["T"]), c["loads"]


def _continuation_only(m, T, loads):
    """The continuation without the fallback (no snap-through, no last-resort descent): did it give up?"""
    saved = _loaded._descend

    def never(manipulator, T, phi0, loads, scale, tol, **kw):
        rows = phi0.shape[0]
        return phi0, np.zeros(rows, bool), np.zeros(rows, np.int64), np.full(rows, np.inf), np.zeros(rows, bool)

    _loaded._descend = never
    try:
        return vnlkit.solve(m, T[None], loads=loads)
    finally:
        _loaded._descend = saved


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_fold_of_the_stable_branch_snaps_through_to_a_stable_minimum(kernel):
    m, T, loads = _case(FOLD)
    assert _continuation_only(m, T, loads).status.tolist() == [Status.NOT_CONVERGED]  # the premise
    res = vnlkit.solve(m, T, loads=loads, kernel=kernel)
    assert bool(res.converged) and int(res.status) == Status.OK and float(res.residual) < 1e-12
    assert bool(res.stable) and float(res.min_eigenvalue) > 1e-4
    phi = res.joint_angles
    # a stationary point of the potential built from the kinematics alone (finite differences, h = 1e-6)
    assert np.abs(lr.oracle_gradient(m, T, phi, loads)).max() < 1e-9
    H = lr.oracle_hessian(m, T, phi, loads)
    assert np.linalg.eigvalsh(0.5 * (H + H.T))[0] > 1e-4  # a minimum
    # the same minimum as scipy's BFGS of the potential from the load-free state and from straight
    found = lr.oracle(m, T, loads, starts=2, first_only=False)
    assert found, "the independent minimiser finds a stable equilibrium"
    assert min(np.abs(x - phi).max() for x, _, _ in found) < 1e-6
    # and it is the state the manipulator snaps to: not the load-free shape nor a small deflection of it
    assert np.abs(phi - vnlkit.solve(m, T).joint_angles).max() > 0.5


def test_a_nearly_slack_joint_next_to_newtons_converges():
    m, T, loads = _case(SLACK)
    assert _continuation_only(m, T, loads).status.tolist() == [Status.NOT_CONVERGED]  # the premise
    res = vnlkit.solve(m, T, loads=loads)
    assert bool(res.converged) and int(res.status) == Status.OK and float(res.residual) < 1e-12
    assert bool(res.stable) and float(res.min_eigenvalue) > 0
    # the oracle's finite differences resolve the strong joints (1-4); the weak ones are below its round-off
    assert not lr.resolvable(m, T)
    g = lr.oracle_gradient(m, T, res.joint_angles, loads)
    assert np.abs(g[:4]).max() < 1e-9
    # the weak joints: the solver's own G there, one joint at a time, from the tendon term and the loads'
    # moment computed separately (the virtual work of the loads checked in test_loads.py)
    Q, _, _, _ = _loads.generalized_forces(m, loads, res.joint_angles, jacobian=False)
    y = m.lateral_offsets
    r = m.curve_radii
    tendon = np.array([sum(T[j] * r[k] * np.sin(np.arcsin(y[j, k] / r[k]) + res.joint_angles[k] / 2)
                           for j in range(m.n_tendons) if m.crossing[j, k]) for k in range(m.n_joints)])
    assert np.abs(tendon - Q).max() < 1e-12
    assert np.abs(tendon[4:]).max() > 1e-13  # the loads move the weak joints: not trivially zero


def test_impossible_load_stays_not_converged_with_a_true_reason():
    """1 N m about paper-1's rolling axis: its tendons make at most r |sum_j T_j exp(i psi_j)| < 0.012 N m."""
    m = vnlkit.load("paper-1")
    T = np.array([1.0, 1.0])
    loads = Loads(tip_moment=(1.0, 0.0, 0.0))
    res = vnlkit.solve(m, T[None], loads=loads)
    assert res.status.tolist() == [Status.NOT_CONVERGED] and not res.converged[0]
    assert np.isnan(res.joint_angles).all()
    reason = res.reason[0]
    assert reason.startswith("no stable equilibrium found")
    assert "exceeds what the tendons can hold" in reason
    # the capacity it names is the closed-form amplitude of the tendon moment at joint 1
    r = m.curve_radii[0]
    psi = np.arcsin(m.lateral_offsets[:, 0] / r)
    cap = r * abs(np.sum(T * np.exp(1j * psi)))
    assert f"at most {cap:.3g} N m" in reason and cap < 0.012
    np.testing.assert_allclose(_loads.tendon_capacity(m, T), cap, rtol=1e-6)
    # a single row raises with the same reason; the CLI prints it on its error line
    with pytest.raises(vnlkit.SolveError, match="did not converge: no stable equilibrium found"):
        vnlkit.solve(m, T, loads=loads)
    from vnlkit import cli

    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["solve", "paper-1", "--tensions", "1,1", "--tip-moment", "1,0,0"])
    line = err.getvalue().strip()
    assert code == 2 and line.startswith("error: the loaded solve did not converge: no stable equilibrium found")
    assert "\n" not in line


def test_reason_is_empty_where_converged():
    m, T, loads = _case(FOLD)
    res = vnlkit.solve(m, np.stack([T, 1.3 * T]), loads=loads)
    assert res.converged.all() and res.reason.tolist() == ["", ""]


def test_batch_equals_loop_with_fallback_rows():
    """Rows through the snap-through and rows the continuation handles alone, batched and one at a time."""
    m, T, loads = _case(FOLD)
    rows = np.stack([T, 0.9 * T, 1.5 * T, 0.7 * T])
    batch = vnlkit.solve(m, rows, loads=loads)
    # (1.5 T bends a joint past its contact range: flagged OUT_OF_CONTACT_RANGE, so NaN and not "stable" by the
    # flagged-row rule; the solver still converged there)
    assert batch.converged.all() and batch.stable[batch.valid].all()
    assert batch.status.tolist() == [0, 0, Status.OUT_OF_CONTACT_RANGE, 0]
    for i in range(rows.shape[0]):
        one = vnlkit.solve(m, rows[i], loads=loads)
        np.testing.assert_allclose(one.joint_angles, batch.joint_angles[i], atol=1e-11)
        assert int(one.iterations) == int(batch.iterations[i])
    # with an impossible row in the batch, the others are unchanged
    m1 = vnlkit.load("paper-1")
    L1 = Loads(tip_moment=(0.011, 0.0, 0.0))
    b = vnlkit.solve(m1, np.array([[1.0, 1.0], [3.0, 3.0]]), loads=L1)
    assert b.status.tolist() == [Status.NOT_CONVERGED, Status.OK]
    np.testing.assert_allclose(b.joint_angles[1], vnlkit.solve(m1, [3.0, 3.0], loads=L1).joint_angles, atol=1e-11)
    assert b.reason[0].startswith("no stable equilibrium found") and b.reason[1] == ""


def test_descent_finds_the_minimum_from_far_away_and_leaves_a_saddle():
    """_descend alone: from straight under the fold's full load, and from paper-1's straight, buckled state."""
    m, T, loads = _case(FOLD)
    ref = vnlkit.solve(m, T, loads=loads).joint_angles
    x, conv, _, res, left = _loaded._descend(m, T[None], np.zeros((1, m.n_joints)), loads, np.ones(1), 1e-12)
    assert conv[0] and res[0] < 1e-12 and not left[0]
    assert np.abs(lr.oracle_gradient(m, T, x[0], loads)).max() < 1e-9
    found = lr.oracle(m, T, loads, starts=2, first_only=False)
    assert min(np.abs(x[0] - f[0]).max() for f in found) < 1e-6 or np.abs(x[0] - ref).max() < 1e-6
    # straight paper-1 pushed down by 50 N: an unstable equilibrium (G = 0); the descent leaves it for a
    # stable, buckled one
    p1 = vnlkit.load("paper-1")
    push = Loads(tip_force=(0.0, 0.0, -50.0))
    x, conv, _, res, _ = _loaded._descend(p1, np.array([[1.0, 1.0]]), np.zeros((1, 9)), push, np.ones(1), 1e-12)
    assert conv[0] and np.abs(x).max() > 0.1
    st, ev = _loads.stability(p1, np.array([1.0, 1.0]), x[0], push)
    assert bool(st) and ev > 0
    assert np.abs(lr.oracle_gradient(p1, np.array([1.0, 1.0]), x[0], push)).max() < 1e-8


def test_robustness_benchmark_quick_run():
    """The benchmark script runs (--quick: 40 cases); its timings are reported, never asserted."""
    import json
    import subprocess
    import sys

    script = pathlib.Path(__file__).parent.parent / "benchmarks" / "loaded_robustness.py"
    out = subprocess.run([sys.executable, str(script), "--quick", "--json"], capture_output=True, text=True,
                         timeout=600, check=True)
    data = json.loads(out.stdout)
    assert data["cases"] == 40 and data["solver_failures"] == 0
    assert data["p99_s"] >= data["p50_s"] > 0
    assert data["max_oracle_gradient_at_converged_Nm"] < 1e-7
