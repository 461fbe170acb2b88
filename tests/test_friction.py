"""Tendon friction (docs/model.md section 8): capstan turns, sliding branches, paths and their energy.

The independent paths: the turns from the world hole positions and disk axes (kinematics only); every disk's
force and moment balance in the world frame with explicit normal and friction forces at each hole edge; and a
scipy root of the joints' moment balances assembled from the world geometry.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize

import vnlkit
from vnlkit import _friction
from vnlkit import _kinematics as kin
from conftest import random_manipulator


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def general(rng, n=None, m=None):
    """A random manipulator whose joints mix unequal circles and ellipses."""
    base = random_manipulator(rng, n, m)
    faces = []
    for k in range(base.n_joints):
        r = base.curve_radii[k]
        c = max(base.disk_radii[k], base.disk_radii[k + 1])
        if rng.random() < 0.5:
            faces.append((vnlkit.Circle(r), vnlkit.Circle(r * rng.uniform(1.1, 2.0))))
        else:
            faces.append((vnlkit.Ellipse(c * rng.uniform(1.05, 1.6), r * rng.uniform(0.7, 1.5)), vnlkit.Circle(r)))
    return base.replace(faces=tuple(faces))


def cases(seed, count, faces=False):
    """Random manipulators (circles, or mixed faces), tensions, coefficients and directions; no span closed
    (a hole at the contact: its direction is a limit, which the world-geometry oracle does not take)."""
    rng = np.random.default_rng(seed)
    done = 0
    while done < count:
        n = int(rng.integers(1, 7))
        m = general(rng, n) if faces else random_manipulator(rng, n)
        T = rng.uniform(0.2, 3.0, m.n_tendons)
        g, _, _ = vnlkit.span_terms(m, vnlkit.solve(m, T).joint_angles)
        if g[m.crossing].min() < 1e-6:
            continue
        done += 1
        mu = rng.uniform(0.0, 0.3, m.n_tendons)
        s = rng.choice([-1.0, 1.0], m.n_tendons)
        yield m, T, mu, s


# ------------------------------------------------------------------------- independent geometry
def world_turns(m, phi):
    """Per tendon and joint, the turns at the lower and upper hole edges from the world geometry."""
    H = vnlkit.hole_positions(m, phi)  # (nt, n, 2, 3)
    D = vnlkit.disk_poses(m, phi)
    out = np.zeros((m.n_tendons, m.n_joints, 2))
    for j in range(m.n_tendons):
        for k in range(1, m.tendon_end_disks[j] + 1):
            v = H[j, k - 1, 1] - H[j, k - 1, 0]
            g = np.linalg.norm(v)
            if g < 1e-12:
                continue
            v /= g
            out[j, k - 1, 0] = np.arccos(np.clip(v @ D[k - 1][:3, 2], -1, 1))
            out[j, k - 1, 1] = np.arccos(np.clip(v @ D[k][:3, 2], -1, 1))
    return out


def capstan_tensions(m, T, mu, s, phi):
    """Span tensions on a sliding branch from the world turns: each edge at its capstan bound."""
    A = world_turns(m, phi)
    t = np.zeros((m.n_tendons, m.n_joints))
    for j in range(m.n_tendons):
        tension = T[j]
        for k in range(m.tendon_end_disks[j]):
            tension *= np.exp(-s[j] * mu[j] * A[j, k, 0])  # leaving disk k
            t[j, k] = tension
            tension *= np.exp(-s[j] * mu[j] * A[j, k, 1])  # entering disk k+1
    return t


def disk_balance(m, res, span_tensions, inner, tip_force=None):
    """Net force (N) and moment about the origin (N m) on every moving disk, in the world frame.

    At every hole edge the tendon presses on the disk with the normal force ``t_m (d_out - d_in)`` and drags it
    with the friction force ``(t_out - t_in) (d_in + d_out) / 2`` (``d_in``, ``d_out`` the tendon's directions
    into and out of the edge, ``t_m`` the mean tension); their sum is ``t_out d_out - t_in d_in``.  ``inner``
    ``(nt, n_disks)`` is the tension inside each disk's hole (between its two edges); the knot holds the rest.
    """
    P = vnlkit.hole_positions(m, res.joint_angles)
    D = res.disk_poses
    n = m.n_joints
    F = np.zeros((n + 1, 3))
    M = np.zeros((n + 1, 3))

    def add(body, f, p):
        F[body] += f
        M[body] += np.cross(p, f)

    def edge(body, t_in, d_in, t_out, d_out, p):
        normal = 0.5 * (t_in + t_out) * (d_out - d_in)
        friction = (t_out - t_in) * 0.5 * (d_in + d_out)
        add(body, normal + friction, p)

    for j in range(m.n_tendons):
        e = m.tendon_end_disks[j]
        for k in range(1, e + 1):
            lo, up = P[j, k - 1]
            gap = np.linalg.norm(up - lo)
            v = (up - lo) / gap if gap > 1e-9 else (D[k - 1][:3, 2] + D[k][:3, 2]) / np.linalg.norm(
                D[k - 1][:3, 2] + D[k][:3, 2])
            t = span_tensions[j, k - 1]
            edge(k - 1, inner[j, k - 1], D[k - 1][:3, 2], t, v, lo)  # leaving disk k-1
            edge(k, t, v, inner[j, k], D[k][:3, 2], up)  # entering disk k
        # the knot on the top of disk e takes the tension inside its hole (a force along the hole)
        add(e, -inner[j, e] * D[e][:3, 2], P[j, e - 1, 1])  # along the hole's line
    _, _, _, _, _, c, _ = kin._contact_frames(m, res.joint_angles)
    for k in range(1, n + 1):
        R = D[k][:3, :3] @ _rz(m.joint_orientations[k - 1])  # paper frame of disk k
        f = R @ res.contact_forces[k - 1]
        mo = R @ res.contact_moments[k - 1]
        add(k, f, c[k - 1])
        M[k] += mo
        add(k - 1, -f, c[k - 1])
        M[k - 1] -= mo
    if tip_force is not None:
        add(n, np.asarray(tip_force), res.tip_pose[:3, 3])
    return F[1:], M[1:]


def inner_tensions(m, T, mu, s, phi):
    """Tension inside every disk's hole on a sliding branch (after its bottom edge)."""
    A = world_turns(m, phi)
    out = np.zeros((m.n_tendons, m.n_disks))
    for j in range(m.n_tendons):
        tension = T[j]
        out[j, 0] = tension
        for k in range(m.tendon_end_disks[j]):
            tension *= np.exp(-s[j] * mu[j] * (A[j, k, 0] + A[j, k, 1]))
            out[j, k + 1] = tension
    return out


