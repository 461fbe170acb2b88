"""Cross-validation against MuJoCo, and the exported MJCF and URDF models."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import vnlkit
from vnlkit import Loads, sim
from vnlkit.cli import main

from conftest import random_manipulator
from test_faces import mixed

mujoco = pytest.importorskip("mujoco")


def unequal_circles():
    """paper-6 with unequal circles: 6 | 9 mm, 7.5 | 4.5 mm (smaller than the 5 mm disks: a shoulder), 8 | 8 mm."""
    faces = ([(vnlkit.Circle(0.006), vnlkit.Circle(0.009))] * 3 + [(vnlkit.Circle(0.0075), vnlkit.Circle(0.0045))] * 3
             + [(vnlkit.Circle(0.008), vnlkit.Circle(0.008))] * 3)
    return vnlkit.load("paper-6").replace(faces=faces, disk_lengths=np.full(10, 0.014))


def _model(m, loads=None):
    model = mujoco.MjModel.from_xml_string(sim.to_mjcf(m, loads))
    return model, mujoco.MjData(model)


def _set_angles(model, data, phi, m=None):
    """Hinge angles for joint angles ``phi``: R_U / (R_L + R_U) and R_L / (R_L + R_U) of each (halves by default)."""
    for k, p in enumerate(phi, start=1):
        rl, ru = (m.faces[k - 1][0].radius, m.faces[k - 1][1].radius) if m is not None else (1.0, 1.0)
        for s, share in (("a", ru / (rl + ru)), ("b", rl / (rl + ru))):
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"j{k}{s}")
            data.qpos[model.jnt_qposadr[jid]] = p * share
    mujoco.mj_forward(model, data)


def _sensor(model, data, name):
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    assert sid >= 0, name
    adr, dim = model.sensor_adr[sid], model.sensor_dim[sid]
    return data.sensordata[adr:adr + dim].copy()


@pytest.mark.parametrize("seed", range(6))
def test_mjcf_kinematics_and_tendon_lengths_match(seed):
    rng = np.random.default_rng(seed)
    m = random_manipulator(rng)
    phi = rng.uniform(-0.6, 0.6, m.n_joints)
    model, data = _model(m)
    # spatial tendons t0.. first, then one fixed tendon slip{k} per joint
    assert model.ntendon == m.n_tendons + m.n_joints and model.nu == m.n_tendons and model.njnt == 2 * m.n_joints
    _set_angles(model, data, phi)
    np.testing.assert_allclose(data.ten_length[:m.n_tendons], vnlkit.tendon_lengths(m, phi), rtol=0, atol=1e-12)
    np.testing.assert_allclose(data.ten_length[m.n_tendons:], 0.0, atol=0)  # no slip
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    tip = vnlkit.tip_pose(m, phi)
    np.testing.assert_allclose(data.site_xpos[sid], tip[:3, 3], atol=1e-12)
    np.testing.assert_allclose(data.site_xmat[sid].reshape(3, 3), tip[:3, :3], atol=1e-12)
    # disk bodies sit at vnlkit's disk frames shifted down to the bottom apex
    D = vnlkit.disk_poses(m, phi)
    for i in range(m.n_disks):
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"disk{i}")
        np.testing.assert_allclose(data.xipos[bid], D[i][:3, 3], atol=1e-12)
        np.testing.assert_allclose(data.xpos[bid], D[i][:3, 3] - D[i][:3, 2] * m.disk_lengths[i] / 2, atol=1e-12)
        np.testing.assert_allclose(data.xmat[bid].reshape(3, 3), D[i][:3, :3], atol=1e-12)
    np.testing.assert_allclose(model.body_mass[1:], m.masses, rtol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_mjcf_sensors_match_vnlkit(seed):
    """Sensors after mj_forward at a random pose and random controls: tendon lengths, motor forces, tip pose."""
    rng = np.random.default_rng(100 + seed)
    m = random_manipulator(rng)
    phi = rng.uniform(-0.6, 0.6, m.n_joints)
    T = rng.uniform(0.1, 3.0, m.n_tendons)
    model, data = _model(m)
    data.ctrl[:] = T
    _set_angles(model, data, phi)
    lengths = vnlkit.tendon_lengths(m, phi)
    for j in range(m.n_tendons):
        np.testing.assert_allclose(_sensor(model, data, f"t{j}_length"), [lengths[j]], rtol=0, atol=1e-9)
        np.testing.assert_allclose(_sensor(model, data, f"T{j}_tension"), [T[j]], rtol=0, atol=1e-9)
    tip = vnlkit.tip_pose(m, phi)
    np.testing.assert_allclose(_sensor(model, data, "tip_pos"), tip[:3, 3], rtol=0, atol=1e-9)
    q = _sensor(model, data, "tip_quat")  # (w, x, y, z)
    np.testing.assert_allclose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), tip[:3, :3], atol=1e-9)
    assert model.nsensor == 2 * m.n_tendons + 2


def test_unequal_circles_roll_exactly_as_two_hinges_in_the_ratio_of_the_radii():
    """Tip site, disk bodies and tendon lengths of the MJCF against vnlkit's rolling by equal arcs, at random
    angles across the contact range; the equality roll{k} and the zero slip hold on the rolling motion."""
    m = unequal_circles()
    assert not m.equal_circles
    model, data = _model(m)
    rng = np.random.default_rng(4)
    eq = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_EQUALITY, e): model.eq_data[e, :5] for e in range(model.neq)}
    for k, (lo, up) in enumerate(m.faces, start=1):
        np.testing.assert_allclose(eq[f"roll{k}"], [0, lo.radius / up.radius, 0, 0, 0], rtol=1e-15)
    for _ in range(8):
        phi = rng.uniform(-0.95, 0.95, m.n_joints) * m.contact_range
        _set_angles(model, data, phi, m)
        tip = vnlkit.tip_pose(m, phi)
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
        # achieved: 1.4e-16 m, 1.3e-15 (rotation), 1.4e-16 m (tendons)
        np.testing.assert_allclose(data.site_xpos[sid], tip[:3, 3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(data.site_xmat[sid].reshape(3, 3), tip[:3, :3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(data.ten_length[:m.n_tendons], vnlkit.tendon_lengths(m, phi), rtol=0, atol=1e-12)
        np.testing.assert_allclose(data.ten_length[m.n_tendons:], 0.0, atol=1e-15)  # slip{k}: none
        D = vnlkit.disk_poses(m, phi)
        for i in range(m.n_disks):
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"disk{i}")
            np.testing.assert_allclose(data.xipos[bid], D[i][:3, 3], rtol=0, atol=1e-12)
        mujoco.mj_forward(model, data)
        assert np.abs(data.efc_pos[data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]).max() <= 1e-15
    np.testing.assert_allclose(model.body_mass[1:], m.masses, rtol=1e-12)


def test_unequal_circles_static_and_simulated_equilibria_match_vnlkit():
    """MuJoCo's static equilibrium (its own kinematics, tendons, actuators, gravity) against vnlkit.solve, with
    and without loads, and the damped model stepped to rest."""
    m = unequal_circles()
    rng = np.random.default_rng(8)
    for T in (vnlkit.paper_cases("paper-6")[-1].tensions, rng.uniform(0.2, 3.0, 8)):
        dphi, dtip, ours, theirs = sim.validate_against_mujoco(m, T)
        # achieved: 6.4e-14 deg, 1.8e-16 m
        assert np.degrees(dphi) <= 1e-8 and dtip <= 1e-12 and theirs.settled
    loads = Loads(gravity=(0, 0, -9.81), tip_force=(0.01, -0.02, 0.0))
    dphi, dtip, ours, _ = sim.validate_against_mujoco(m, T, loads)  # achieved: 1.8e-9 deg, 6.7e-12 m
    assert np.degrees(dphi) <= 1e-8 and dtip <= 1e-10 and bool(ours.stable)
    dphi, dtip, _, theirs = sim.validate_against_mujoco(m, T, method="simulate", sim_time=10.0)
    # achieved: 2.9e-7 deg, 1.8e-9 m, at 4.1e-8 rad/s
    assert theirs.settled and np.degrees(dphi) <= 1e-6 and dtip <= 1e-8


def test_cli_validate_and_export_unequal_circles(tmp_path, capsys):
    path = tmp_path / "unequal.toml"
    vnlkit.save(unequal_circles(), path)
    assert main(["validate", str(path), "--tensions", "2.5,2,1.5,1,1,2.5,2,1.5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["pass"] and data["max_angle_deviation_deg"] < 1e-8
    assert main(["export-mjcf", str(path), "-o", str(tmp_path / "u.xml"), "--contacts"]) == 0
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "u.xml"))
    assert model.nmesh == 10 and model.neq == 9


def test_non_circular_faces_are_refused_naming_the_joint(tmp_path, capsys):
    m = mixed()  # joints 4-6: ellipse / circle, joints 7-9: profile / ellipse
    with pytest.raises(vnlkit.GeometryError, match=r"^joints\[3\] \(joint 4, disks 3/4\): MJCF export needs "
                                                   r"circular faces .*got ellipse / circle$"):
        sim.to_mjcf(m)
    with pytest.raises(vnlkit.GeometryError, match=r"joints\[3\].*URDF export needs circular faces"):
        sim.to_urdf(m)
    with pytest.raises(vnlkit.GeometryError, match=r"joints\[6\].*got profile / ellipse"):
        sim.to_mjcf(m.replace(faces=[(vnlkit.Circle(0.006), vnlkit.Circle(0.008))] * 6 + list(m.faces[6:])))
    path = tmp_path / "mixed.toml"
    vnlkit.save(m, path)
    capsys.readouterr()
    for cmd in ("export-mjcf", "export-urdf"):
        assert main([cmd, str(path), "-o", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: joints[3] (joint 4") and err.count("\n") == 1 and "ellipse / circle" in err
    assert main(["validate", str(path), "--tensions", "1,1,1,1,1,1,1,1"]) == 2
    assert "MJCF export needs circular faces" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_keyframe_straight():
    m = vnlkit.load("paper-6")
    model, data = _model(m)
    kid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "straight")
    assert kid >= 0
    data.qpos[:] = 0.3
    mujoco.mj_resetDataKeyframe(model, data, kid)
    mujoco.mj_forward(model, data)
    assert np.all(data.qpos == 0)
    np.testing.assert_allclose(_sensor(model, data, "tip_pos"), [0, 0, m.straight_length], atol=1e-15)
    np.testing.assert_allclose(data.ten_length[:m.n_tendons], vnlkit.tendon_lengths(m, np.zeros(m.n_joints)),
                               atol=1e-12)


def test_straight_joints_come_to_rest():
    """paper-2 under equal tensions is straight at equilibrium, and two of its four tendons cross every joint
    on the contact line (lateral offset 0), where the two sites of a span coincide. That used to leave the
    hinge pairs chattering at ~1e-2 rad/s; now the model settles."""
    m = vnlkit.load("paper-2")
    assert np.sum(np.abs(m.lateral_offsets) < 1e-12) == 2 * m.n_joints  # the coincident spans are really there
    model, data = _model(m)
    data.ctrl[:] = 1.0
    speed = 0.0
    while data.time < 10.0 - 1e-9:
        mujoco.mj_step(model, data)
        if data.time > 9.0:
            speed = max(speed, float(np.abs(data.qvel).max()))
    assert speed <= sim.SETTLE_SPEED  # achieved 6e-9 rad/s
    assert np.abs(data.qpos).max() <= 1e-10  # rad; achieved 2e-13


@pytest.mark.parametrize("case", vnlkit.paper_cases(), ids=lambda c: f"{c.manipulator}-{c.case}")
def test_static_equilibrium_matches_mujoco(case):
    dphi, dtip, ours, theirs = sim.validate_against_mujoco(case.manipulator, case.tensions)
    # achieved over the 17 cases: 1.1e-13 deg, 2.2e-16 m (MuJoCo 4.0.1); `validate` keeps the targets 0.001 deg / mm
    assert np.degrees(dphi) <= 1e-11 and dtip <= 1e-12
    assert theirs.residual < 1e-12 and theirs.settled


@pytest.mark.parametrize("name", ["paper-1", "paper-3", "paper-4", "paper-6"])
def test_loaded_equilibrium_matches_mujoco(name):
    T = vnlkit.paper_cases(name)[-1].tensions
    for loads in (Loads(gravity=(0, 0, -9.81), tip_force=(0.02, -0.01, 0.0)),
                  Loads(gravity=(0, -9.81, 0), tip_force=(0.0, 0.0, -0.05), tip_moment=(0.001, 0.0, 0.0)),
                  Loads(gravity=(9.81, 0, 0), point_forces=[vnlkit.PointForce(disk=2, force=(0, 0.05, 0),
                                                                               point=(0.003, 0, 0))])):
        dphi, dtip, ours, theirs = sim.validate_against_mujoco(name, T, loads)
        # achieved over these 12 cases: 3.0e-9 deg, 1.1e-11 m (MuJoCo 4.0.1 and 4.1.0); it was checked to 0.01 deg
        assert np.degrees(dphi) <= 1e-7 and dtip <= 1e-9 and bool(ours.stable), (loads, np.degrees(dphi), dtip)


@pytest.mark.parametrize("case", vnlkit.paper_cases(), ids=lambda c: f"{c.manipulator}-{c.case}")
def test_simulation_settles_at_the_equilibrium(case):
    """Every Table I case, stepped from the straight pose for 10 s, settles (max |qvel| over the last second
    <= SETTLE_SPEED) at vnlkit's equilibrium. Achieved: <= 2.2e-7 rad/s, <= 3e-9 deg, <= 3.1e-9 mm."""
    m = vnlkit.load(case.manipulator)
    theirs = sim.mujoco_equilibrium(m, case.tensions, method="simulate", sim_time=10.0)
    ours = vnlkit.solve(m, case.tensions)
    assert theirs.settled and theirs.residual <= sim.SETTLE_SPEED
    assert np.degrees(np.abs(theirs.joint_angles - ours.joint_angles).max()) <= 1e-7
    assert np.linalg.norm(theirs.tip_pose[:3, 3] - ours.tip_pose[:3, 3]) <= 1e-10


