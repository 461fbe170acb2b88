"""Displacement actuation (elastic tendons, slack, motor-space inverse) against an independent energy minimum.

The reference here shares nothing with ``vnlkit._actuation`` but the kinematics: the tendon paths are the
straight spans between the world hole positions (``vnlkit.hole_positions``, not ``span_terms``), the
elastic energy ``U = sum_j k_j/2 max(0, T0_j/k_j + delta_j + dl_j(phi))^2`` (plus ``-sum f . p`` for loads,
the load points from ``vnlkit.disk_poses``) is minimised by ``scipy.optimize.minimize`` (BFGS, several starts,
the lowest kept), polished by Newton steps on its finite-difference gradient (4th-order stencil, h = 1e-4,
whose error is ~1e-12 N m here).  Measured agreement: 1.3e-11 rad, 1.3e-11 relative on the tensions.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy import optimize

import vnlkit
from vnlkit import Status

# ---------------------------------------------------------------------------------------------- reference


def random_manipulator(rng, general=False):
    segs = []
    for _ in range(rng.integers(1, 3)):
        sets = [dict(count=int(rng.integers(2, 5)), first_angle=float(rng.uniform(0, 2 * np.pi)),
                     offset=float(rng.uniform(2.5e-3, 4e-3)), stiffness=float(rng.uniform(300, 5000)),
                     pretension=float(rng.uniform(0.3, 2.0))) for _ in range(rng.integers(1, 3))]
        seg = dict(joints=int(rng.integers(1, 5)), orientations=tuple(rng.uniform(0, np.pi, rng.integers(1, 3))),
                   disk_length=float(rng.uniform(8e-3, 14e-3)), tendon_sets=sets)
        if general:
            seg["lower_face"] = vnlkit.Ellipse(float(rng.uniform(5.5e-3, 8e-3)), float(rng.uniform(3e-3, 6e-3)))
            seg["upper_face"] = vnlkit.Circle(float(rng.uniform(6e-3, 9e-3)))
        else:
            seg["curve_radius"] = float(rng.uniform(5.5e-3, 9e-3))
        segs.append(seg)
    return vnlkit.Manipulator.from_segments(segs)


def path_changes(m, P):
    """Change of every tendon's path from straight, from the world hole positions, ``(N, n_tendons)``."""
    def spans(P):
        h = vnlkit.hole_positions(m, P)
        return np.where(m.crossing, np.linalg.norm(h[..., 1, :] - h[..., 0, :], axis=-1), 0.0).sum(-1)
    return spans(P) - spans(np.zeros(m.n_joints))


def energy(m, k, T0, delta, P, loads=None):
    e = T0 / k + delta + path_changes(m, P)
    U = 0.5 * np.sum(k * np.maximum(e, 0.0) ** 2, axis=-1)
    if loads is not None:  # -sum f . p: gravity at each moving disk's centre, the tip force at the tip origin
        poses = vnlkit.disk_poses(m, P)
        g = np.asarray(loads.gravity)
        U = U - np.einsum("i,nia->na", m.masses[1:], poses[:, 1:, :3, 3]) @ g
        U = U - vnlkit.tip_pose(m, P)[:, :3, 3] @ np.asarray(loads.tip_force)
    return U


_C = np.array([1.0, -8.0, 8.0, -1.0]) / 12.0
_OFF = np.array([-2.0, -1.0, 1.0, 2.0])


def fd_gradient(f, X, h=1e-4):
    N, n = X.shape
    P = X[:, None, None, :] + h * _OFF[None, None, :, None] * np.eye(n)[None, :, None, :]
    return f(P.reshape(-1, n)).reshape(N, n, 4) @ _C / h


