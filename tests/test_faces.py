"""General rolling faces: the geometry of rolling by equal arcs, the statics on top, files and validation.

Independent paths used here: the contact checked on both surfaces and against the arcs; span rates
against finite differences of the span lengths and of tendon lengths built from world hole positions;
the decoupled (virtual-work) solver against the general recursion (force balances) and against the
balance of every disk assembled in the world frame; the loaded solver against a potential built from
kinematics alone.  (A second, independent implementation written from docs/model.md lives in
tests/test_faces_independent.py.)
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import vnlkit
from vnlkit import Circle, Ellipse, JointShape, Loads, Profile
from vnlkit._faces import contact_geometry

from conftest import random_manipulator
from test_loads import fd_gradient, potential


def _ellipse_points(a, b, n, y_end):
    y = np.linspace(0.0, y_end, n)
    return tuple(zip(y, b * (1 - np.sqrt(1 - (y / a) ** 2))))


def random_face(rng, c, dmax):
    kind = rng.integers(0, 3)
    if kind == 0:
        return Circle(rng.uniform(max(1.05 * dmax, 0.6 * c), 3 * c))
    a = rng.uniform(1.05, 2.0) * c
    b = rng.uniform(0.5, 2.0) * a
    if kind == 1:
        return Ellipse(a, b)
    return Profile(_ellipse_points(a, b, int(rng.integers(5, 14)), rng.uniform(1.01, 1.04) * c))


def with_random_faces(m, rng):
    """``m`` with a random (lower, upper) pair of faces at every joint, disks lengthened to fit them."""
    c = m.disk_radii
    dmax = m.tendon_offsets.max()
    faces = [(random_face(rng, max(c[k], c[k + 1]), dmax), random_face(rng, max(c[k], c[k + 1]), dmax))
             for k in range(m.n_joints)]
    L = m.disk_lengths.copy()
    for k, (lo, up) in enumerate(faces):
        L[k] += float(lo.depth(c[k]))
        L[k + 1] += float(up.depth(c[k + 1]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=faces, disk_lengths=L)


@st.composite
def general_manipulators(draw, batch=None):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    m = with_random_faces(random_manipulator(rng, n_joints=int(rng.integers(1, 7))), rng)
    shape = (m.n_tendons,) if batch is None else (batch, m.n_tendons)
    T = rng.uniform(0.0, 5.0, shape)
    T[..., 0] += 0.05
    return m, T


def mixed():
    """paper-6 with an unequal-circle, an ellipse/circle and a profile/ellipse segment."""
    m = vnlkit.load("paper-6")
    faces = ([(Circle(0.006), Circle(0.009))] * 3 + [(Ellipse(0.0065, 0.005), Circle(0.007))] * 3
             + [(Profile(_ellipse_points(0.007, 0.006, 9, 0.0052)), Ellipse(0.0066, 0.008))] * 3)
    return m.replace(faces=faces, disk_lengths=np.full(10, 0.014))


PAIRS = [(Circle(0.006), Circle(0.009)), (Ellipse(0.0065, 0.005), Circle(0.007)),
         (Ellipse(0.007, 0.004), Ellipse(0.0065, 0.009)),
         (Profile(_ellipse_points(0.007, 0.006, 9, 0.0055)), Circle(0.0075))]


# ------------------------------------------------------------------------------------------ rolling
@pytest.mark.parametrize("pair", PAIRS, ids=lambda p: f"{p[0].kind}-{p[1].kind}")
def test_rolling_by_equal_arcs_touches_both_faces(pair):
    js = JointShape(*pair)
    phi = np.radians(np.linspace(-60, 60, 13))
    yL, yU, s, _, _ = js.contact(phi)
    _, hL1, _, sL = js.lower.eval(yL)
    _, hU1, _, sU = js.upper.eval(yU)
    np.testing.assert_allclose(sL, sU, atol=1e-15)  # equal arcs from the two apexes
    np.testing.assert_allclose(np.arctan(hL1) + np.arctan(hU1), np.abs(phi), atol=1e-13)  # normals oppose
    c, dc, p, t = js.plane(phi)
    cp, sp = np.cos(phi), np.sin(phi)
    # the upper face's contact point, carried by the joint transform, lands on the lower face's
    Rp = np.stack([cp * p[:, 0] - sp * p[:, 1], sp * p[:, 0] + cp * p[:, 1]], axis=-1)
    np.testing.assert_allclose(t + Rp, c, atol=1e-16)
    # no interpenetration: points of the upper face, carried over, lie above the lower face
    y = np.linspace(-0.8, 0.8, 81) * min(js.lower.half_width, js.upper.half_width)
    for k in range(phi.size):
        q = np.stack([y, js.upper.depth(y)], axis=-1)
        w = t[k] + np.stack([cp[k] * q[:, 0] - sp[k] * q[:, 1], sp[k] * q[:, 0] + cp[k] * q[:, 1]], axis=-1)
        inside = np.abs(w[:, 0]) < 0.8 * js.lower.half_width
        assert np.all(w[inside, 1] >= -js.lower.depth(w[inside, 0]) - 1e-12)
    # and the contact rate against finite differences
    h = 1e-7
    np.testing.assert_allclose((js.plane(phi + h)[0] - js.plane(phi - h)[0]) / (2 * h), dc, atol=1e-9)


def test_unequal_circles_roll_in_the_ratio_of_their_radii():
    RL, RU = 0.006, 0.009
    js = JointShape(Circle(RL), Circle(RU))
    phi = np.radians(40.0)
    yL, yU, s, _, _ = js.contact(phi)
    assert s == pytest.approx(phi * RL * RU / (RL + RU), rel=1e-15)
    c, _, p, t = js.plane(phi)
    # the centres stay RL + RU apart, and the line of centres turns by phi RU / (RL + RU)
    cL = np.array([0.0, -RL])
    cU = t + np.array([-np.sin(phi) * RU, np.cos(phi) * RU])
    assert np.linalg.norm(cU - cL) == pytest.approx(RL + RU, rel=1e-14)
    a = phi * RU / (RL + RU)
    np.testing.assert_allclose((cU - cL) / (RL + RU), [-np.sin(a), np.cos(a)], atol=1e-14)


@pytest.mark.parametrize("pair", PAIRS, ids=lambda p: f"{p[0].kind}-{p[1].kind}")
def test_span_rates_against_finite_differences(pair):
    js = JointShape(*pair)
    y = np.array([0.0035, -0.002, 0.0005, -0.0042])
    phi = np.radians(np.linspace(-50, 50, 11))
    g, g1, g2 = js.spans(y, phi)
    h = 1e-6
    gp, g1p, _ = js.spans(y, phi + h)
    gm, g1m, _ = js.spans(y, phi - h)
    np.testing.assert_allclose((gp - gm) / (2 * h), g1, atol=2e-11)   # achieved ~1e-12 m/rad
    np.testing.assert_allclose((g1p - g1m) / (2 * h), g2, atol=2e-10)  # achieved ~6e-11 m/rad^2
    np.testing.assert_allclose(g[np.argmin(np.abs(phi))], pair[0].depth(y) + pair[1].depth(y), atol=1e-16)


def test_equal_circles_reduce_to_the_closed_forms():
    js = JointShape(Ellipse(0.006, 0.006), Ellipse(0.006, 0.006))  # a circle, through the general code
    r = 0.006
    y = np.array([0.0035, -0.001])
    phi = np.radians(np.linspace(-70, 70, 15))
    g, g1, g2 = js.spans(y, phi)
    arg = np.arcsin(y / r) + phi[:, None] / 2
    np.testing.assert_allclose(g, 2 * r * (1 - np.cos(arg)), atol=1e-15)
    np.testing.assert_allclose(g1, r * np.sin(arg), atol=1e-15)
    np.testing.assert_allclose(g2, r / 2 * np.cos(arg), atol=1e-13)


def test_profile_is_convex_c2_and_through_its_points():
    pts = _ellipse_points(0.007, 0.005, 8, 0.0062)
    f = Profile(pts)
    P = np.array(pts)
    np.testing.assert_allclose(f.depth(P[:, 0]), P[:, 1], atol=1e-16)
    y = np.linspace(0, P[-1, 0], 2001)
    h, h1, h2, s = f.eval(y)
    assert np.all(h2 >= 0) and np.all(np.diff(h1) >= 0) and h1[0] == pytest.approx(0.0, abs=1e-15)
    # C2 at the knots: one-sided limits of h'' agree
    e = 1e-12
    for yk in P[1:-1, 0]:
        assert f.eval(np.array([yk - e]))[2][0] == pytest.approx(f.eval(np.array([yk + e]))[2][0], rel=1e-6)
    # the arc length against a fine polyline
    np.testing.assert_allclose(s[-1], np.hypot(np.diff(y), np.diff(h)).sum(), rtol=1e-8)
    # sampled from an ellipse, it stays close to it
    a, b = 0.007, 0.005
    assert np.abs(h - b * (1 - np.sqrt(1 - (y / a) ** 2))).max() < 3e-5  # 8 points: 1.4e-5 m near the steep end


# ------------------------------------------------------------------------------------------ statics
def _same_or_tied(m, T, a, b):
    """Rows where the two solutions agree to 1e-11 rad; where they do not, check that both are stable balances
    of the same joint potential with values tied (relative 1e-6; seen: 5e-8, in nearly neutral joints)."""
    same = np.abs(a.joint_angles - b.joint_angles).max(axis=-1) <= 1e-11  # achieved ~1e-14 rad
    for i in np.flatnonzero(a.valid & ~same):
        for k in range(m.n_joints):
            sel = m.crossing[:, k]
            y = m.lateral_offsets[sel, k]
            V = []
            for x in (a.joint_angles[i, k], b.joint_angles[i, k]):
                g, g1, g2 = m.joint_shapes[k].spans(y, np.array([x]))
                assert abs(g1[0] @ T[i, sel]) <= 1e-12 * T[i].sum() * m.disk_radii.max() and g2[0] @ T[i, sel] > 0
                V.append(g[0] @ T[i, sel])
            assert V[0] <= V[1] * (1 + 1e-6) + 1e-15 * T[i].sum()  # (or a span closed to round-off)
    return same


@settings(max_examples=10)
@given(general_manipulators(batch=3))
def test_decoupled_solution_equals_the_general_recursion(mt):
    """Virtual work (decoupled roots) against force balances (the general recursion).

    Faces of wavy curvature (sampled profiles) can give a joint two stable balances of almost the same
    potential; both solvers keep the lowest, and where the two candidates tie to round-off they may keep
    different ones -- then each answer is still a stable balance of the same potential.
    """
    m, T = mt
    a = vnlkit.solve(m, T)
    b = vnlkit.solve(m, T, method="recursion")
    assert a.method == "decoupled" and b.method == "recursion"
    np.testing.assert_array_equal(a.status, b.status)
    ok = a.valid
    same = _same_or_tied(m, T, a, b)
    ok &= same
    np.testing.assert_allclose(a.joint_angles[ok], b.joint_angles[ok], atol=1e-11)
    scale = T.sum(axis=-1)[ok, None, None]
    np.testing.assert_allclose(a.contact_forces[ok] / scale, b.contact_forces[ok] / scale, atol=1e-10)
    np.testing.assert_allclose(a.contact_moments[ok] / scale, b.contact_moments[ok] / scale, atol=1e-12)


def test_decoupled_equals_recursion_on_circles_and_ellipses():
    """Circles and ellipses: the two solvers agree (a tie only where a single tendon nearly closes its span)."""
    rng = np.random.default_rng(11)
    agree = []
    for _ in range(12):
        m = random_manipulator(rng, n_joints=int(rng.integers(1, 7)))
        c, d = m.disk_radii, m.tendon_offsets.max()
        faces = []
        for k in range(m.n_joints):
            cc = max(c[k], c[k + 1])
            pick = [Circle(rng.uniform(max(1.05 * d, 0.6 * cc), 3 * cc)),
                    Ellipse(rng.uniform(1.05, 2) * cc, rng.uniform(0.5, 2) * cc)]
            faces.append((pick[rng.integers(0, 2)], pick[rng.integers(0, 2)]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", vnlkit.GeometryWarning)
            m = m.replace(faces=faces)
        T = rng.uniform(0.0, 5.0, (4, m.n_tendons))
        T[:, 0] += 0.05
        a, b = vnlkit.solve(m, T), vnlkit.solve(m, T, method="recursion")
        np.testing.assert_array_equal(a.status, b.status)
        same = _same_or_tied(m, T, a, b)
        agree.append(same)
        np.testing.assert_allclose(a.joint_angles[same], b.joint_angles[same], atol=1e-11)  # achieved ~2e-15 rad
    assert np.concatenate(agree).mean() > 0.75  # measured 0.83: ties only where one tendon nearly closes its span


@settings(max_examples=10)
@given(general_manipulators())
def test_equilibrium_is_stationary_tendon_work_on_general_faces(mt):
    """d/dphi sum_j T_j l_j = 0, the lengths from the kinematics, and the potential is a minimum."""
    m, T = mt
    res = vnlkit.solve(m, T)
    if not res.valid:
        return
    phi = res.joint_angles
    K = np.diagonal(vnlkit.joint_stiffness(m, T))
    g, _, _ = vnlkit.span_terms(m, phi)
    # a span pulled (nearly) shut by one tendon is a kink of |v|: its curvature is not resolved by differences
    open_ = np.where(m.crossing, g, np.inf).min(axis=0) > 1e-5
    assert np.all(K[open_] > 0)  # a minimum: stable
    for k in range(m.n_joints):
        e = np.zeros(m.n_joints)
        e[k] = 1.0
        V = lambda x, e=e: T @ vnlkit.tendon_lengths(m, phi + x * e)  # noqa: E731
        h = 1e-6
        assert abs(V(h) - V(-h)) / (2 * h) < 1e-8 * T.sum() * m.disk_radii.max()
        h = 1e-4  # the curvature of V against the analytic stiffness (round-off ~1e-8 N m/rad at this step)
        if open_[k]:
            assert abs((V(h) + V(-h) - 2 * V(0.0)) / h**2 - K[k]) <= 1e-3 * K[k] + 50 * 2.2e-16 * abs(V(0.0)) / h**2


def _disk_balance_general(m, T, res):
    """Net force and moment on every moving disk in world: spans between world hole exits, contact loads at
    the contact points (vnlkit's contact geometry, itself checked on both surfaces above)."""
    P = vnlkit.hole_positions(m, res.joint_angles)
    D = res.disk_poses
    L = m.disk_lengths
    n = m.n_joints
    c_loc, _ = contact_geometry(m, res.joint_angles)
    F = np.zeros((n + 1, 3))
    M = np.zeros((n + 1, 3))

    def add(body, f, p):
        F[body] += f
        M[body] += np.cross(p, f)

    for j in range(m.n_tendons):
        for k in range(1, m.tendon_end_disks[j] + 1):
            lo, up = P[j, k - 1]
            u = (up - lo) / np.linalg.norm(up - lo)
            add(k - 1, T[j] * u, lo)
            add(k, -T[j] * u, up)
    for k in range(1, n + 1):
        low = D[k - 1]
        apex = low[:3, 3] + low[:3, 2] * L[k - 1] / 2
        centre = apex + low[:3, :3] @ c_loc[k - 1]
        th = m.joint_orientations[k - 1]
        Rz = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1.0]])
        R = D[k][:3, :3] @ Rz
        f = R @ res.contact_forces[k - 1]
        mo = R @ res.contact_moments[k - 1]
        add(k, f, centre)
        M[k] += mo
        add(k - 1, -f, centre)
        M[k - 1] -= mo
    return F[1:], M[1:]


