"""Trust: self-collision, contact feasibility, and the flagged-row rule on every solver path.

Independent checks: the clearance against bounds that classify a pair for sure (capsules of the disks' axis
segments, from a separately written segment distance; points of one solid inside the other, from a membership
test written from the faces' depths), against exact distances of hand-placed disks, and against MuJoCo's
distance between the disks' (inscribed) hull meshes; the contact normal against the upper face's geometry;
lift-off under an axial pull against the force balance.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import vnlkit
from vnlkit import Circle, Ellipse, Loads, Profile, Status
from vnlkit import _feasibility as F

GAP = 1e-8  # the certified brackets: GJK 1 nm, EPA 10 nm


# ----------------------------------------------------------------------------- independent geometry
def _axis_segments(m, res):
    """Each disk's axis segment (bottom apex, top apex) from the public disk poses, ``(..., n_disks, 2, 3)``."""
    P = res.disk_poses
    z = P[..., :3, 2] * (m.disk_lengths[:, None] / 2)
    return np.stack([P[..., :3, 3] - z, P[..., :3, 3] + z], axis=-2)


def _seg_lower(a, b, samples=2001):
    """A lower bound of the distance between two segments, written independently of the module's closed form:
    the smallest distance from 2001 points of ``a`` to the segment ``b`` (point-segment projection), less half
    the points' spacing (the distance is 1-Lipschitz along ``a``)."""
    t = np.linspace(0.0, 1.0, samples)[:, None]
    p = a[0] + t * (a[1] - a[0])
    e = b[1] - b[0]
    u = np.clip((p - b[0]) @ e / (e @ e), 0.0, 1.0)[:, None]
    d = np.linalg.norm(p - b[0] - u * e, axis=-1).min()
    return d - 0.5 * np.linalg.norm(a[1] - a[0]) / (samples - 1)


def _inside(m, res, i, pts, row=()):
    """Which world points ``(K, 3)`` lie strictly inside disk i's solid (radius, bottom and top faces)."""
    P = res.disk_poses[row][i]
    loc = (pts - P[:3, 3]) @ P[:3, :3] + [0, 0, m.disk_lengths[i] / 2]  # apex frame of disk i
    x, y, z = loc.T
    n = m.n_joints
    zb = np.zeros_like(z)
    zt = np.full_like(z, m.disk_lengths[i])
    if i >= 1:
        th = m.joint_orientations[i - 1]
        zb = m.faces[i - 1][1].depth(-x * np.sin(th) + y * np.cos(th))
    if i < n:
        th = m.joint_orientations[i]
        zt = zt - m.faces[i][0].depth(-x * np.sin(th) + y * np.cos(th))
    return (np.hypot(x, y) < m.disk_radii[i] * (1 - 1e-9)) & (z > zb + 1e-9) & (z < zt - 1e-9)


def _classify(m, res, row=()):
    """Per pair: +1 surely apart (capsules apart), -1 surely overlapping (an axis point of one inside the other),
    0 undecided; and the capsule lower bound."""
    seg = _axis_segments(m, res)[row]
    c = m.disk_radii
    out, lows = [], []
    for i, j in F.disk_pairs(m):
        low = _seg_lower(seg[i], seg[j]) - c[i] - c[j]
        lows.append(low)
        t = np.linspace(0.02, 0.98, 49)[:, None]
        pj = seg[j, 0] + t * (seg[j, 1] - seg[j, 0])
        pi = seg[i, 0] + t * (seg[i, 1] - seg[i, 0])
        if low > 1e-9:
            out.append(1)
        elif _inside(m, res, i, pj, row).any() or _inside(m, res, j, pi, row).any():
            out.append(-1)
        else:
            out.append(0)
    return np.array(out), np.array(lows)


def _mixed():
    m = vnlkit.load("paper-6")
    y = np.linspace(0.0, 0.0052, 9)
    prof = Profile(tuple(zip(y, 0.006 * (1 - np.sqrt(1 - (y / 0.007) ** 2)))))
    faces = ([(Circle(0.006), Circle(0.009))] * 3 + [(Ellipse(0.0065, 0.005), Circle(0.007))] * 3
             + [(prof, Ellipse(0.0066, 0.008))] * 3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=faces, disk_lengths=np.full(10, 0.014))