def reference(m, k, T0, delta, loads=None, free=None, starts=3, seed=0):
    """The energy minimum over the joints ``free`` (all by default; the others held at 0)."""
    n = m.n_joints
    free = np.arange(n) if free is None else np.asarray(free)
    rng = np.random.default_rng(seed)

    def full(x):
        X = np.zeros(x.shape[:-1] + (n,))
        X[..., free] = x
        return X

    fb = lambda x: energy(m, k, T0, delta, full(x), loads)  # noqa: E731
    f = lambda x: float(fb(x[None])[0])  # noqa: E731
    g = lambda x: fd_gradient(fb, x[None])[0]  # noqa: E731
    best = None
    for s in range(starts):
        x0 = np.zeros(free.size) if s == 0 else rng.uniform(-0.3, 0.3, free.size)
        r = optimize.minimize(f, x0, jac=g, method="BFGS", options=dict(gtol=1e-12, maxiter=500))
        if best is None or r.fun < best.fun:
            best = r
    x = best.x
    for _ in range(6):  # Newton on the finite-difference gradient
        h = 1e-5
        Gs = fd_gradient(fb, x[None, :] + h * np.concatenate([np.eye(free.size), -np.eye(free.size)]))
        H = (Gs[:free.size] - Gs[free.size:]).T / (2 * h)
        x = x - np.linalg.solve(0.5 * (H + H.T), g(x))
    X = full(x)
    e = T0 / k + delta + path_changes(m, X[None])[0]
    return X, np.where(e > 0, k * e, 0.0)


def assert_tensions(T, T_ref, rtol=1e-8):
    assert np.max(np.abs(T - T_ref)) <= rtol * np.max(T_ref)


# ---------------------------------------------------------------------------------------------- forward


@pytest.mark.parametrize("general", [False, True])
def test_equals_the_energy_minimum_on_random_manipulators_with_slack_tendons(general):
    rng = np.random.default_rng(7 if general else 3)
    slack_seen = 0
    for _ in range(3):
        m = random_manipulator(rng, general)
        k, T0 = m.tendon_stiffnesses, m.tendon_pretensions
        delta = rng.uniform(-1.5e-3, 1.0e-3, m.n_tendons)
        res = vnlkit.solve_displacements(m, delta)
        assert res.status == Status.OK and res.stable
        phi, T = reference(m, k, T0, delta)
        np.testing.assert_allclose(res.joint_angles, phi, rtol=0, atol=1e-8)
        assert_tensions(res.tensions, T)
        assert np.array_equal(res.slack, T == 0)
        slack_seen += int(res.slack.sum())
        # at the equilibrium the tendons are a tension-model equilibrium: the same balance with T fixed
        np.testing.assert_allclose(vnlkit.solve(m, res.tensions).joint_angles, res.joint_angles, atol=1e-10)
    assert slack_seen >= 2


def test_with_loads_coupled_equals_the_energy_minimum():
    rng = np.random.default_rng(11)
    loads = vnlkit.Loads(gravity=(0.0, 0.0, -9.81), tip_force=(0.03, -0.02, 0.0))
    for _ in range(2):
        m = random_manipulator(rng)
        k, T0 = m.tendon_stiffnesses, m.tendon_pretensions
        delta = rng.uniform(-0.6e-3, 0.6e-3, m.n_tendons)
        res = vnlkit.solve_displacements(m, delta, loads=loads)
        assert res.status == Status.OK and res.converged and res.stable
        phi, T = reference(m, k, T0, delta, loads)
        np.testing.assert_allclose(res.joint_angles, phi, rtol=0, atol=1e-8)
        assert_tensions(res.tensions, T)
        loaded = vnlkit.solve(m, res.tensions, loads=loads)  # the tension model's coupled solver, same tensions
        np.testing.assert_allclose(loaded.joint_angles, res.joint_angles, atol=1e-9)
        np.testing.assert_allclose(res.contact_forces, loaded.contact_forces, rtol=1e-7, atol=1e-9)


def two_segments():
    return vnlkit.Manipulator.from_segments([
        dict(joints=3, orientations=(0.0, np.pi / 2),
             tendon_sets=[dict(count=3, first_angle=0.3, stiffness=2e3, pretension=1.0)]),
        dict(joints=3, orientations=(0.0, np.pi / 2),
             tendon_sets=[dict(count=3, first_angle=1.2, stiffness=1e3, pretension=0.5)])])