@pytest.mark.parametrize("method", ["auto", "recursion"])
def test_force_and_moment_balance_of_every_disk_in_world(method):
    m = mixed()
    for T in ([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5], [1, 3, 0.5, 1, 2, 0.2, 1, 1]):
        T = np.array(T, float)
        res = vnlkit.solve(m, T, method=method)
        assert bool(res.valid)
        F, M = _disk_balance_general(m, T, res)
        assert np.abs(F).max() <= 1e-9 * T.sum()  # achieved ~1e-15 N
        assert np.abs(M).max() <= 1e-9 * T.sum() * m.straight_length


def test_curve_radius_and_two_equal_circle_faces_are_identical(tmp_path):
    text = vnlkit.dumps_toml(vnlkit.load("paper-6"))
    faced = text.replace("curve_radius_mm = 6.0", "lower_face = { radius_mm = 6.0 }\nupper_face = { radius_mm = 6.0 }")
    assert faced != text
    a, b = vnlkit.load("paper-6"), vnlkit.loads_toml(faced)
    assert a == b and b.equal_circles
    T = np.array(vnlkit.paper_cases("paper-6")[-1].tensions)
    ra, rb = vnlkit.solve(a, T), vnlkit.solve(b, T)
    np.testing.assert_array_equal(ra.joint_angles, rb.joint_angles)
    np.testing.assert_array_equal(ra.tip_pose, rb.tip_pose)
    loads = Loads(gravity=(0, 0, -9.81), tip_force=(0.02, 0.0, 0.0))
    np.testing.assert_array_equal(vnlkit.solve(a, T, loads=loads).joint_angles,
                                  vnlkit.solve(b, T, loads=loads).joint_angles)