def world_moments(m, T, mu, s, phi):
    """Each joint's balance from the world geometry: the moment about its contact line of its span forces."""
    t = capstan_tensions(m, T, mu, s, phi)
    H = vnlkit.hole_positions(m, phi)
    _, _, _, _, u, c, _ = kin._contact_frames(m, phi)
    out = np.zeros(m.n_joints)
    for k in range(m.n_joints):
        for j in np.flatnonzero(m.crossing[:, k]):
            lo, up = H[j, k]
            v = up - lo
            g = np.linalg.norm(v)
            if g > 1e-12:
                out[k] += u[k] @ np.cross(up - c[k], -t[j, k] * v / g)
    return out


# -------------------------------------------------------------------------------------- the turns
@pytest.mark.parametrize("faces", [False, True])
def test_edge_turns_match_the_world_geometry(faces):
    rng = np.random.default_rng(3)
    for _ in range(6):
        m = general(rng) if faces else random_manipulator(rng)
        phi = rng.uniform(-0.6, 0.6, m.n_joints) * m.contact_range / np.maximum(m.contact_range, 1.0)
        A, _ = _friction.edge_turns(m, phi)
        np.testing.assert_allclose(A, world_turns(m, phi), rtol=0, atol=1e-9)


def test_equal_circles_turn_by_half_the_angle_at_each_edge():
    """The general-face construction on two equal circles gives |phi|/2 at both edges (the bisector)."""
    m = vnlkit.load("paper-6")
    phi = np.linspace(-1.0, 1.0, m.n_joints)
    v, w = _friction._plane_spans(m, phi)  # the general-face span vectors, forced on circles
    th = np.arctan2(-v[..., 0], v[..., 1])
    np.testing.assert_allclose(np.where(m.crossing, th, 0), np.where(m.crossing, phi / 2, 0), rtol=0, atol=1e-14)
    A, dA = _friction.edge_turns(m, phi)
    np.testing.assert_allclose(A, (np.abs(phi)[:, None] / 2 * m.crossing[..., None]) * np.ones(2), atol=0)
    beta = _friction.span_turns(m, phi)
    expect = (np.cumsum(np.abs(phi)) - np.abs(phi) / 2) * m.crossing
    np.testing.assert_allclose(beta, expect, rtol=0, atol=1e-15)


@pytest.mark.parametrize("faces", [False, True])
def test_turn_rates_are_the_derivatives(faces):
    rng = np.random.default_rng(4)
    for _ in range(4):
        m = general(rng) if faces else random_manipulator(rng)
        phi = rng.uniform(0.05, 0.5, m.n_joints) * rng.choice([-1, 1], m.n_joints)
        _, dA = _friction.edge_turns(m, phi)
        h = 1e-6
        Ap, _ = _friction.edge_turns(m, phi + h)
        Am, _ = _friction.edge_turns(m, phi - h)
        np.testing.assert_allclose(dA, (Ap - Am) / (2 * h), rtol=1e-6, atol=1e-7)


# ------------------------------------------------------------------------------- sliding branches
@pytest.mark.parametrize("faces", [False, True])
def test_branch_against_an_independent_solution(faces):
    """vnlkit's branch vs a scipy root of the world-frame joint balances, with world-geometry capstan tensions."""
    for m, T, mu, s in cases(11 if faces else 10, 4, faces):
        res = vnlkit.solve(m, T, friction=mu, sliding=s)
        assert res.valid and res.converged
        ref = optimize.root(lambda p, m=m, T=T, mu=mu, s=s: world_moments(m, T, mu, s, p) / T.sum() / 1e-3,
                            vnlkit.solve(m, T).joint_angles, method="hybr", tol=1e-15)
        np.testing.assert_allclose(res.joint_angles, ref.x, rtol=0, atol=1e-9)
        t = capstan_tensions(m, T, mu, s, res.joint_angles)
        np.testing.assert_allclose(res.span_tensions, t, rtol=1e-9, atol=0)


@pytest.mark.parametrize("faces", [False, True])
def test_every_disk_balances_with_explicit_edge_friction(faces):
    """Joint k's balance uses only the span-k tensions: the world balance of every disk, with the friction
    and normal forces at every hole edge and the contact loads vnlkit reports, closes."""
    rng = np.random.default_rng(12)
    for m, T, mu, s in cases(13 if faces else 12, 4, faces):
        tip = rng.normal(0, 0.02, 3) if rng.random() < 0.5 else None
        loads = vnlkit.Loads(tip_force=tuple(tip)) if tip is not None else None
        res = vnlkit.solve(m, T, friction=mu, sliding=s, loads=loads)
        assert res.valid
        inner = inner_tensions(m, T, mu, s, res.joint_angles)
        F, M = disk_balance(m, res, res.span_tensions, inner, tip)
        assert np.abs(F).max() <= 1e-9 * T.sum()
        assert np.abs(M).max() <= 1e-9 * T.sum() * m.straight_length
        # the capstan bound holds at every edge, at equality (sliding)
        A = world_turns(m, res.joint_angles)
        for j in range(m.n_tendons):
            seq = [T[j]]
            for k in range(m.tendon_end_disks[j]):
                seq.append(res.span_tensions[j, k])
                ratio = seq[-1] / seq[-2]
                turn = A[j, k, 0] + (A[j, k - 1, 1] if k else 0.0)
                np.testing.assert_allclose(ratio, np.exp(-s[j] * mu[j] * turn), rtol=1e-12)