def test_a_joint_every_tendon_leaves_slack_is_flagged_and_nan():
    m = two_segments()
    distal = m.tendon_end_disks == 6
    delta = np.where(distal, -2e-3, 0.0)  # pay the distal set out by 4x its pretension stretch
    delta[np.flatnonzero(~distal)[0]] = 0.4e-3
    res = vnlkit.solve_displacements(m, delta)
    assert int(res.status) == Status.SLACK_JOINT and not res.valid
    assert np.all(np.isnan(res.joint_angles[3:])) and np.all(np.isfinite(res.joint_angles[:3]))
    assert np.all(np.isnan(res.tip_pose[:3]))
    assert res.slack[distal].all() and not res.slack[~distal].any()
    assert np.all(res.tensions[distal] == 0)
    # the defined joints and tensions: the energy minimum over joints 1..3
    phi, T = reference(m, m.tendon_stiffnesses, m.tendon_pretensions, delta, free=[0, 1, 2])
    np.testing.assert_allclose(res.joint_angles[:3], phi[:3], atol=1e-8)
    assert_tensions(res.tensions, T)
    (idx, msg), = res.errors()
    gone = np.flatnonzero(distal).tolist()
    assert idx == () and msg.startswith(f"joint 4 is slack: every tendon crossing it ({gone}) went slack")
    # under loads nothing below a floppy joint is defined either (a force on disk 1 leaves joints 4-6 floppy;
    # gravity would make the upright distal segment fall until a paid-out tendon catches it: then it is defined)
    push = vnlkit.Loads(point_forces=(vnlkit.PointForce(disk=1, force=(0.0, 0.01, 0.0)),))
    loaded = vnlkit.solve_displacements(m, delta, loads=push)
    assert int(loaded.status) == Status.SLACK_JOINT and np.all(np.isnan(loaded.joint_angles))