def test_nearly_equal_circles_take_the_general_path_and_agree():
    m = vnlkit.load("paper-6")
    g = m.replace(faces=[(Circle(0.006), Circle(0.006 * (1 + 1e-12)))] * 9)
    assert not g.equal_circles
    T = np.random.default_rng(3).uniform(0.2, 3, (6, 8))
    a, b = vnlkit.solve(m, T), vnlkit.solve(g, T)
    np.testing.assert_allclose(b.joint_angles, a.joint_angles, atol=1e-11)
    np.testing.assert_allclose(b.tip_pose, a.tip_pose, atol=1e-13)
    np.testing.assert_allclose(b.contact_forces, a.contact_forces, atol=1e-11)
    np.testing.assert_allclose(vnlkit.tip_jacobian(g, a.joint_angles), vnlkit.tip_jacobian(m, a.joint_angles),
                               atol=1e-12)


def test_batch_equals_loop_and_bad_rows_are_flagged():
    m = mixed()
    T = np.random.default_rng(4).uniform(0.2, 3, (5, 8))
    T[2, 0] = -1.0
    T[4, 3] = np.nan
    res = vnlkit.solve(m, T)
    assert res.status.tolist() == [0, 0, 2, 0, 1]
    assert np.isnan(res.joint_angles[[2, 4]]).all()
    for i in (0, 1, 3):
        one = vnlkit.solve(m, T[i])
        np.testing.assert_allclose(one.joint_angles, res.joint_angles[i], atol=1e-15)
        np.testing.assert_allclose(one.tip_pose, res.tip_pose[i], atol=1e-16)