# ----------------------------------------------------------------------------------------- collision
def test_straight_clearance_is_the_middle_disk_length():
    """Straight, disks i and i+2 are apart by disk i+1's length along the axis (apex to apex): 12 mm on paper-1."""
    res = vnlkit.solve("paper-1", [1.0, 1.0])
    assert float(res.clearance) == pytest.approx(0.012, abs=GAP)
    assert not bool(res.collides) and bool(res.feasible)


def test_the_308_degree_loop_of_paper_1_does_not_collide_and_355_does():
    """(2.5, 1) N bends paper-1 by 308 deg: the tip comes 2.73 mm from the base, no collision; at (3, 1) N
    (356 deg) disk 9 runs into the base: both axes pass through each other, so the overlap is the capsules'
    full 10 mm (two 5 mm radii)."""
    m = vnlkit.load("paper-1")
    loop = vnlkit.solve(m, [2.5, 1.0])
    assert np.degrees(-loop.joint_angles.sum()) == pytest.approx(307.94, abs=0.01)
    assert not bool(loop.collides) and float(loop.clearance) == pytest.approx(2.7288e-3, abs=1e-7)
    assert F.colliding_disks(loop) == ()
    hit = vnlkit.solve(m, [3.0, 1.0])
    assert bool(hit.collides) and not bool(hit.feasible)
    assert F.colliding_disks(hit) == (0, 9)
    assert float(hit.clearance) == pytest.approx(-0.010, abs=GAP)


@pytest.mark.parametrize("name", ["paper-1", "paper-6", "mixed"])
def test_clearance_agrees_with_bounds_that_classify_for_sure(name):
    """Random tensions (strong on one side to make loops): every pair the capsules separate is apart with a
    clearance at least the capsule bound; every pair with an axis point inside the other disk collides; the
    row's clearance is the smallest pair's, and never above any axis-segment distance."""
    m = _mixed() if name == "mixed" else vnlkit.load(name)
    rng = np.random.default_rng(7)
    rows = 3 if name == "mixed" else 6  # (profile faces cost more per support point)
    T = rng.uniform(0.2, 1.0, (rows, m.n_tendons))
    T[:, 0] *= np.linspace(1, 12, rows)
    res = vnlkit.solve(m, T)
    pc, gap = F.pair_clearances(m, res.joint_angles, prune=False, return_gap=True)
    assert np.nanmax(gap) <= GAP
    seen = {1: 0, -1: 0}
    for b in range(T.shape[0]):
        cls, low = _classify(m, res, (b,))
        assert (pc[b][cls == 1] >= low[cls == 1] - GAP).all() and (pc[b][cls == 1] > 0).all()
        assert (pc[b][cls == -1] <= 0).all()
        assert (pc[b] >= low - GAP).all()  # the capsules hold the solids: no deeper overlap than theirs
        seen[1] += int((cls == 1).sum())
        seen[-1] += int((cls == -1).sum())
        # (the result's clearance is the compiled GJK's where it serves: the same value within TOL)
        assert float(res.clearance[b]) == pytest.approx(float(pc[b].min()), abs=F.TOL)
        assert bool(res.collides[b]) == bool((pc[b] <= 0).any())
        mask = np.zeros(m.n_disks, bool)
        for (i, j), v in zip(F.disk_pairs(m), pc[b]):
            mask[[i, j]] |= v <= 0
        assert F.colliding_disks(res, (b,)) == tuple(np.flatnonzero(mask))
    assert seen[1] > 0 and (name != "paper-1" or seen[-1] > 0)  # both kinds of pair are exercised


def _two(m, i, Ra, pa, j, Rb, pb):
    """The module's clearance of disks i, j of ``m`` placed by hand (apex frames ``R, p``)."""
    D = F._Disks(m)
    a = lambda x: np.asarray(x, float)[None]  # noqa: E731
    ia, ib = np.array([i]), np.array([j])
    RA, oA, RB, oB = a(Ra), a(pa), a(Rb), a(pb)
    ub, lb, ov, tet = F._gjk(D, ia, ib, RA, oA, RB, oB, oA - oB + [[1e-7, 0, 0]])
    if ov[0]:
        depth, gap = F._penetration(D, ia, ib, RA, oA, RB, oB, tet)
        return float(depth[0]), float(gap[0])
    return float(ub[0]), float(ub[0] - lb[0])