def test_zero_displacement_is_solve_under_the_pretensions():
    m = vnlkit.load("paper-4").replace(tendon_stiffnesses=np.full(8, 1.5e3), tendon_pretensions=np.full(8, 1.2))
    res = vnlkit.solve_displacements(m, np.zeros(8))  # balanced pretensions hold it straight
    ref = vnlkit.solve(m, m.tendon_pretensions)
    np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.tensions, m.tendon_pretensions, rtol=1e-12)
    np.testing.assert_allclose(res.tip_pose, ref.tip_pose, rtol=0, atol=1e-12)
    # unbalanced pretensions bend it, and the bend changes the tensions: the elastic answer is the energy minimum
    m2 = m.replace(tendon_pretensions=[2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    res2 = vnlkit.solve_displacements(m2, np.zeros(8))
    phi, T = reference(m2, m2.tendon_stiffnesses, m2.tendon_pretensions, np.zeros(8))
    np.testing.assert_allclose(res2.joint_angles, phi, atol=1e-8)
    assert_tensions(res2.tensions, T)
    # soft tendons (weights on strings): the tensions stay at the pretensions and the shape tends to solve's
    soft = m2.replace(tendon_stiffnesses=np.full(8, 1e-2))
    res3 = vnlkit.solve_displacements(soft, np.zeros(8))
    np.testing.assert_allclose(res3.joint_angles, vnlkit.solve(m2, m2.tendon_pretensions).joint_angles, atol=1e-5)
    # stiff ones lock it: any bend stretches some tendon (an antagonistic pair is not conserved)
    stiff = m2.replace(tendon_stiffnesses=np.full(8, 1e9))
    res4 = vnlkit.solve_displacements(stiff, np.zeros(8))
    assert res4.valid and np.abs(res4.joint_angles).max() < 1e-5


def test_sign_convention_pulling_a_tendon_in_bends_toward_it():
    m = vnlkit.load("paper-2").replace(tendon_stiffnesses=[2e3] * 4, tendon_pretensions=[1.0] * 4)
    res = vnlkit.solve_displacements(m, [0.0, 0.5e-3, 0.0, 0.0])  # tendon 1 at 90 deg: +y of the theta=0 joints
    assert np.all(res.joint_angles[0::2] < 0)  # as a larger tension on it would (docs/conventions.md)
    assert res.tensions[1] > 1.0
    dl = vnlkit.tendon_length_changes(m, res.joint_angles)
    np.testing.assert_allclose(res.tensions, 1.0 + 2e3 * (np.array([0, 0.5e-3, 0, 0]) + dl), rtol=1e-12)
    np.testing.assert_allclose(vnlkit.elastic_tensions(m, [0.0, 0.5e-3, 0.0, 0.0], res.joint_angles),
                               res.tensions, rtol=1e-14)


def test_batch_rows_flagged_and_computed():
    m = two_segments()
    rng = np.random.default_rng(5)
    D = rng.uniform(-0.4e-3, 0.4e-3, (2, 3, m.n_tendons))
    D[1, 1, 2] = np.nan
    D[0, 2] = np.where(m.tendon_end_disks == 6, -3e-3, 0.0)
    res = vnlkit.solve_displacements(m, D)
    assert res.status.shape == (2, 3) and res.joint_angles.shape == (2, 3, 6) and res.tip_pose.shape == (2, 3, 4, 4)
    assert res.tensions.shape == res.slack.shape == res.displacements.shape == (2, 3, m.n_tendons)
    assert res.status[1, 1] == Status.NONFINITE_DISPLACEMENT and res.status[0, 2] == Status.SLACK_JOINT
    assert np.all(np.isnan(res.joint_angles[1, 1])) and np.all(np.isnan(res.tensions[1, 1]))
    assert dict(res.errors())[(1, 1)] == "displacements[2] is nan; displacements must be finite"
    for i in range(2):
        for j in range(3):
            if res.status[i, j] == Status.OK:
                one = vnlkit.solve_displacements(m, D[i, j])
                np.testing.assert_allclose(res.joint_angles[i, j], one.joint_angles, atol=1e-13)
                np.testing.assert_allclose(res.tensions[i, j], one.tensions, rtol=1e-12)
    assert int((res.status == 0).sum()) == 4


def test_stiffness_is_the_hessian_of_the_energy():
    rng = np.random.default_rng(2)
    m = random_manipulator(rng)
    delta = rng.uniform(-0.3e-3, 0.3e-3, m.n_tendons)
    res = vnlkit.solve_displacements(m, delta)
    f = lambda P: energy(m, m.tendon_stiffnesses, m.tendon_pretensions, delta, P)  # noqa: E731
    h, n = 1e-5, m.n_joints
    Gs = fd_gradient(f, res.joint_angles[None] + h * np.concatenate([np.eye(n), -np.eye(n)]))
    H = (Gs[:n] - Gs[n:]).T / (2 * h)
    K = res.tendon_stiffness_matrix
    np.testing.assert_allclose(K, H, rtol=0, atol=1e-6 * np.abs(K).max())
    assert res.min_eigenvalue == pytest.approx(np.linalg.eigvalsh(K)[0], rel=1e-12)
    # displacement control is stiffer than holding the same tensions
    assert res.min_eigenvalue > np.linalg.eigvalsh(vnlkit.joint_stiffness(m, res.tensions))[0]


# ---------------------------------------------------------------------------------------------- inverse


def test_displacements_for_angles_round_trip():
    m = vnlkit.load("paper-4").replace(tendon_stiffnesses=np.full(8, 1.5e3), tendon_pretensions=np.full(8, 1.0))
    phi = vnlkit.solve(m, [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]).joint_angles
    sol = vnlkit.displacements_for_angles(m, phi, min_tension=0.3)
    assert sol.tensions.min() == pytest.approx(0.3, abs=1e-12)
    back = vnlkit.solve_displacements(m, sol.displacements)
    np.testing.assert_allclose(back.joint_angles, phi, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.tensions, sol.tensions, rtol=1e-9)
    assert not back.slack.any()
    loads = vnlkit.Loads(gravity=(0.0, 0.0, -9.81), tip_force=(0.02, 0.01, 0.0))
    phi_l = vnlkit.solve(m, [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5], loads=loads).joint_angles
    sol_l = vnlkit.displacements_for_angles(m, phi_l, min_tension=0.3, loads=loads)
    back_l = vnlkit.solve_displacements(m, sol_l.displacements, loads=loads)
    np.testing.assert_allclose(back_l.joint_angles, phi_l, rtol=0, atol=1e-9)


def test_displacements_for_tip_round_trip():
    m = vnlkit.load("paper-4").replace(tendon_stiffnesses=np.full(8, 1.5e3), tendon_pretensions=np.full(8, 1.0))
    target = np.array([0.02, -0.02, 0.1])
    sol = vnlkit.displacements_for_tip(m, target, min_tension=0.2)
    assert sol.reachable and sol.position_error < 1e-7 and sol.tensions.min() >= 0.2 - 1e-12
    back = vnlkit.solve_displacements(m, sol.displacements)
    np.testing.assert_allclose(back.joint_angles, sol.joint_angles, rtol=0, atol=1e-9)
    assert np.linalg.norm(back.tip_pose[:3, 3] - target) < 1e-7


# ---------------------------------------------------------------------------------------------- errors, files


def test_bad_input_one_clear_error():
    m = vnlkit.load("paper-1")
    with pytest.raises(vnlkit.ActuationError, match=r"tendons\[0\] has no stiffness"):
        vnlkit.solve_displacements(m, [0.0, 0.0])
    half = m.replace(tendon_stiffnesses=[1e3, np.nan])
    with pytest.raises(vnlkit.ActuationError, match=r"^tendons\[1\] has no stiffness"):
        vnlkit.solve_displacements(half, [0.0, 0.0])
    with pytest.raises(vnlkit.ActuationError, match=r"tendons\[1\] has no stiffness"):
        vnlkit.displacements_for_angles(half, np.zeros(9))
    ok = m.replace(tendon_stiffnesses=[1e3, 1e3])
    with pytest.raises(vnlkit.ActuationError, match=r"^displacements\[1\] is inf; displacements must be finite"):
        vnlkit.solve_displacements(ok, [0.0, np.inf])
    with pytest.raises(vnlkit.ShapeError, match=r"Expected `displacements` to have shape \(\.\.\., 2\)"):
        vnlkit.solve_displacements(ok, [0.0, 0.0, 0.0])
    with pytest.raises(vnlkit.GeometryError, match=r"tendons\[1\]: stiffness must be positive and finite, got -1 N/mm"):
        m.replace(tendon_stiffnesses=[1e3, -1e3])
    with pytest.raises(vnlkit.GeometryError, match=r"tendons\[0\]: pretension must be non-negative"):
        m.replace(tendon_pretensions=[-1.0, 0.0])


EXPLICIT = """
[[disks]]
length_mm = 12.0
radius_mm = 5.0
[[disks]]
length_mm = 12.0
radius_mm = 5.0
[[joints]]
orientation_deg = 0.0
curve_radius_mm = 6.0
[[tendons]]
angle_deg = 90.0
offset_mm = 3.5
end_disk = 1
stiffness_N_per_mm = 2.5
pretension_N = 0.75
[[tendons]]
angle_deg = 270.0
offset_mm = 3.5
end_disk = 1
"""


def test_file_keys_both_forms_exact_round_trip():
    m = vnlkit.loads_toml(EXPLICIT)
    np.testing.assert_array_equal(m.tendon_stiffnesses, [2500.0, np.nan])
    np.testing.assert_array_equal(m.tendon_pretensions, [0.75, 0.0])
    assert vnlkit.loads_toml(vnlkit.dumps_toml(m)) == m
    with pytest.raises(vnlkit.ActuationError, match=r"tendons\[1\] has no stiffness"):
        vnlkit.solve_displacements(m, [0.0, 0.0])
    compact = """
[[segments]]
joints = 4
orientations_deg = [0.0, 90.0]
[[segments.tendon_sets]]
count = 4
stiffness_N_per_mm = 1.7
pretension_N = 1.1
"""
    c = vnlkit.loads_toml(compact)
    np.testing.assert_allclose(c.tendon_stiffnesses, np.full(4, 1700.0), rtol=1e-15)
    assert c.tendon_pretensions.tolist() == [1.1] * 4
    assert vnlkit.loads_toml(vnlkit.dumps_toml(c)) == c
    rng = np.random.default_rng(0)
    odd = c.replace(tendon_stiffnesses=rng.uniform(100, 9000, 4), tendon_pretensions=rng.uniform(0, 3, 4))
    assert vnlkit.loads_toml(vnlkit.dumps_toml(odd)) == odd  # exact, bit for bit
    assert odd != c and vnlkit.load("paper-1") == vnlkit.load("paper-1").replace(tendon_stiffnesses=None)
    with pytest.raises(vnlkit.FileFormatError, match=r"tendons\[0\]\.stiffness_N_per_mm: must be positive, got 0"):
        vnlkit.loads_toml(EXPLICIT.replace("stiffness_N_per_mm = 2.5", "stiffness_N_per_mm = 0"))
    with pytest.raises(vnlkit.FileFormatError, match=r"segments\[0\]\.tendon_sets\[0\]\.pretension_N: must be >= 0"):
        vnlkit.loads_toml(compact.replace("pretension_N = 1.1", "pretension_N = -1"))


def test_the_readme_example_runs_and_its_numbers_hold():
    import pathlib

    text = (pathlib.Path(__file__).parent.parent / "README.md").read_text()
    code = re.search(r"## Displacement actuation.*?```python\n(.*?)```", text, re.S).group(1)
    ns: dict = {"vnlkit": vnlkit}
    exec(compile(code, "README.md", "exec"), ns)
    res, sol = ns["res"], ns["sol"]
    np.testing.assert_allclose(res.tensions, [1.098, 0.0, 0.9965, 0.0], atol=5e-4)
    assert res.slack.tolist() == [False, True, False, True] and res.valid
    back = vnlkit.solve_displacements(ns["m"], sol.displacements)
    np.testing.assert_allclose(back.joint_angles, res.joint_angles, atol=1e-9)
    assert sol.tensions.min() == pytest.approx(0.2, abs=1e-12)


# ---------------------------------------------------------------------------------------------- CLI


def _cli(capsys, *argv):
    from vnlkit.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_solve_displacements_gives_the_api_numbers(tmp_path, capsys):
    import json

    path = tmp_path / "m.toml"
    path.write_text("[[segments]]\njoints = 9\norientations_deg = [0.0, 90.0]\n[[segments.tendon_sets]]\n"
                    "count = 4\nstiffness_N_per_mm = 2.0\npretension_N = 1.0\n")
    m = vnlkit.load(path)
    D = [1.0, -0.25, -1.0, 0.125]  # mm
    api = vnlkit.solve_displacements(m, np.array(D) * 1e-3, loads=vnlkit.Loads(gravity=(0.0, 0.0, -9.81)))
    code, out, err = _cli(capsys, "solve", str(path), "--displacements-mm=" + ",".join(map(repr, D)),
                          "--gravity", "0,0,-9.81", "--json")
    assert code == 0, err
    doc = json.loads(out)
    np.testing.assert_allclose(doc["joint_angles_rad"], api.joint_angles, rtol=0, atol=1e-15)
    np.testing.assert_allclose(doc["tensions_N"], api.tensions, rtol=1e-15)
    np.testing.assert_allclose(doc["tip_pose_m"], api.tip_pose, rtol=0, atol=1e-15)
    assert doc["slack"] == api.slack.tolist() and doc["displacements_mm"] == D and doc["status"] == 0
    # the readable form; overriding the file's stiffness and pretension from the command line
    k, T0 = [3.0, 2.0, 1.0, 2.5], [0.5, 1.0, 1.5, 0.0]
    api2 = vnlkit.solve_displacements(m, np.array(D) * 1e-3, stiffnesses=np.array(k) * 1e3, pretensions=T0)
    code, out, err = _cli(capsys, "solve", str(path), "--displacements-mm=" + ",".join(map(repr, D)),
                          "--stiffness-N-per-mm", ",".join(map(str, k)), "--pretension-N", ",".join(map(str, T0)))
    assert code == 0, err
    rows = [line.split() for line in out.splitlines() if re.match(r"^\s+\d+\s", line)]
    np.testing.assert_allclose([float(r[2]) for r in rows], np.degrees(api2.joint_angles), atol=5e-5)
    # a slack joint: undefined angles are null in JSON, "undefined" in the table, never numbers
    code, out, err = _cli(capsys, "solve", str(path), "--displacements-mm=-1,-1,-1,-1", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["status"] == Status.SLACK_JOINT and doc["joint_angles_rad"] == [None] * 9
    assert "joint 1 is slack" in doc["error"]


@pytest.mark.parametrize("argv, message", [
    (["--displacements-mm", "1,0"], "error: tendons[0] has no stiffness"),
    (["--displacements-mm", "1,0,0", "--stiffness-N-per-mm", "2,2"],
     "error: --displacements-mm: paper-1 has 2 tendons, got 3 displacements ('1,0,0')"),
    (["--displacements-mm", "1,nan", "--stiffness-N-per-mm", "2,2"],
     "error: --displacements-mm: every value must be finite, got '1,nan'"),
    (["--tensions", "1,1", "--displacements-mm", "1,0"], "error: argument --displacements-mm: not allowed with"),
    (["--tensions", "1,1", "--pretension-N", "1,1"], "error: --stiffness-N-per-mm and --pretension-N apply only"),
])
def test_cli_bad_displacement_input_one_error_line(capsys, argv, message):
    code, out, err = _cli(capsys, "solve", "paper-1", *argv)
    assert code == 2 and err.startswith(message) and len(err.strip().splitlines()) == 1


def test_compiled_equals_the_numpy_reference():
    """Without loads on equal circles the compiled kernel (Newton on the convex potential from straight) gives the
    reference's numbers: rows whose tensions are all clearly taut or slack (a tendon on the verge of slack at the
    minimum leaves a flat valley, where any point of it is a minimum)."""
    rng = np.random.default_rng(31)
    compared = slack = 0
    for _ in range(3):
        m = random_manipulator(rng)
        k, T0 = m.tendon_stiffnesses, m.tendon_pretensions
        D = rng.uniform(-1.2, 1.0, (6, m.n_tendons)) * T0 / k
        D[0] = np.nan
        a = vnlkit.solve_displacements(m, D)
        b = vnlkit.solve_displacements(m, D, kernel="numpy")
        assert a.status[0] == b.status[0] == Status.NONFINITE_DISPLACEMENT
        clear = ~((b.tensions > 0) & (b.tensions < 1e-6 * np.nanmax(b.tensions))).any(axis=-1) & (b.status != 8)
        np.testing.assert_array_equal(a.status[clear], b.status[clear])
        np.testing.assert_allclose(a.joint_angles[clear], b.joint_angles[clear], rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.tensions[clear], b.tensions[clear], rtol=0, atol=1e-10 * np.nanmax(b.tensions))
        np.testing.assert_array_equal(a.slack[clear], b.slack[clear])
        ok = clear & (b.status == 0)
        np.testing.assert_allclose(a.tip_pose[ok], b.tip_pose[ok], rtol=0, atol=1e-12)
        assert a.errors() == b.errors() or not clear.all()
        compared += int(clear.sum())
        slack += int(b.slack[clear].sum())
    assert compared >= 12 and slack > 0
    one = vnlkit.solve_displacements(m, D[1])
    np.testing.assert_array_equal(one.joint_angles, a.joint_angles[1])