def test_friction_zero_is_the_frictionless_answer_exactly():
    rng = np.random.default_rng(20)
    for faces in (False, True):
        m = general(rng) if faces else random_manipulator(rng)
        T = rng.uniform(0.2, 3.0, (3, m.n_tendons))
        loads = vnlkit.Loads(tip_force=(0.01, -0.005, 0.0))
        for kw in ({}, {"loads": loads}):
            a = vnlkit.solve(m, T, **kw)
            for f in (0.0, np.zeros(m.n_tendons)):
                b = vnlkit.solve(m, T, friction=f, sliding=np.ones(m.n_tendons), **kw)
                np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
                np.testing.assert_array_equal(a.contact_forces, b.contact_forces)
            mf = m.replace(tendon_friction=np.full(m.n_tendons, 0.2))
            c = vnlkit.solve(mf, T, friction=0.0, **kw)
            np.testing.assert_array_equal(a.joint_angles, c.joint_angles)
            np.testing.assert_array_equal(c.span_tensions, np.where(m.crossing, T[..., None], 0.0))


def test_the_same_direction_and_coefficient_everywhere_keeps_the_shape():
    """t_jk = T_j exp(-s mu beta_jk) with one s mu: all span tensions at joint k scale together."""
    for m, T, _, _ in cases(30, 4):
        base = vnlkit.solve(m, T)
        for s in (1.0, -1.0):
            res = vnlkit.solve(m, T, friction=0.25, sliding=np.full(m.n_tendons, s))
            np.testing.assert_allclose(res.joint_angles, base.joint_angles, rtol=0, atol=1e-12)
            ratio = res.span_tensions / np.where(m.crossing, T[:, None], 1.0)
            col = np.nanmax(np.where(m.crossing, ratio, np.nan), axis=0)
            np.testing.assert_allclose(np.where(m.crossing, ratio, col), np.broadcast_to(col, ratio.shape), rtol=1e-14)
            assert np.all((ratio[m.crossing] < 1) if s > 0 else (ratio[m.crossing] > 1))


def test_sliding_none_follows_the_frictionless_length_changes():
    m = vnlkit.load("paper-4")
    T = np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    s = np.where(vnlkit.solve(m, T).tendon_length_changes <= 0, 1.0, -1.0)
    a = vnlkit.solve(m, T, friction=0.1)
    b = vnlkit.solve(m, T, friction=0.1, sliding=s)
    np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
    np.testing.assert_array_equal(a.sliding, s)
    # pulling one tendon of paper-1: friction holds back the bend, more toward the tip
    r0 = vnlkit.solve("paper-1", [2.0, 1.0])
    r = vnlkit.solve("paper-1", [2.0, 1.0], friction=0.1)
    assert np.all(np.abs(r.joint_angles) < np.abs(r0.joint_angles))
    assert np.all(np.diff(np.abs(r.joint_angles)) < 0)


def test_batches_match_single_rows_and_flag_bad_rows():
    m = vnlkit.load("paper-6")
    rng = np.random.default_rng(5)
    T = rng.uniform(0.5, 3.0, (6, m.n_tendons))
    T[2, 0] = -1.0
    res = vnlkit.solve(m, T, friction=0.15)
    assert res.status.tolist() == [0, 0, 2, 0, 0, 0]
    for i in (0, 1, 3, 5):
        one = vnlkit.solve(m, T[i], friction=0.15)
        np.testing.assert_allclose(res.joint_angles[i], one.joint_angles, rtol=0, atol=1e-14)
        np.testing.assert_allclose(res.span_tensions[i], one.span_tensions, rtol=1e-14)
    assert np.isnan(res.joint_angles[2]).all() and np.isnan(res.span_tensions[2]).all()
    with pytest.raises(vnlkit.TensionError):
        vnlkit.solve(m, T[2], friction=0.15)
    with pytest.raises(vnlkit.ShapeError):
        vnlkit.solve(m, T[0], friction=[0.1, 0.2])
    with pytest.raises(vnlkit.SolveError, match="friction"):
        vnlkit.solve(m, T[0], friction=-0.1)
    with pytest.raises(vnlkit.SolveError, match="sliding"):
        vnlkit.solve(m, T[0], friction=0.1, sliding=np.zeros(m.n_tendons))


def test_file_friction_is_the_default_and_the_keyword_overrides_it(tmp_path):
    text = vnlkit.dumps_toml(vnlkit.load("paper-1"))
    text = text.replace("end_disk = 9\n", "end_disk = 9\nfriction = 0.1\n", 1)
    p = tmp_path / "f.toml"
    p.write_text(text)
    m = vnlkit.load(p)
    assert m.tendon_friction.tolist() == [0.1, 0.0]
    assert vnlkit.loads_toml(vnlkit.dumps_toml(m)) == m
    T = [2.0, 1.0]
    np.testing.assert_array_equal(vnlkit.solve(m, T).joint_angles,
                                  vnlkit.solve("paper-1", T, friction=[0.1, 0.0]).joint_angles)
    np.testing.assert_array_equal(vnlkit.solve(m, T, friction=0).joint_angles, vnlkit.solve("paper-1", T).joint_angles)
    compact = ("[[segments]]\njoints = 4\n[[segments.tendon_sets]]\ncount = 2\nfirst_angle_deg = 90\n"
               "friction = 0.2\n")
    mc = vnlkit.loads_toml(compact)
    assert mc.tendon_friction.tolist() == [0.2, 0.2]
    with pytest.raises(vnlkit.FileFormatError, match=r"tendons\[0\].friction: must be >= 0"):
        vnlkit.loads_toml(text.replace("friction = 0.1", "friction = -0.1"))
    with pytest.raises(vnlkit.GeometryError, match=r"tendons\[1\]: friction"):
        vnlkit.load("paper-1").replace(tendon_friction=[0.1, np.nan])