@pytest.mark.parametrize("s", [0.0125, 0.0101, 0.0099, 0.008])
def test_hand_placed_side_by_side_disks(s):
    """Two base disks of paper-1 (c = 5 mm) side by side, axes s apart: their straight walls are s - 2c apart;
    overlapping, the shallowest way out is sideways, 2c - s (less than the 12 mm length)."""
    m = vnlkit.load("paper-1")
    val, gap = _two(m, 0, np.eye(3), [0, 0, 0], 0, np.eye(3), [s, 0, 0])
    assert val == pytest.approx(s - 0.010, abs=GAP) and gap <= GAP


@pytest.mark.parametrize("g", [0.002, 1e-5, -1e-4, -0.001])
def test_hand_placed_stacked_disks(g):
    """A base disk (flat bottom, curved top, apex on the axis at L) with a copy g above it: the copy's flat
    bottom is g above the apex line, so the clearance is g, in both signs."""
    m = vnlkit.load("paper-1")
    L = m.disk_lengths[0]
    val, gap = _two(m, 0, np.eye(3), [0, 0, 0], 0, np.eye(3), [0, 0, L + g])
    assert val == pytest.approx(g, abs=GAP) and gap <= GAP


def test_clearance_against_mujoco_hull_meshes():
    """MuJoCo's distance between the exported disk meshes (48 points per rim: hulls inscribed in the solids)
    is never below vnlkit's and exceeds it by at most the meshes' chord error (c (1 - cos(pi/48)) = 11 um per
    rim)."""
    mujoco = pytest.importorskip("mujoco")
    from vnlkit.sim import to_mjcf

    m = vnlkit.load("paper-1")
    model = mujoco.MjModel.from_xml_string(to_mjcf(m, contacts=True))
    data = mujoco.MjData(model)
    res = vnlkit.solve(m, [[2.5, 1.0], [2.2, 1.0]])
    pc = F.pair_clearances(m, res.joint_angles, prune=False)
    for b in range(2):
        for k in range(m.n_joints):
            data.qpos[model.joint(f"j{k + 1}a").qposadr[0]] = res.joint_angles[b, k] / 2
            data.qpos[model.joint(f"j{k + 1}b").qposadr[0]] = res.joint_angles[b, k] / 2
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.site("tip").xpos, res.tip_pose[b, :3, 3], atol=1e-12)
        for (i, j), mine in zip(F.disk_pairs(m), pc[b]):
            if mine > 0.005:
                continue
            d = mujoco.mj_geomDistance(model, data, model.geom(f"disk{i}_geom").id, model.geom(f"disk{j}_geom").id,
                                       0.05, None)
            assert mine - 1e-7 <= d <= mine + 3e-5, (b, i, j, mine, d)


def test_collision_is_vectorised_and_rows_are_independent():
    m = vnlkit.load("paper-1")
    T = np.array([[2.5, 1.0], [3.0, 1.0], [1.0, 1.0]])
    batch = vnlkit.solve(m, T)
    for b in range(3):
        one = vnlkit.solve(m, T[b])
        assert float(one.clearance) == pytest.approx(float(batch.clearance[b]), abs=1e-12)
    grid = vnlkit.solve(m, T.reshape(3, 1, 2))
    assert grid.clearance.shape == (3, 1) and grid.collides.tolist() == [[False], [True], [False]]


# ------------------------------------------------------------------------------------ contact feasibility
def test_load_free_contacts_are_pure_compression():
    """Without loads every span pulls along the bisector, the common normal of two equal circles: the normal
    force is the sum of the crossing tensions and no friction is needed."""
    m = vnlkit.load("paper-6")
    T = np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    res = vnlkit.solve(m, T)
    np.testing.assert_allclose(res.contact_normal_forces, T @ m.crossing, rtol=1e-13)
    np.testing.assert_allclose(res.required_contact_friction, 0.0, atol=1e-13)
    assert not res.contact_separates.any() and bool(res.feasible)


