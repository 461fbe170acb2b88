"""Cross-validation against MuJoCo, and the exported MJCF and URDF models."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import vnlkit
from vnlkit import Loads, sim
from vnlkit.cli import main

from conftest import random_manipulator

mujoco = pytest.importorskip("mujoco")


def _model(m, loads=None):
    model = mujoco.MjModel.from_xml_string(sim.to_mjcf(m, loads))
    return model, mujoco.MjData(model)


def _set_angles(model, data, phi):
    for k, p in enumerate(phi, start=1):
        for s in "ab":
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"j{k}{s}")
            data.qpos[model.jnt_qposadr[jid]] = p / 2
    mujoco.mj_forward(model, data)


@pytest.mark.parametrize("seed", range(6))
def test_mjcf_kinematics_and_tendon_lengths_match(seed):
    rng = np.random.default_rng(seed)
    m = random_manipulator(rng)
    phi = rng.uniform(-0.6, 0.6, m.n_joints)
    model, data = _model(m)
    assert model.ntendon == m.n_tendons and model.nu == m.n_tendons and model.njnt == 2 * m.n_joints
    _set_angles(model, data, phi)
    np.testing.assert_allclose(data.ten_length, vnlkit.tendon_lengths(m, phi), rtol=0, atol=1e-12)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    tip = vnlkit.tip_pose(m, phi)
    np.testing.assert_allclose(data.site_xpos[sid], tip[:3, 3], atol=1e-12)
    np.testing.assert_allclose(data.site_xmat[sid].reshape(3, 3), tip[:3, :3], atol=1e-12)
    # disk bodies sit at vnlkit's disk frames shifted down to the bottom apex
    D = vnlkit.disk_poses(m, phi)
    for i in range(m.n_disks):
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"disk{i}")
        np.testing.assert_allclose(data.xipos[bid], D[i][:3, 3], atol=1e-12)
    np.testing.assert_allclose(model.body_mass[1:], m.masses, rtol=1e-12)


@pytest.mark.parametrize("case", vnlkit.paper_cases(), ids=lambda c: f"{c.manipulator}-{c.case}")
def test_static_equilibrium_matches_mujoco(case):
    dphi, dtip, ours, theirs = sim.validate_against_mujoco(case.manipulator, case.tensions)
    assert np.degrees(dphi) <= 1e-3 and dtip <= 1e-6  # targets: 0.001 deg, 0.001 mm
    assert theirs.residual < 1e-12


@pytest.mark.parametrize("name", ["paper-1", "paper-3", "paper-4", "paper-6"])
def test_loaded_equilibrium_matches_mujoco(name):
    T = vnlkit.paper_cases(name)[-1].tensions
    for loads in (Loads(gravity=(0, 0, -9.81), tip_force=(0.02, -0.01, 0.0)),
                  Loads(gravity=(0, -9.81, 0), tip_force=(0.0, 0.0, -0.05), tip_moment=(0.001, 0.0, 0.0)),
                  Loads(gravity=(9.81, 0, 0), point_forces=[vnlkit.PointForce(disk=2, force=(0, 0.05, 0),
                                                                               point=(0.003, 0, 0))])):
        dphi, dtip, ours, theirs = sim.validate_against_mujoco(name, T, loads)
        assert np.degrees(dphi) <= 0.01 and bool(ours.stable), (loads, np.degrees(dphi))


def test_stepping_the_exported_model_comes_to_rest_at_the_equilibrium():
    m = vnlkit.load("paper-4")
    T = vnlkit.paper_cases("paper-4")[-1].tensions
    theirs = sim.mujoco_equilibrium(m, T, method="simulate", sim_time=10.0)
    ours = vnlkit.solve(m, T)
    assert np.degrees(np.abs(theirs.joint_angles - ours.joint_angles).max()) <= 1e-3
    assert np.linalg.norm(theirs.tip_pose[:3, 3] - ours.tip_pose[:3, 3]) <= 1e-6
    assert theirs.residual < 1e-6  # joint speeds at the end, rad/s


def test_stepping_with_gravity_and_a_tip_force():
    m = vnlkit.load("paper-6")
    T = vnlkit.paper_cases("paper-6")[-1].tensions
    loads = Loads(gravity=(0, 0, -9.81), tip_force=(0.01, 0.02, 0.0))
    theirs = sim.mujoco_equilibrium(m, T, loads, method="simulate", sim_time=10.0)
    ours = vnlkit.solve(m, T, loads=loads)
    assert np.degrees(np.abs(theirs.joint_angles - ours.joint_angles).max()) <= 0.01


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
    assert data["pass"] and data["max_angle_deviation_deg"] < 1e-9