def test_tip_jacobian_against_finite_differences_on_general_faces():
    m = mixed()
    phi = np.random.default_rng(5).uniform(-0.6, 0.6, 9)
    J = vnlkit.tip_jacobian(m, phi)
    h = 1e-6
    for k in range(9):
        e = np.zeros(9)
        e[k] = h
        Tp, Tm = vnlkit.tip_pose(m, phi + e), vnlkit.tip_pose(m, phi - e)
        np.testing.assert_allclose((Tp[:3, 3] - Tm[:3, 3]) / (2 * h), J[:3, k], atol=1e-9)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ vnlkit.tip_pose(m, phi)[:3, :3].T
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], J[3:, k], atol=1e-8)


def test_loaded_equilibrium_on_general_faces_is_stationary_and_stiffness_is_the_hessian():
    m = mixed()
    T = np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    loads = Loads(gravity=(0, -9.81, 0), tip_force=(0.03, -0.02, 0.01))
    res = vnlkit.solve(m, T, loads=loads)
    assert bool(res.converged) and float(res.residual) < 1e-10 and bool(res.stable)
    grad = fd_gradient(lambda p: potential(m, T, p, loads), res.joint_angles)
    assert np.abs(grad).max() < 1e-8
    K = vnlkit.joint_stiffness(m, T, loads=loads)
    # nested central differences, step 1e-4: truncation and round-off both ~1e-8 of |K|; one row per segment
    # (joints 1, 5, 9: an unequal-circle, an ellipse and a profile joint) keeps the numpy-path cost down
    rows = (0, 4, 8)
    H = np.array([fd_gradient(lambda p, k=k: fd_gradient(lambda q: potential(m, T, q, loads), p, 1e-4)[k],
                              res.joint_angles, 1e-4) for k in rows])
    Ks = 0.5 * (K + K.T)
    np.testing.assert_allclose(Ks[list(rows)], H, atol=1e-5 * np.abs(K).max())  # (forces only: K is the Hessian)