def test_contact_normal_is_the_upper_faces_normal_too():
    """General faces: the normal (from the lower face) is antiparallel to the upper face's outward normal at its
    own contact point, ``(0, sign(phi) sin beta_U, cos beta_U)`` in disk k's frame, ``beta_U = atan h_U'(y_U)``;
    the split of the force is complete."""
    m = _mixed()
    res = vnlkit.solve(m, [[2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5], [1, 2, 3, 1, 2, 1, 3, 1]],
                       loads=Loads(gravity=(0, 0, -9.81), tip_force=(0.02, -0.01, 0.0)))
    assert res.valid.all()
    n = F.contact_normals(m, res.joint_angles)
    for k, js in enumerate(m.joint_shapes):
        phi = res.joint_angles[:, k]
        yU = js.contact(phi)[1]
        bU = np.arctan(js.upper.eval(yU)[1])
        np.testing.assert_allclose(n[:, k, 1], np.sign(phi) * np.sin(bU), atol=1e-12)
        np.testing.assert_allclose(n[:, k, 2], np.cos(bU), atol=1e-12)
    f = res.contact_forces
    total = res.contact_normal_forces ** 2 + res.contact_tangential_forces ** 2 + f[..., 0] ** 2
    np.testing.assert_allclose(total, np.sum(f * f, axis=-1), rtol=1e-12)
    mu = np.abs(res.contact_tangential_forces) / res.contact_normal_forces
    np.testing.assert_allclose(res.required_contact_friction, mu, rtol=1e-14)
    assert (res.required_contact_friction > 1e-6).any()  # the loads need friction somewhere


@pytest.mark.parametrize("pull", [0.5, 1.5, 2.5, 3.0])
def test_lift_off_under_an_axial_pull(pull):
    """paper-4 straight under 1 N in every tendon, pulled at the tip along its axis: the contact at joint k
    carries the tensions crossing it less the pull (force balance of everything above); where the pull wins it
    separates and the state is infeasible."""
    m = vnlkit.load("paper-4")
    T = np.ones(m.n_tendons)
    res = vnlkit.solve(m, T, loads=Loads(tip_force=(0, 0, pull)))
    np.testing.assert_allclose(res.joint_angles, 0.0, atol=1e-12)
    expected = T @ m.crossing - pull
    np.testing.assert_allclose(res.contact_normal_forces, expected, atol=1e-12)
    assert res.contact_separates.tolist() == (expected < 0).tolist()
    assert bool(res.feasible) == bool((expected > 0).all())
    sep = res.contact_separates
    assert np.isinf(res.required_contact_friction[sep]).all()


# ------------------------------------------------------------------------------------ the flagged-row rule
FLOATS = ("joint_angles", "tensions", "tip_pose", "disk_poses", "contact_forces", "contact_moments",
          "hole_positions", "tendon_lengths", "tendon_length_changes", "min_eigenvalue", "clearance",
          "contact_normal_forces", "contact_tangential_forces", "required_contact_friction")
BOOLS = ("valid", "stable", "in_contact_range", "collides", "contact_separates", "feasible")


def _check_rule(res, raw):
    bad = res.status != Status.OK
    assert bad.any() and (~bad).any()
    for name in FLOATS:
        a = np.asarray(getattr(res, name), float)
        assert np.isnan(a[bad]).all(), name
        if name not in ("clearance", "hole_positions"):  # (holes: NaN where a tendon does not cross)
            assert np.isfinite(a[~bad]).all(), name
    for name in BOOLS:
        assert not np.asarray(getattr(res, name))[bad].any(), name
    np.testing.assert_array_equal(res.input_tensions, raw)


def _one_joint():
    return vnlkit.Manipulator(disk_lengths=[0.01, 0.01, 0.01], disk_radii=[0.0025] * 3, joint_orientations=[0.0, 0.0],
                              curve_radii=[0.006] * 2, tendon_angles=[np.pi / 2, -np.pi / 2],
                              tendon_offsets=[0.002, 0.002], tendon_end_disks=[2, 2])


@pytest.mark.parametrize("path", ["numpy", "kernel", "recursion", "general-decoupled", "general-recursion",
                                  "loaded-numpy", "loaded-kernel", "general-loaded"])