def test_simulation_that_does_not_settle_is_reported():
    m = vnlkit.load("paper-4")
    T = vnlkit.paper_cases("paper-4")[-1].tensions
    short = sim.mujoco_equilibrium(m, T, method="simulate", sim_time=0.5)
    assert not short.settled and short.residual > 1e-2  # still swinging
    # no damping at all: the coincident spans of the straight joints keep paper-2 chattering
    undamped = sim.mujoco_equilibrium("paper-2", [1, 1, 1, 1], method="simulate", sim_time=3.0,
                                      mjcf_options=dict(damping=0.0, slip_damping=0.0))
    assert not undamped.settled and undamped.residual > 10 * sim.SETTLE_SPEED  # 1.1e-5 rad/s
    with pytest.raises(ValueError, match="sim_time"):
        sim.mujoco_equilibrium(m, T, method="simulate", sim_time=0.0)


def test_stepping_with_gravity_and_a_tip_force():
    m = vnlkit.load("paper-6")
    T = vnlkit.paper_cases("paper-6")[-1].tensions
    loads = Loads(gravity=(0, 0, -9.81), tip_force=(0.01, 0.02, 0.0))
    theirs = sim.mujoco_equilibrium(m, T, loads, method="simulate", sim_time=10.0)
    ours = vnlkit.solve(m, T, loads=loads)
    assert theirs.settled
    assert np.degrees(np.abs(theirs.joint_angles - ours.joint_angles).max()) <= 1e-6  # achieved ~2e-9 deg