def test_inverse_round_trip_on_general_faces():
    m = mixed()
    phi = vnlkit.solve(m, [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]).joint_angles  # a shape the layout can hold
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.3)
    assert T.min() >= 0.3 - 1e-12
    np.testing.assert_allclose(vnlkit.solve(m, T).joint_angles, phi, atol=1e-9)


def test_pair_length_change():
    phi = np.radians(np.linspace(-30, 30, 7))
    r, y = 0.006, 0.0035
    dl = vnlkit.pair_length_change(Circle(r), Circle(r), y, phi)
    np.testing.assert_allclose(dl, 4 * r * np.sqrt(1 - (y / r) ** 2) * (1 - np.cos(phi / 2)), atol=1e-16)
    assert vnlkit.pair_length_change(Ellipse(0.007, 0.004), Circle(0.007), y, 0.0) == pytest.approx(0, abs=1e-18)


# ------------------------------------------------------------------------------------------ files, validation
def test_faces_in_files_round_trip_and_are_named_in_errors(tmp_path):
    m = mixed()
    text = vnlkit.dumps_toml(m)
    assert "ellipse_mm = [6.5, 5.0]" in text and "points_mm" in text
    # exact from the file on (a value like 3.25e-3 m has no double v with v * 1e-3 == 3.25e-3: one ulp off once)
    m1 = vnlkit.loads_toml(text)
    assert vnlkit.loads_toml(vnlkit.dumps_toml(m1)) == m1
    np.testing.assert_allclose(np.array(m1.faces[6][0].points), np.array(m.faces[6][0].points), rtol=1e-15)
    compact = """
[base]
[[segments]]
joints = 3
lower_face = { ellipse_mm = [6.5, 5.0] }
upper_face = { radius_mm = 7.0 }
[[segments.tendon_sets]]
count = 3
"""
    c = vnlkit.loads_toml(compact, "c.toml")
    assert c.faces[0] == (Ellipse(6.5 * 1e-3, 5.0 * 1e-3), Circle(7.0 * 1e-3))  # mm read as value * 1e-3
    cases = {
        "lower_face = { ellipse_mm = [4.0, 5.0] }": "rim of disks[0]",
        "lower_face = { points_mm = [[0, 0], [1, 0.08], [2, 0.1], [6, 3.2]] }": "not convex",
        "lower_face = { points_mm = [[0, 0], [1, 0.08], [0.5, 0.1], [6, 3.2]] }": "points[2]: y must increase",
        "lower_face = { radius_mm = 7.0, ellipse_mm = [1, 2] }": "exactly one",
        "lower_face = { ellipse_mm = [6, 'x'] }": "b must be a finite number",
        "lower_face = { spline_mm = 3 }": "unknown key",
        "lower_face = { radius_mm = 3.0 }": "off the curved face",
    }
    for bad, words in cases.items():
        with pytest.raises(vnlkit.FileFormatError, match="c.toml") as e:
            vnlkit.loads_toml(compact.replace("lower_face = { ellipse_mm = [6.5, 5.0] }", bad), "c.toml")
        assert words in str(e.value) and "segments" in str(e.value)
    with pytest.raises(vnlkit.FileFormatError, match="both `lower_face` and `upper_face`"):
        vnlkit.loads_toml(compact.replace("upper_face = { radius_mm = 7.0 }\n", ""), "c.toml")