# ------------------------------------------------------------------------------------------------ paths
def ramp(T0, T1, steps):
    a = np.linspace(0.0, 1.0, steps)[:, None]
    return (1 - a) * np.asarray(T0, float) + a * np.asarray(T1, float)


def cycle(m, j, top, steps=21):
    """Tendon j's tension 1 -> top -> 1 N, every other tendon at 1 N."""
    up = np.ones((steps, m.n_tendons))
    up[:, j] = np.linspace(1.0, top, steps)
    return np.concatenate([up, up[-2::-1]])


@pytest.mark.parametrize("name,target", [("paper-1", [2.5, 1.0]), ("paper-3", [1.0, 1.5, 1.0])])
def test_loading_from_straight_is_the_pulling_branch(name, target):
    """Where each tendon slides one way at all its holes (here), the path is the branch of vnlkit.solve."""
    m = vnlkit.load(name)
    T = ramp(np.ones(m.n_tendons), target, 11)
    path = vnlkit.solve_path(m, T, friction=0.1)
    branch = vnlkit.solve(m, T, friction=0.1)
    np.testing.assert_allclose(path.joint_angles, branch.joint_angles, rtol=0, atol=1e-9)
    np.testing.assert_allclose(path.span_tensions, branch.span_tensions, rtol=1e-9, atol=0)
    # every hole slides, each tendon one way (the knot's hole never does)
    s = branch.sliding[-1]
    for j in range(m.n_tendons):
        e = m.tendon_end_disks[j]
        assert np.all(path.slip[-1, j, :e, 0] == s[j])
        assert np.all(path.slip[-1, j, :e - 1, 1] == s[j]) and path.slip[-1, j, e - 1, 1] == 0


def test_every_path_state_is_admissible_and_continuous():
    m = vnlkit.load("paper-6")
    rng = np.random.default_rng(7)
    T1 = rng.uniform(0.5, 3.0, m.n_tendons)
    T = np.concatenate([ramp(np.ones(8), T1, 9), ramp(T1, T1[::-1], 17)[1:], ramp(T1[::-1], np.ones(8), 9)[1:]])
    mu = rng.uniform(0.05, 0.2, m.n_tendons)
    path = vnlkit.solve_path(m, T, friction=mu)
    assert path.valid.all()
    for s in range(0, T.shape[0], 5):
        phi = path.joint_angles[s]
        A = world_turns(m, phi)
        ell = path._extra["path"].log_ratios[s]
        b = A[..., 0].copy()
        b[:, 1:] += A[:, :-1, 1]
        # within the capstan bounds (to the world geometry's precision: short spans lose digits)
        assert np.all(np.abs(ell) <= mu[:, None] * b * (1 + 1e-9) + 1e-10)
        t = path.span_tensions[s]
        ratio = np.concatenate([T[s][:, None], t], axis=1)
        np.testing.assert_allclose(np.where(m.crossing, ratio[:, 1:] / np.where(m.crossing, ratio[:, :-1], 1.0), 1.0),
                                   np.where(m.crossing, np.exp(ell), 1.0), rtol=1e-12)
        one = path_row(path, s)
        inner = np.concatenate([T[s][:, None], t], axis=1)  # any split of a hole's ratio between its edges
        F, M = disk_balance(m, one, t, inner)
        assert np.abs(F).max() <= 1e-9 * T[s].sum()
        assert np.abs(M).max() <= 1e-9 * T[s].sum() * m.straight_length
    # continuous input, continuous shape: halving the steps halves the largest change
    Tf = np.empty((2 * T.shape[0] - 1, m.n_tendons))
    Tf[0::2], Tf[1::2] = T, (T[:-1] + T[1:]) / 2
    fine = vnlkit.solve_path(m, Tf, friction=mu)
    d1 = np.abs(np.diff(path.joint_angles, axis=0)).max()
    d2 = np.abs(np.diff(fine.joint_angles, axis=0)).max()
    assert d2 <= 0.6 * d1 and d1 < 0.1


def path_row(path, s):
    """Row s of a path as a single Equilibrium (for the disk balance)."""
    class Row:
        pass
    r = Row()
    r.joint_angles = path.joint_angles[s]
    r.disk_poses = path.disk_poses[s]
    r.contact_forces = path.contact_forces[s]
    r.contact_moments = path.contact_moments[s]
    r.tip_pose = path.tip_pose[s]
    return r