def test_flagged_rows_hold_nan_on_every_path(path):
    """A negative tension (2) on every path; an out-of-range row (4) and an unconverged one (6) on the loaded
    paths; a tension out of range (7; it once overflowed the recursion, 5): every float output NaN, every bool output False."""
    m1 = vnlkit.load("paper-1")
    T = np.array([[2.0, 1.0], [-1.0, 1.0], [1e308, 1e308], [1.0, 1.0]])
    if path == "numpy":
        res = vnlkit.solve(m1, T[[0, 1, 3]], kernel="numpy")
        raw = T[[0, 1, 3]]
    elif path == "kernel":
        res = vnlkit.solve(m1, T[[0, 1, 3]])
        raw = T[[0, 1, 3]]
    elif path == "recursion":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = vnlkit.solve(m1, T, method="recursion")
        assert res.status.tolist() == [0, Status.NEGATIVE_TENSION, Status.TENSION_OUT_OF_RANGE, 0]
        raw = T
    elif path.startswith("general") and path != "general-loaded":
        m = _mixed()
        raw = np.array([[2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5], [1, 1, 1, -1, 1, 1, 1, 1.0]])
        res = vnlkit.solve(m, raw, method="recursion" if path.endswith("recursion") else "auto")
    elif path == "general-loaded":
        m = _mixed()
        raw = np.array([[2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5], [1, 1, 1, -1, 1, 1, 1, 1.0]])
        res = vnlkit.solve(m, raw, loads=Loads(tip_force=(0.0, 0.01, 0.5)))
    else:
        m = _one_joint()
        raw = np.array([[0.1, 0.1], [0.1, 0.1], [-1.0, 1.0], [0.1, 0.12]])
        loads = Loads(tip_moment=(-0.0005, 0.0, 0.0))
        kernel = "numpy" if path == "loaded-numpy" else "auto"
        res = vnlkit.solve(m, raw[[0, 2, 3]], loads=loads, kernel=kernel)
        assert res.status.tolist() == [Status.OUT_OF_CONTACT_RANGE, Status.NEGATIVE_TENSION, 0]
        assert bool(res.converged[0]) and res.residual[0] < 1e-12  # diagnostics keep what the solver reached
        _check_rule(res, raw[[0, 2, 3]])
        far = vnlkit.solve(m, raw[[0, 3]], loads=Loads(tip_moment=(1.0, 0.0, 0.0)), kernel=kernel)
        assert far.status.tolist() == [Status.NOT_CONVERGED] * 2
        assert np.isnan(far.joint_angles).all() and np.isnan(far.contact_normal_forces).all()
        assert not far.feasible.any() and (far.residual > 0.5).all()
        return
    _check_rule(res, raw)


# ---------------------------------------------------------------------------------------------- the CLI
def test_cli_solve_reports_collision_and_lift_off(capsys):
    import json

    from vnlkit.cli import main

    assert main(["solve", "paper-1", "--tensions", "3,1"]) == 0
    out = capsys.readouterr().out
    assert "normal force (N)" in out and "friction needed" in out
    assert "warning: self-collision: disks 0, 9 overlap" in out
    assert main(["solve", "paper-1", "--tensions", "1,1", "--tip-force", "0,0,3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["contact_normal_forces_N"] == pytest.approx([-1.0] * 9, abs=1e-12)
    assert data["contact_separates"] == [True] * 9 and data["feasible"] is False
    assert data["required_contact_friction"] == [None] * 9  # inf: no friction holds a tensile contact
    assert data["clearance_mm"] == pytest.approx(12.0, abs=1e-6) and data["self_collision"] is False
    assert main(["solve", "paper-1", "--tensions", "1,1", "--tip-force", "0,0,3"]) == 0
    assert "warning: contact separation at joint(s) 1, 2, 3" in capsys.readouterr().out
    assert main(["solve", "paper-1", "--tensions", "2.5,1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["feasible"] is True and data["colliding_disks"] == []
    assert data["clearance_mm"] == pytest.approx(2.7288, abs=1e-4)
    assert vnlkit.colliding_disks(vnlkit.solve("paper-1", [3.0, 1.0])) == (0, 9)