def test_cli_show_and_solve_with_faces(tmp_path):
    import json
    import subprocess
    import sys

    p = tmp_path / "m.toml"
    vnlkit.save(mixed(), p)
    out = subprocess.run([sys.executable, "-m", "vnlkit.cli", "show", str(p), "--json"], capture_output=True,
                         text=True, check=True).stdout
    joints = json.loads(out)["joints"]
    assert joints[3]["lower_face"] == {"ellipse_mm": [6.5, 5.0]} and joints[3]["curve_radius_mm"] is None
    out = subprocess.run([sys.executable, "-m", "vnlkit.cli", "solve", str(p), "--tensions", "2.5,2,1.5,1,1,2.5,2,1.5",
                          "--json"], capture_output=True, text=True, check=True).stdout
    got = np.radians(json.loads(out)["joint_angles_deg"])
    np.testing.assert_allclose(got, vnlkit.solve(mixed(), [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]).joint_angles, atol=1e-12)


def test_profile_of_nearly_collinear_points_needs_a_high_tension_and_gets_it():
    """Points whose secant slopes are nearly collinear need a tension spline of p dy ~ 700: evaluated without
    overflow (once an OverflowError of cosh), convex and through its points."""
    pts = np.array([[0, 0], [0.3, 0.030306154], [0.6, 0.125227292], [1.2, 0.6], [2.2, 1.392287847],
                    [3.5, 2.423562049], [5.0, 3.869338775]]) * 1e-3
    f = Profile(pts)
    assert f._p * np.diff(pts[:, 0]).max() > 100  # the case is a high-tension one
    np.testing.assert_allclose(f.depth(pts[:, 0]), pts[:, 1], atol=1e-18)
    y = np.linspace(0, 5e-3, 2001)
    h, h1, h2, s = f.eval(y)
    assert np.all(np.isfinite([h, h1, h2, s])) and h2.min() >= 0 and np.diff(h1).min() >= -1e-15
    assert vnlkit.loads_toml(vnlkit.dumps_toml(mixed()).replace(
        "lower_face = { radius_mm = 6.0 }", "lower_face = { points_mm = " + str((pts * 1e3).tolist()) + " }", 1))