def test_a_planar_cycle_is_hysteretic_and_ends_straight():
    m = vnlkit.load("paper-1")
    T = cycle(m, 0, 3.0)
    path = vnlkit.solve_path(m, T, friction=0.1)
    mid = T.shape[0] // 2
    np.testing.assert_allclose(path.joint_angles[-1], 0.0, atol=1e-9)
    # on the way down the same tensions hold a different shape, bent further (friction holds it)
    up, down = path.joint_angles[mid // 2], path.joint_angles[mid + mid // 2]
    np.testing.assert_array_equal(T[mid // 2], T[mid + mid // 2])
    assert np.all(np.abs(down) > np.abs(up) + 1e-3)
    # where the motion reverses the holes stick: the first step down moves no distal joint
    step = np.abs(path.joint_angles[mid + 1] - path.joint_angles[mid])
    assert step[-1] < 1e-6 and np.all(path.slip[mid + 1, :, -1] == 0) and np.all(path.slip[mid, :, -1, 0] != 0)
    # without friction the path is the frictionless solution at every step
    free = vnlkit.solve_path(m, T, friction=0.0)
    np.testing.assert_allclose(free.joint_angles, vnlkit.solve(m, T).joint_angles, rtol=0, atol=1e-12)


def test_cycle_work_equals_dissipation_and_grows_with_friction():
    m = vnlkit.load("paper-1")
    T = cycle(m, 0, 3.0, steps=31)
    W = []
    for mu in (0.0, 0.01, 0.02, 0.05):
        path = vnlkit.solve_path(m, T, friction=mu)
        w, e = path.actuator_work[-1], path.dissipation[-1]
        if mu == 0:
            assert abs(w) < 1e-12 and e == 0
        else:
            assert w > 0 and e > 0
            assert abs(w - e) <= 0.01 * e  # trapezoidal in the steps: equal to O(step^2)
        W.append(w)
    assert W[0] < W[1] < W[2] < W[3]
    # with gravity (a conservative load) too, over a loop in paper-6's tensions
    m6 = vnlkit.load("paper-6")
    top = [2.5, 1, 1, 1.5, 1, 1, 1, 1]
    T6 = np.concatenate([ramp(np.ones(8), top, 13), ramp(top, np.ones(8), 13)[1:]])
    g = vnlkit.Loads(gravity=(0, 0, -9.81))
    path = vnlkit.solve_path(m6, T6, friction=0.1, loads=g)
    np.testing.assert_allclose(path.actuator_work[-1], path.dissipation[-1], rtol=0.03)
    assert path.dissipation[-1] > 0
    # without loads the two agree along any history (the balance: sum_j t_jk g'_jk = 0), on any faces
    rng = np.random.default_rng(2)
    m = general(rng, 4, 3)
    T1 = rng.uniform(1.0, 3.0, 3)
    path = vnlkit.solve_path(m, np.concatenate([ramp(np.ones(3), T1, 9), ramp(T1, np.ones(3), 9)[1:]]), friction=0.15)
    assert path.actuator_work[0] == 0 and path.dissipation[-1] > 0
    np.testing.assert_allclose(path.actuator_work, path.dissipation, rtol=0.02, atol=1e-3 * path.dissipation[-1])


def test_path_input_errors():
    m = vnlkit.load("paper-1")
    with pytest.raises(vnlkit.TensionError, match=r"tensions\[2\]"):
        vnlkit.solve_path(m, [[1, 1], [2, 1], [-1, 1]], friction=0.1)
    with pytest.raises(vnlkit.ShapeError):
        vnlkit.solve_path(m, [1.0, 1.0], friction=0.1)
    with pytest.raises(AttributeError, match="solve_path"):
        _ = vnlkit.solve(m, [1.0, 1.0]).slip


def test_holes_of_one_tendon_can_slide_opposite_ways():
    """paper-4, loading from straight: a distal tendon pulled in overall pays out through the holes where its
    spans lengthen; the path follows each hole (and so differs from the one-direction branch)."""
    m = vnlkit.load("paper-4")
    T = ramp(np.ones(8), [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5], 11)
    path = vnlkit.solve_path(m, T, friction=0.1)
    slip = path.slip[-1, :, :, 0]
    mixed = [j for j in range(8) if len(set(slip[j, :m.tendon_end_disks[j]].tolist()) - {0}) > 1]
    assert mixed
    g, _, _ = vnlkit.span_terms(m, path.joint_angles)
    D = np.flip(np.cumsum(np.flip(g, -1), -1), -1)  # length beyond each disk
    dD = D[-1] - D[-2]
    moving = np.abs(dD) > 1e-9
    np.testing.assert_array_equal(slip[moving], -np.sign(dD[moving]))


def test_stiffness_on_a_branch_is_the_derivative_of_the_balance():
    """The friction tangent stiffness dG/dphi (analytic, lower-triangular coupling) against the sliding
    branch's response: a small tip force moves the equilibrium by K^-1 J^T f."""
    m = vnlkit.load("paper-4")
    T = np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    K = vnlkit.joint_stiffness(m, T, friction=0.1)
    assert np.abs(np.triu(K, 1)).max() == 0 and np.abs(np.tril(K, -1)).max() > 0
    base = vnlkit.solve(m, T, friction=0.1)
    f = np.array([0.0, 1e-4, 0.0])
    pushed = vnlkit.solve(m, T, friction=0.1, sliding=base.sliding, loads=vnlkit.Loads(tip_force=tuple(f)))
    J = vnlkit.tip_jacobian(m, base.joint_angles)
    np.testing.assert_allclose(pushed.joint_angles - base.joint_angles, np.linalg.solve(K, J[:3].T @ f),
                               rtol=2e-3, atol=1e-9)
    C = vnlkit.tip_compliance(m, T, friction=0.1)
    np.testing.assert_allclose(C, J @ np.linalg.solve(K, J.T), rtol=1e-12)
    np.testing.assert_array_equal(vnlkit.joint_stiffness(m, T, friction=0.0), vnlkit.joint_stiffness(m, T))


def test_cli_solve_friction(capsys):
    import json

    from vnlkit.cli import main

    assert main(["solve", "paper-1", "--tensions", "2,1", "--friction", "0.1", "--sliding", "-1,1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    ref = vnlkit.solve("paper-1", [2.0, 1.0], friction=0.1, sliding=[-1, 1])
    np.testing.assert_allclose(data["joint_angles_rad"], ref.joint_angles, rtol=0, atol=1e-15)
    np.testing.assert_allclose(data["span_tensions_N"], ref.span_tensions, rtol=1e-15)
    assert data["sliding"] == [-1.0, 1.0] and data["method"] == "friction"
    assert main(["solve", "paper-1", "--tensions", "2,1", "--friction", "0.1,0"]) == 0
    ref = vnlkit.solve("paper-1", [2.0, 1.0], friction=[0.1, 0.0])
    assert f"span tensions (N) joint 1 .. 9: {ref.span_tensions[0, 0]:.4g} " in capsys.readouterr().out
    for bad, msg in ((["--friction", "0.1,0.2,0.3"], "one per tendon"), (["--friction", "-1"], ">= 0"),
                     (["--friction", "0.1", "--sliding", "1,0"], "+1")):
        assert main(["solve", "paper-1", "--tensions", "2,1", *bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: --") and msg in err and "Traceback" not in err


def test_sweep_chunks_use_the_file_friction():
    from vnlkit.sweep import SweepSpec, chunk_table

    m = vnlkit.load("paper-6").replace(tendon_friction=np.full(8, 0.1))
    spec = SweepSpec(n_rows=20, low=0.5, high=2.5, chunk=20, seed=3)
    tab = chunk_table(m, spec, 0).to_pydict()
    T = np.stack([tab[f"tension_{j}_N"] for j in range(8)], -1)
    ref = vnlkit.solve(m, T)
    assert ref.method == "friction"
    np.testing.assert_array_equal(np.stack([tab[f"joint_angle_{k}_rad"] for k in range(1, 10)], -1), ref.joint_angles)


@pytest.mark.parametrize("faces", [False, True])
def test_branch_jacobian_is_the_derivative_of_the_balance(faces):
    """The analytic Jacobian of G on a branch (turn rates, capstan factors, loads) against central differences."""
    rng = np.random.default_rng(40)
    m = general(rng, 5, 4) if faces else random_manipulator(rng, 6, 4)
    T = rng.uniform(0.5, 3.0, (1, m.n_tendons))
    ms = rng.uniform(-0.3, 0.3, (1, m.n_tendons))
    loads = vnlkit.Loads(gravity=(0.0, -9.81, 0.0), tip_force=(0.01, 0.0, 0.0))
    phi = rng.uniform(0.05, 0.4, (1, m.n_joints)) * rng.choice([-1, 1], m.n_joints)
    for L in (None, loads):
        _, J, _ = _friction._branch_residual(m, T, ms, phi, L)
        h = 1e-7
        fd = np.stack([(_friction._branch_residual(m, T, ms, phi + h * e, L)[0]
                        - _friction._branch_residual(m, T, ms, phi - h * e, L)[0])[0] / (2 * h)
                       for e in np.eye(m.n_joints)], axis=-1)
        np.testing.assert_allclose(J[0], fd, rtol=1e-6, atol=1e-9 * np.abs(J).max())


def test_path_system_jacobian_is_the_derivative_away_from_kinks():
    """The semismooth Newton system of a path step: its Jacobian against central differences where no capstan
    is at a switch."""
    m = vnlkit.load("paper-2")
    step = _friction._PathStep(m, np.array([0.1, 0.2, 0.15, 0.05]), None, 1e-6)
    phi, z, ell_p, D_p = path_step_point(m)
    assert_path_system_jacobian(step, z, np.array([2.0, 1.0, 1.5, 1.0]), ell_p, D_p)


def path_step_point(m, seed=3):
    """A path step's unknowns away from every capstan switch: ``phi``, ``z = (phi, log ratios)`` and the
    previous step's log ratios and distal lengths."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-0.3, 0.3, m.n_joints)
    ell_p = rng.uniform(-0.01, 0.01, (m.n_tendons, m.n_joints)) * m.crossing
    g, _, _ = vnlkit.span_terms(m, phi + 1e-4)
    D_p = _friction._distal(m, g)
    z = np.concatenate([phi, (ell_p + rng.uniform(-1e-3, 1e-3, ell_p.shape) * m.crossing).ravel()])
    return phi, z, ell_p, D_p


def assert_path_system_jacobian(step, z, inputs, ell_p, D_p):
    """The path step's Jacobian against central differences (h = 1e-8) of its residual."""
    R, J = step.system(z, inputs, ell_p, D_p, 1.0)
    h = 1e-8
    fd = np.stack([(step.system(z + h * e, inputs, ell_p, D_p, 1.0)[0]
                    - step.system(z - h * e, inputs, ell_p, D_p, 1.0)[0]) / (2 * h) for e in np.eye(z.size)], axis=-1)
    np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-7)


def test_cli_show_lists_the_friction(capsys, tmp_path):
    import json

    from vnlkit.cli import main

    p = tmp_path / "f.toml"
    p.write_text("[[segments]]\njoints = 3\n[[segments.tendon_sets]]\ncount = 2\nfirst_angle_deg = 90\nfriction = 0.1\n")
    assert main(["show", str(p), "--json"]) == 0
    assert [t["friction"] for t in json.loads(capsys.readouterr().out)["tendons"]] == [0.1, 0.1]
    assert main(["show", str(p)]) == 0
    assert "friction" in capsys.readouterr().out


# ------------------------------------------------------------------------- compiled vs numpy reference
def test_compiled_branch_equals_the_numpy_reference():
    """The compiled branch (joints base to tip, a 1-D root each) against the numpy Newton on all joints."""
    from vnlkit import _kernels_friction

    for m, T, mu, s in cases(40, 3):
        assert _kernels_friction.supported(m)
        for sl in (s, None):
            a = vnlkit.solve(m, T, friction=mu, sliding=sl)
            b = vnlkit.solve(m, T, friction=mu, sliding=sl, kernel="numpy")
            np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-12)
            np.testing.assert_allclose(a.span_tensions, b.span_tensions, rtol=1e-12, atol=0)
            np.testing.assert_allclose(a.tip_pose, b.tip_pose, rtol=0, atol=1e-12)
            np.testing.assert_array_equal(a.sliding, b.sliding)
            np.testing.assert_allclose(a._extra["stiffness"], b._extra["stiffness"], rtol=1e-9,
                                       atol=1e-12 * T.sum())
            assert a.stable == b.stable
    # many rows of paper-6 (a root at round-off must not be taken for the bracket's end)
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(3).uniform(0.2, 3.0, (40, 8))
    np.testing.assert_allclose(vnlkit.solve(m, T, friction=0.1).joint_angles,
                               vnlkit.solve(m, T, friction=0.1, kernel="numpy").joint_angles, rtol=0, atol=1e-12)
    # a batch: bad rows flagged as check_tensions flags them, good rows as single calls
    T = np.random.default_rng(1).uniform(0.2, 3.0, (5, 8))
    T[1, 2], T[3, 0] = np.nan, -1.0
    a = vnlkit.solve(m, T, friction=0.2)
    b = vnlkit.solve(m, T, friction=0.2, kernel="numpy")
    assert a.status.tolist() == b.status.tolist() == [0, 1, 0, 2, 0]
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-12)
    assert np.isnan(a.span_tensions[[1, 3]]).all() and np.isnan(a.tip_pose[[1, 3]]).all()
    with pytest.raises(vnlkit.TensionError, match=r"tensions\[0\]"):
        vnlkit.solve(m, T[3], friction=0.2)


def test_compiled_path_step_equals_the_numpy_reference():
    m = vnlkit.load("paper-6")
    rng = np.random.default_rng(8)
    T1 = rng.uniform(0.5, 3.0, m.n_tendons)
    # (loading and a partial unload: at a full reversal the reference may split a step, a different
    # discretisation of the same history)
    T = np.concatenate([ramp(np.ones(8), T1, 7), ramp(T1, 0.8 * T1 + 0.2, 3)[1:]])
    mu = rng.uniform(0.05, 0.2, m.n_tendons)
    a = vnlkit.solve_path(m, T, friction=mu)
    b = vnlkit.solve_path(m, T, friction=mu, kernel="numpy")
    assert (a.slip != 0).any() and (a.slip[-1] == 0).any()
    # (the same complementarity problem to the same tolerance: a stuck ratio is good to ~tol x eta / offset
    # ~ 1e-9, the shape likewise)
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.span_tensions, b.span_tensions, rtol=1e-7, atol=0)
    np.testing.assert_allclose(a.dissipation, b.dissipation, rtol=1e-5, atol=1e-15)


# ---------------------------------------------------------------------- displacements with friction
def world_path_changes(m, phi):
    """Each tendon's path change from straight, from the world hole positions (kinematics only)."""
    def spans(p):
        h = vnlkit.hole_positions(m, p)
        return np.where(m.crossing, np.linalg.norm(h[..., 1, :] - h[..., 0, :], axis=-1), 0.0).sum(-1)
    return spans(phi) - spans(np.zeros(m.n_joints))


def elastic(m, rng):
    k = rng.uniform(2e3, 2e4, m.n_tendons)
    T0 = rng.uniform(0.5, 2.0, m.n_tendons)
    return m.replace(tendon_stiffnesses=k, tendon_pretensions=T0), k, T0


@pytest.mark.parametrize("faces", [False, True])
def test_displacements_with_friction_against_an_independent_solution(faces):
    """The balance of section 8 with the actuator tensions of section 7, written from the world geometry:
    ``T_j = max(0, T0_j + k_j (delta_j + dl_j))`` with ``dl`` from the hole positions, the capstan losses from
    the world turns, the joints' moments about their contact lines; a scipy root from the frictionless answer."""
    rng = np.random.default_rng(50 + faces)
    slack_seen = 0
    for m0, _, mu, s in cases(60 + faces, 1 if faces else 4, faces):
        if faces:  # (the frictionless displacement solve on general faces is the slow numpy path: a small one)
            m0 = general(np.random.default_rng(7), 2, 3)
            mu, s = np.full(3, 0.15), np.array([1.0, -1.0, 1.0])
        m, k, T0 = elastic(m0, rng)
        delta = rng.uniform(-1.5, 1.0, m.n_tendons) * T0 / k  # some paid out past their pretension: slack
        base = vnlkit.solve_displacements(m, delta[None])  # (a batch row: the frictionless solve may give up)
        if not base.valid[0]:
            continue
        base = vnlkit.solve_displacements(m, delta)
        res = vnlkit.solve_displacements(m, delta, friction=mu, sliding=s)
        assert res.valid and res.converged

        def balance(p):
            T = np.maximum(0.0, T0 + k * (delta + world_path_changes(m, p)))
            return world_moments(m, T, mu, s, p) / max(T.sum(), 1.0) / 1e-3

        ref = optimize.root(balance, base.joint_angles, method="hybr", tol=1e-15)
        np.testing.assert_allclose(res.joint_angles, ref.x, rtol=0, atol=1e-9)
        T = np.maximum(0.0, T0 + k * (delta + world_path_changes(m, ref.x)))
        np.testing.assert_allclose(res.tensions, T, rtol=0, atol=1e-9 * T.max())
        # (a tendon whose stretch is at round-off of zero, taut by 1e-14 N or slack by 1e-12, is either)
        clear = np.abs(T0 + k * (delta + world_path_changes(m, ref.x))) > 1e-9 * T.max()
        np.testing.assert_array_equal(res.slack[clear], (T <= 0)[clear])
        np.testing.assert_allclose(res.span_tensions, capstan_tensions(m, T, mu, s, ref.x), rtol=1e-9,
                                   atol=1e-9 * T.max())
        slack_seen += int(res.slack.sum())
    assert slack_seen > 0 or faces  # (one mixed-face case: kept small for time)


def test_displacements_friction_zero_and_monotone_directions():
    m = vnlkit.load("paper-6").replace(tendon_stiffnesses=[2e4] * 8, tendon_pretensions=[1.0] * 8)
    d = np.array([1e-4, -1e-4, 0, 0, 2e-4, 0, -1e-4, 0])
    a = vnlkit.solve_displacements(m, d)
    for f in (0.0, np.zeros(8)):
        b = vnlkit.solve_displacements(m, d, friction=f)
        np.testing.assert_array_equal(a.joint_angles, b.joint_angles)
        np.testing.assert_array_equal(a.tensions, b.tensions)
    r = vnlkit.solve_displacements(m, d, friction=0.1)
    np.testing.assert_array_equal(r.sliding, np.where(a.tendon_length_changes <= 0, 1.0, -1.0))
    np.testing.assert_array_equal(r.joint_angles, vnlkit.solve_displacements(m, d, friction=0.1,
                                                                             sliding=r.sliding).joint_angles)
    # a batch equals its rows; the file's friction is the default
    D = np.stack([d, -d, 0.5 * d])
    rb = vnlkit.solve_displacements(m.replace(tendon_friction=np.full(8, 0.1)), D)
    for i in range(3):
        np.testing.assert_allclose(rb.joint_angles[i], vnlkit.solve_displacements(m, D[i], friction=0.1).joint_angles,
                                   rtol=0, atol=1e-13)


# ------------------------------------------------------------------------------- displacement paths
def test_displacement_path_frictionless_is_the_elastic_equilibrium_at_every_step():
    m = vnlkit.load("paper-6").replace(tendon_stiffnesses=[1e4] * 8, tendon_pretensions=[1.0] * 8)
    top = np.array([3e-4, -2e-4, 0, 0, 1e-4, 0, -2e-4, 0])
    D = ramp(np.zeros(8), top, 6)
    path = vnlkit.solve_path(m, displacements=D, friction=0.0)
    ref = vnlkit.solve_displacements(m, D)
    assert ref.valid.all() and ref.slack.any()
    np.testing.assert_allclose(path.joint_angles, ref.joint_angles, rtol=0, atol=1e-11)
    np.testing.assert_allclose(path.tensions, ref.tensions, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(path.slack, ref.slack)


def test_displacement_path_loading_is_the_branch_and_a_cycle_dissipates():
    """Pulling tendon 0 of paper-1 in from straight: each tendon slides one way at every hole, so the path is
    the branch of solve_displacements; over the cycle back the actuators' net work less the (returned) elastic
    energy is the friction dissipation, >= 0, ~0 without friction, growing with mu."""
    m = vnlkit.load("paper-1").replace(tendon_stiffnesses=[5e3, 5e3], tendon_pretensions=[1.0, 1.0])
    d = np.zeros((11, 2))
    d[:, 0] = np.linspace(0, 4e-4, 11)
    path = vnlkit.solve_path(m, displacements=d, friction=0.1)
    branch = vnlkit.solve_displacements(m, d, friction=0.1)
    np.testing.assert_allclose(path.joint_angles, branch.joint_angles, rtol=0, atol=1e-9)
    np.testing.assert_allclose(path.tensions, branch.tensions, rtol=1e-9)
    np.testing.assert_allclose(path.span_tensions, branch.span_tensions, rtol=1e-8)
    # every state: the actuator tensions follow the law (world path lengths), the spans the capstan bounds
    for s in (3, 10):
        phi = path.joint_angles[s]
        T = np.maximum(0.0, 1.0 + 5e3 * (d[s] + world_path_changes(m, phi)))
        np.testing.assert_allclose(path.tensions[s], T, rtol=1e-9)
        A = world_turns(m, phi)
        b = A[..., 0].copy()
        b[:, 1:] += A[:, :-1, 1]
        ell = path._extra["path"].log_ratios[s]
        assert np.all(np.abs(ell) <= 0.1 * b * (1 + 1e-9) + 1e-10)
    cyc = np.concatenate([d, d[-2::-1]])
    W = []
    for mu in (0.0, 0.02, 0.05):
        p = vnlkit.solve_path(m, displacements=cyc, friction=mu)
        E = p.elastic_energy
        np.testing.assert_allclose(E, p._extra["path"].elastic_energy, rtol=1e-12)
        net = p.actuator_work[-1] - (E[-1] - E[0])
        if mu == 0:
            assert abs(net) < 1e-9 * E.max() and p.dissipation[-1] == 0
        else:
            assert net > 0
            np.testing.assert_allclose(net, p.dissipation[-1], rtol=0.02)
        W.append(net)
    assert W[0] < W[1] < W[2]


def test_displacement_path_errors():
    m = vnlkit.load("paper-1")
    with pytest.raises(vnlkit.ActuationError, match="stiffness"):
        vnlkit.solve_path(m, displacements=np.zeros((3, 2)), friction=0.1)
    mk = m.replace(tendon_stiffnesses=[5e3, 5e3], tendon_pretensions=[1.0, 1.0])
    with pytest.raises(vnlkit.ShapeError, match="not both"):
        vnlkit.solve_path(mk, np.ones((3, 2)), displacements=np.zeros((3, 2)))
    with pytest.raises(vnlkit.ActuationError, match=r"displacements\[1, 0\]"):
        vnlkit.solve_path(mk, displacements=[[0, 0], [np.nan, 0]], friction=0.1)
    with pytest.raises(vnlkit.SolveError, match="slack"):  # both paid out past their pretension
        vnlkit.solve_path(mk, displacements=[[0, 0], [-1e-3, -1e-3]], friction=0.1)