def _max_contacts(model, data, T, seconds):
    data.ctrl[:] = T
    most = 0
    while data.time < seconds:
        mujoco.mj_step(model, data)
        most = max(most, data.ncon)
    return most


def test_contacts_between_non_adjacent_disks():
    """paper-1 at 2.5 / 1 N curls into a ~308 deg loop; on the way its distal disks swing through the base
    (5 mm deep without contacts). With contacts=True MuJoCo reports contacts, without it none."""
    m = vnlkit.load("paper-1")
    T = [2.5, 1.0]
    assert np.degrees(vnlkit.solve(m, T).joint_angles.sum()) == pytest.approx(-307.944, abs=1e-3)
    model = mujoco.MjModel.from_xml_string(sim.to_mjcf(m, contacts=True))
    assert model.ngeom == m.n_disks and np.all(model.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
    assert model.nexclude == m.n_joints and not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert _max_contacts(model, mujoco.MjData(model), T, 1.0) > 0
    # the same meshes without contacts: none reported, though the disks pass through each other
    free = mujoco.MjModel.from_xml_string(sim.to_mjcf(m, meshes=True))
    data = mujoco.MjData(free)
    data.ctrl[:] = T
    deepest, fromto = 0.0, np.zeros(6)
    while data.time < 1.0:
        mujoco.mj_step(free, data)
        assert data.ncon == 0
        for i in range(m.n_disks):
            for j in range(i + 2, m.n_disks):
                deepest = min(deepest, mujoco.mj_geomDistance(free, data, i, j, 0.01, fromto))
    assert deepest < -1e-3  # m: non-adjacent disks overlap by more than 1 mm
    # adjacent disks are excluded: at the straight pose (they touch along the contact line) no contact
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    # the mesh is the disk: MuJoCo's hull volume (unit density) against the volume of the curved disk
    from scipy.integrate import quad

    i = 4
    L, c, r = m.disk_lengths[i], m.disk_radii[i], m.curve_radii
    cut = [quad(lambda y, rk=rk: 2 * np.sqrt(c * c - y * y) * (rk - np.sqrt(rk * rk - y * y)), -c, c)[0]
           for rk in (r[i - 1], r[i])]
    volume = np.pi * c * c * L - sum(cut)
    mesh = re.search(rf'<mesh name="disk{i}_mesh" vertex="[^"]+"/>', sim.to_mjcf(m, meshes=True)).group(0)
    one = mujoco.MjModel.from_xml_string(f'<mujoco><asset>{mesh}</asset><worldbody><body><geom type="mesh" '
                                         f'mesh="disk{i}_mesh" density="1"/></body></worldbody></mujoco>')
    assert one.body_mass[1] == pytest.approx(volume, rel=4e-3)  # 48-gon rim: 2.9e-3 of the area


def _urdf_fk(text, q_a):
    """Forward kinematics of the URDF by hand: origins, axes, mimic multipliers."""
    root = ET.fromstring(text)
    joints = {j.get("name"): j for j in root.findall("joint")}
    q = {}
    for name, j in joints.items():
        if j.get("type") != "revolute":
            continue
        mim = j.find("mimic")
        q[name] = None if mim is not None else q_a[name]
    for name, j in joints.items():
        mim = j.find("mimic")
        if mim is not None:
            q[name] = float(mim.get("multiplier")) * q_a[mim.get("joint")] + float(mim.get("offset"))
    child_of = {j.find("parent").get("link"): j for j in joints.values()}
    T = np.eye(4)
    link = "disk0"
    while link in child_of:
        j = child_of[link]
        o = np.eye(4)
        o[:3, 3] = [float(v) for v in j.find("origin").get("xyz").split()]
        T = T @ o
        if j.get("type") == "revolute":
            ax = np.array([float(v) for v in j.find("axis").get("xyz").split()])
            R = np.eye(4)
            R[:3, :3] = Rotation.from_rotvec(ax * q[j.get("name")]).as_matrix()
            T = T @ R
        link = j.find("child").get("link")
    return link, T


@pytest.mark.parametrize("name", ["paper-1", "paper-6"])
def test_urdf_tip_matches(name):
    m = vnlkit.load(name)
    phi = vnlkit.solve(m, vnlkit.paper_cases(name)[-1].tensions).joint_angles
    text = sim.to_urdf(m)
    root = ET.fromstring(text)
    assert len(root.findall("joint/mimic")) == m.n_joints
    link, T = _urdf_fk(text, {f"j{k}a": phi[k - 1] / 2 for k in range(1, m.n_joints + 1)})
    assert link == "tip"
    np.testing.assert_allclose(T, vnlkit.tip_pose(m, phi), atol=1e-12)
    masses = [float(e.get("value")) for e in root.findall("link/inertial/mass")]
    assert len(masses) == len(root.findall("link"))  # every link; the details in test_ros.py
    np.testing.assert_allclose(sum(masses), m.masses.sum(), rtol=1e-12)


def test_cli_exports_and_validate(tmp_path, capsys):
    assert main(["export-mjcf", "paper-6", "-o", str(tmp_path / "m.xml"), "--gravity", "0,0,-9.81"]) == 0
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "m.xml"))
    np.testing.assert_allclose(model.opt.gravity, [0, 0, -9.81])
    assert [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)] == \
        [f"T{j}" for j in range(8)]
    assert main(["export-urdf", "paper-6", "-o", str(tmp_path / "r.urdf")]) == 0
    ET.parse(tmp_path / "r.urdf")
    capsys.readouterr()
    assert main(["validate", "paper-2", "--tensions", "2,2,2,1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["pass"] and data["settled"] and data["max_angle_deviation_deg"] < 1e-9
    assert main(["export-mjcf", "paper-1", "-o", str(tmp_path / "c.xml"), "--contacts"]) == 0
    assert "contacts between non-adjacent disks" in capsys.readouterr().out
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "c.xml"))
    assert model.nexclude == 9 and model.nmesh == 10


def test_cli_validate_simulate_fails_when_not_settled(capsys):
    assert main(["validate", "paper-2", "--tensions", "1,1,1,1", "--method", "simulate", "--sim-time", "2"]) == 0
    assert "PASS" in capsys.readouterr().out
    T = "2.5,2,1.5,1,1,2.5,2,1.5"
    assert main(["validate", "paper-4", "--tensions", T, "--method", "simulate", "--sim-time", "0.5"]) == 1
    out = capsys.readouterr().out
    assert "FAIL: MuJoCo did not settle" in out and "paper-4 case 1" in out
    assert main(["validate", "paper-4", "--tensions", T, "--method", "simulate", "--sim-time", "0.5", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert not data["pass"] and not data["settled"] and not data["cases"][0]["settled"]
    assert main(["validate", "paper-4", "--tensions", T, "--method", "simulate", "--sim-time", "0"]) == 2
    assert capsys.readouterr().err.startswith("error: --sim-time")


# ---------------------------------------------------------------------------------------------- displacement actuation
def _elastic_paper2():
    return vnlkit.load("paper-2").replace(tendon_stiffnesses=[2e3, 2.5e3, 1.5e3, 2e3], tendon_pretensions=[1.0, 0.8, 1.2, 1.0])


def test_displacement_actuators_are_the_constitutive_law_exactly():
    """At random poses and displacements (slack and taut), the MJCF's actuator forces are vnlkit.elastic_tensions:
    T0 + k (delta + dl), clamped at 0 -- and their generalised forces pull the tendons as a tension would."""
    m = _elastic_paper2()
    model = mujoco.MjModel.from_xml_string(sim.to_mjcf(m, actuation="displacement"))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        phi = rng.uniform(-0.2, 0.2, m.n_joints)
        D = rng.uniform(-1.5e-3, 1.5e-3, m.n_tendons)
        _set_angles(model, data, phi)
        data.ctrl[:] = D
        mujoco.mj_forward(model, data)
        T = vnlkit.elastic_tensions(m, D, phi)
        assert (T == 0).any() and (T > 0).any()  # both kinds at every draw
        np.testing.assert_allclose(data.actuator_force, T, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(data.sensordata[m.n_tendons:2 * m.n_tendons], T, rtol=1e-12, atol=1e-12)
    with pytest.raises(vnlkit.ActuationError, match=r"tendons\[0\] has no stiffness"):
        sim.to_mjcf("paper-2", actuation="displacement")


def test_displacement_equilibrium_matches_mujoco_with_slack_tendons():
    """vnlkit.solve_displacements against MuJoCo's settled equilibrium: paper-2 with two tendons slack (static),
    and paper-4 with its distal segment slack (SLACK_JOINT: its joints undefined, the others compared)."""
    m = _elastic_paper2()
    D = [1e-3, -1e-3, -0.8e-3, -1e-3]
    dphi, dtip, ours, theirs = sim.validate_against_mujoco(m, displacements=D)
    assert ours.slack.tolist() == [False, True, False, True] and theirs.settled
    np.testing.assert_array_equal(theirs.tensions == 0, ours.slack)
    np.testing.assert_allclose(theirs.tensions, ours.tensions, rtol=1e-10, atol=1e-12)
    # 1.9e-5 deg measured, at the theta = 0 joints: with tendons 1 and 3 slack they are held only by tendons 0
    # and 2, which lie on their contact lines, whose sites coincide when straight (MuJoCo's tendon length there
    # has a round-off floor; see the module docstring of vnlkit.sim).  The theta = 90 deg joints agree to 1e-12.
    assert np.degrees(dphi) < 1e-4 and dtip < 1e-6
    assert np.abs(ours.joint_angles - theirs.joint_angles)[1::2].max() < 1e-12
    m4 = vnlkit.load("paper-4").replace(tendon_stiffnesses=[2e3] * 8, tendon_pretensions=[0.5] * 8)
    dphi, dtip, ours, theirs = sim.validate_against_mujoco(m4, displacements=np.array([0.3, -3, 0, -3, 0, -3, 0, -3]) * 1e-3)
    assert int(ours.status) == vnlkit.Status.SLACK_JOINT and np.isnan(ours.joint_angles[4:]).all()
    assert np.degrees(dphi) < 1e-9 and np.isnan(dtip)
    np.testing.assert_allclose(theirs.tensions, ours.tensions, rtol=1e-10, atol=1e-12)


def test_cli_validate_displacements(tmp_path, capsys):
    m = _elastic_paper2()
    path = tmp_path / "e.toml"
    vnlkit.save(m, path)
    assert main(["validate", str(path), "--displacements-mm", "1,-1,-0.8,-1"]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and re.search(r"^\s+1\s+0\s+0\s+yes\s+yes$", out, re.M)
    assert main(["validate", str(path), "--displacements-mm", "1,-1,-0.8,-1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    api = vnlkit.solve_displacements(m, [1e-3, -1e-3, -0.8e-3, -1e-3])
    np.testing.assert_allclose(doc["tensions_N"], api.tensions, rtol=1e-12, atol=1e-15)
    assert doc["pass"] and doc["slack"] == doc["mujoco_slack"] == [False, True, False, True]
    assert doc["max_tension_deviation_N"] < 1e-10 and doc["max_angle_deviation_deg"] < 1e-4
    for argv, msg in [(["validate", "paper-2", "--displacements-mm", "1,0,0,0"], "error: tendons[0] has no stiffness"),
                      (["validate", "--displacements-mm", "1,0"], "error: --displacements-mm needs SOURCE"),
                      (["validate", str(path), "--displacements-mm", "1,0"],
                       "error: --displacements-mm: paper-2 has 4 tendons, got 2"),
                      (["validate", str(path), "--pretension-N", "1,1,1,1", "--tensions", "1,1,1,1"],
                       "error: --stiffness-N-per-mm and --pretension-N apply only with --displacements-mm")]:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith(msg) and len(err.strip().splitlines()) == 1
    out = tmp_path / "d.xml"
    assert main(["export-mjcf", str(path), "-o", str(out), "--actuation", "displacement"]) == 0
    assert "actuators D0..D3 (ctrl = displacement" in capsys.readouterr().out
    assert ET.parse(out).getroot().find("actuator/general").get("name") == "D0"
