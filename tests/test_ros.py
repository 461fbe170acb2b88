"""The ROS 2 package (``vnlkit export-ros``): its files, and its URDF loaded with yourdfpy.

ROS itself is not installed: package.xml, CMakeLists.txt, the launch file and the RViz config are
checked as files; the URDF is loaded by yourdfpy with its meshes resolved through the ``package://``
paths, and its forward kinematics, limits, masses and meshes compared with vnlkit's.
"""

from __future__ import annotations

import ast
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import vnlkit
from vnlkit import ros, sim
from vnlkit.cli import main

from conftest import random_manipulator
from test_faces import mixed

yourdfpy = pytest.importorskip("yourdfpy")
pytest.importorskip("manifold3d")
trimesh = pytest.importorskip("trimesh")

# yourdfpy 0.0.60 calls a trimesh method that trimesh deprecates
pytestmark = pytest.mark.filterwarnings("ignore:.*Scene.dump.*:DeprecationWarning")

HOLE = 0.3e-3  # m: fits every tendon of the random manipulator below


def _random():
    m = random_manipulator(np.random.default_rng(11), n_joints=5, n_tendons=4)
    return m


def unequal_circles():
    """paper-6 with unequal circles: 6 | 9 mm, 7.5 | 4.5 mm (smaller than the 5 mm disks: a shoulder), 8 | 8 mm."""
    faces = ([(vnlkit.Circle(0.006), vnlkit.Circle(0.009))] * 3 + [(vnlkit.Circle(0.0075), vnlkit.Circle(0.0045))] * 3
             + [(vnlkit.Circle(0.008), vnlkit.Circle(0.008))] * 3)
    return vnlkit.load("paper-6").replace(faces=faces, disk_lengths=np.full(10, 0.014))


def _radii(m):
    """(R_L, R_U) of every joint, m."""
    return np.array([lo.radius for lo, _ in m.faces]), np.array([up.radius for _, up in m.faces])


MANIPULATORS = {"paper-1": lambda: vnlkit.load("paper-1"), "paper-6": lambda: vnlkit.load("paper-6"),
                "random": _random, "unequal": unequal_circles}


@pytest.fixture(scope="module", params=list(MANIPULATORS))
def package(request, tmp_path_factory):
    m = MANIPULATORS[request.param]()
    directory = tmp_path_factory.mktemp("ros") / "pkg"
    info = ros.export_ros(m, directory, hole_diameter=HOLE)
    name = info["package"]

    def handler(fname):
        prefix = f"package://{name}/"
        assert fname.startswith(prefix), fname
        return str(directory / fname[len(prefix):])

    robot = yourdfpy.URDF.load(str(directory / "urdf" / f"{name}.urdf"), filename_handler=handler,
                               build_collision_scene_graph=True, load_collision_meshes=True)
    return m, directory, info, robot


def _tz(z):
    T = np.eye(4)
    T[2, 3] = z
    return T


# --------------------------------------------------------------------------------------------- the files

def test_package_xml_and_cmakelists(package):
    m, d, info, _ = package
    name = info["package"]
    root = ET.parse(d / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == name and root.find("maintainer").get("email")
    assert root.findtext("buildtool_depend") == "ament_cmake"
    assert root.findtext("export/build_type") == "ament_cmake"
    deps = {e.text for e in root.findall("exec_depend")}
    assert {"robot_state_publisher", "joint_state_publisher_gui", "rviz2"} <= deps
    assert not any("xacro" in e.text for e in root.iter() if e.text)
    cmake = (d / "CMakeLists.txt").read_text()
    assert f"project({name}" in cmake and "find_package(ament_cmake REQUIRED)" in cmake
    assert "ament_package()" in cmake
    installed = cmake.split("install(DIRECTORY", 1)[1].split("DESTINATION", 1)[0].split()
    assert installed == ["urdf", "meshes", "launch", "rviz"]
    for sub in installed:
        assert (d / sub).is_dir() and any((d / sub).iterdir())
    assert sorted(info["files"]) == sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file())


def test_launch_file_compiles_and_runs_the_three_nodes(package):
    _, d, info, _ = package
    text = (d / "launch" / "display.launch.py").read_text()
    tree = ast.parse(compile(text, "display.launch.py", "exec", ast.PyCF_ONLY_AST))
    nodes = [c for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "id", None) == "Node"]
    packages = [next(k.value.value for k in c.keywords if k.arg == "package") for c in nodes]
    assert packages == ["robot_state_publisher", "joint_state_publisher_gui", "rviz2"]
    assert any(f.name == "generate_launch_description" for f in tree.body if isinstance(f, ast.FunctionDef))
    assert f'PACKAGE = "{info["package"]}"' in text and '"display.rviz"' in text and '"robot_description"' in text
    assert (d / "urdf" / f"{info['package']}.urdf").is_file() and (d / "rviz" / "display.rviz").is_file()


def test_rviz_config(package):
    yaml = pytest.importorskip("yaml")
    _, d, _, robot = package
    cfg = yaml.safe_load((d / "rviz" / "display.rviz").read_text())
    vm = cfg["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "disk0" and "disk0" in robot.link_map
    displays = {x["Class"]: x for x in vm["Displays"]}
    model = displays["rviz_default_plugins/RobotModel"]
    assert model["Description Source"] == "Topic" and model["Description Topic"]["Value"] == "/robot_description"
    assert displays["rviz_default_plugins/TF"]["Enabled"] is True
    assert vm["Views"]["Current"]["Class"] == "rviz_default_plugins/Orbit"


def test_readme_states_the_joint_mapping(package):
    m, d, _, _ = package
    text = (d / "README.md").read_text()
    assert "q(j{k}a) = phi_k R_U / (R_L + R_U),   q(j{k}b) = phi_k R_L / (R_L + R_U)" in text
    assert "two equal circles: phi_k / 2 each" in text and "vnlkit.joint_states" in text
    RL, RU = _radii(m)
    for k in range(1, m.n_joints + 1):
        assert f"| {k} | `j{k}a`, `j{k}b` (mimic x {RL[k - 1] / RU[k - 1]:.6g}) | " in text
        assert f"| {RL[k - 1] * 1e3:.6g} / {RU[k - 1] * 1e3:.6g} |" in text


# --------------------------------------------------------------------------------------------- the URDF

def test_links_inertials_and_total_mass(package):
    m, _, info, robot = package
    n = m.n_joints
    assert set(robot.link_map) == {f"disk{i}" for i in range(n + 1)} | {f"roll{k}" for k in range(1, n + 1)} | {"tip"}
    assert len(robot.link_map) == info["links"] == 2 * n + 2
    total = 0.0
    for name, link in robot.link_map.items():
        assert link.inertial is not None, name  # pybullet/urchin would give it 1 kg
        mass, I = link.inertial.mass, link.inertial.inertia
        assert mass > 0, name
        np.testing.assert_allclose(I, I.T, rtol=0, atol=0)
        ev = np.linalg.eigvalsh(I)
        assert ev.min() > 0 and ev.max() <= ev.sum() - ev.max() + 1e-12 * ev.sum(), name  # triangle inequality
        total += mass
    assert abs(total - m.masses.sum()) <= 1e-12 * m.masses.sum()
    # the kinematic links' microgram comes out of their disk
    for k in range(1, n + 1):
        assert robot.link_map[f"roll{k}"].inertial.mass == pytest.approx(ros.TINY_MASS, rel=1e-12)
        taken = ros.TINY_MASS * (2 if k == n else 1)
        assert robot.link_map[f"disk{k}"].inertial.mass == pytest.approx(m.masses[k] - taken, rel=1e-14)
    assert robot.link_map["disk0"].inertial.mass == m.masses[0]


def test_joints_mimic_pairs_and_limits(package):
    m, _, info, robot = package
    n = m.n_joints
    assert robot.actuated_joint_names == [f"j{k}a" for k in range(1, n + 1)]
    assert info["joints"] == 2 * n
    RL, RU = _radii(m)
    for k in range(1, n + 1):
        a, b = robot.joint_map[f"j{k}a"], robot.joint_map[f"j{k}b"]
        rl, ru = RL[k - 1], RU[k - 1]
        assert a.mimic is None and b.mimic.joint == f"j{k}a" and b.mimic.offset == 0
        assert b.mimic.multiplier == pytest.approx(rl / ru, rel=1e-15)  # 1 for equal circles
        # the hinges' distance: R_L + R_U (2 r for equal circles)
        assert b.origin[2, 3] == pytest.approx(rl + ru, rel=1e-15) and np.all(b.origin[:2, 3] == 0)
        for j, share in ((a, ru / (rl + ru)), (b, rl / (rl + ru))):
            assert j.type == "revolute"
            np.testing.assert_allclose(j.axis, [math.cos(m.joint_orientations[k - 1]),
                                                math.sin(m.joint_orientations[k - 1]), 0.0], atol=1e-15)
            q = m.contact_range[k - 1] * share  # half the range for equal circles
            assert j.limit.lower == pytest.approx(-q, abs=1e-15) and j.limit.upper == pytest.approx(q, abs=1e-15)
        # at the limits the two hinges reach theirs together: the mimic maps one onto the other
        assert a.limit.upper * b.mimic.multiplier == pytest.approx(b.limit.upper, rel=1e-14)
    assert robot.joint_map["tip_fixed"].type == "fixed"


def test_forward_kinematics_matches_vnlkit(package):
    m, _, _, robot = package
    rng = np.random.default_rng(5)
    RU = _radii(m)[1]
    for _ in range(6):
        phi = rng.uniform(-0.95, 0.95, m.n_joints) * m.contact_range
        robot.update_cfg(ros.joint_states(phi, mimic=False, manipulator=m).positions)
        T = robot.get_transform("tip")
        ref = vnlkit.tip_pose(m, phi)
        assert np.abs(T[:3, 3] - ref[:3, 3]).max() <= 1e-9
        assert np.abs(T[:3, :3] - ref[:3, :3]).max() <= 1e-9
        disks = vnlkit.disk_poses(m, phi)
        for k in range(1, m.n_disks):  # disk{k}'s frame: vnlkit's disk frame shifted R_U - L_k/2 along z
            expect = disks[k] @ _tz(RU[k - 1] - m.disk_lengths[k] / 2)
            assert np.abs(robot.get_transform(f"disk{k}") - expect).max() <= 1e-9
    robot.update_cfg(np.zeros(m.n_joints))


def _disk_geometry(robot, scene):
    """World-frame vertices of every link's mesh in ``scene``, by link name."""
    out = {}
    for node in scene.graph.nodes_geometry:
        T, gname = scene.graph[node]
        link = scene.graph.transforms.parents[node]
        out[link] = trimesh.transform_points(scene.geometry[gname].vertices, T)
    return out


def test_meshes_resolve_through_package_paths_and_match_the_disks(package):
    m, d, info, robot = package
    for i in range(m.n_disks):
        link = robot.link_map[f"disk{i}"]
        for g in (link.visuals[0].geometry, link.collisions[0].geometry):
            assert g.mesh.filename.startswith(f"package://{info['package']}/meshes/disk-")
            assert (d / g.mesh.filename.split("/", 3)[3]).is_file()
            np.testing.assert_array_equal(g.mesh.scale, [1e-3] * 3)
    robot.update_cfg(np.zeros(m.n_joints))
    for scene in (robot.scene, robot.collision_scene):
        verts = _disk_geometry(robot, scene)
        assert set(verts) == {f"disk{i}" for i in range(m.n_disks)}
        z0 = np.concatenate([[0.0], np.cumsum(m.disk_lengths)])
        for i in range(m.n_disks):
            v = verts[f"disk{i}"]  # straight: between the apexes, radius c (STL float32: 1e-8 m)
            assert abs(v[:, 2].min() - z0[i]) <= 1e-8 and abs(v[:, 2].max() - z0[i + 1]) <= 1e-8
            assert abs(np.hypot(v[:, 0], v[:, 1]).max() - m.disk_radii[i]) <= 1e-8
            # the tendon holes sit where vnlkit's tendons are (world frame): the mesh's rotation is right
            for j in np.flatnonzero(i <= m.tendon_end_disks):
                hx, hy = (m.tendon_offsets[j] * np.cos(m.tendon_angles[j]),
                          m.tendon_offsets[j] * np.sin(m.tendon_angles[j]))
                wall = np.abs(np.hypot(v[:, 0] - hx, v[:, 1] - hy) - HOLE / 2)
                assert wall.min() <= 1e-8
    assert robot.scene.bounds[1, 2] == pytest.approx(m.straight_length, abs=1e-8)


def test_bent_meshes_follow_the_disks(package):
    """At a bent pose each disk's mesh is where vnlkit puts the disk: its vertices in vnlkit's disk frame
    are the same whatever the pose."""
    m, _, _, robot = package
    phi = np.random.default_rng(2).uniform(-0.8, 0.8, m.n_joints) * m.contact_range
    robot.update_cfg(np.zeros(m.n_joints))
    straight = _disk_geometry(robot, robot.scene)
    robot.update_cfg(ros.joint_states(phi, mimic=False, manipulator=m).positions)
    bent = _disk_geometry(robot, robot.scene)
    robot.update_cfg(np.zeros(m.n_joints))
    P0, P = vnlkit.disk_poses(m, np.zeros(m.n_joints)), vnlkit.disk_poses(m, phi)
    for i in range(m.n_disks):
        local0 = trimesh.transform_points(straight[f"disk{i}"], np.linalg.inv(P0[i]))
        local = trimesh.transform_points(bent[f"disk{i}"], np.linalg.inv(P[i]))
        assert np.abs(local - local0).max() <= 1e-9


def test_disk_inertials_against_the_cad_solid():
    """Quadrature of the exact faces vs trimesh's mass properties of the manifold3d solid (faceted: 1e-3)."""
    from vnlkit import cad

    # faces wider than the disks: the quadrature is exact (paper-6: 1e-12; mixed -- circles, ellipses, a
    # profile: 3e-12, the spline's knots); a face that ends inside its disk in a shoulder (the random one; a
    # 4.5 mm circle on 5 mm disks: 2.1e-6)
    for m, rtol in ((vnlkit.load("paper-6"), 1e-12), (mixed(), 1e-11), (_random(), None), (unequal_circles(), 1e-5)):
        vol, com, inertia = ros.disk_inertials(m)
        if rtol is not None:
            np.testing.assert_allclose(vol, vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, faces=m.faces),
                                       rtol=rtol)
        for i in (group[0] for group in cad.distinct_disks(m)):  # every distinct shape
            mesh = cad._trimesh(cad.disk_solid(m, i, 1e-5), scale=1.0)  # 10 um holes: 1e-5 of the volume
            mesh.apply_transform(trimesh.transformations.rotation_matrix(cad._reference_angle(m, i), [0, 0, 1]))
            mesh.density = m.masses[i] / mesh.volume
            assert vol[i] == pytest.approx(mesh.volume, rel=1e-3)
            assert np.abs(mesh.center_mass - com[i]).max() <= 1e-4 * m.disk_lengths[i]
            assert np.abs(mesh.moment_inertia - inertia[i]).max() <= 1e-3 * np.abs(inertia[i]).max()


def test_non_circular_faces_are_refused_naming_the_joint(tmp_path, capsys):
    """Ellipses and profiles have no exact revolute-pair form: the URDF writer, the package writer and
    joint_states refuse them, naming the joint and the face kinds; the CLI says so in one line, exit 2."""
    m = mixed()
    with pytest.raises(vnlkit.GeometryError, match=r"^joints\[3\] \(joint 4, disks 3/4\): URDF export needs circular "
                                                   r"faces .*got ellipse / circle$"):
        ros.to_urdf(m)
    with pytest.raises(vnlkit.GeometryError, match=r"joints\[3\].*ROS export needs circular faces"):
        ros.export_ros(m, tmp_path / "pkg")
    assert _entries(tmp_path) == []  # refused before anything is written
    with pytest.raises(vnlkit.GeometryError, match=r"joints\[3\].*joint_states needs circular faces"):
        vnlkit.joint_states(np.zeros(9), manipulator=m)
    path = tmp_path / "mixed.toml"
    vnlkit.save(m, path)
    for cmd in ("export-ros", "export-urdf"):
        assert main([cmd, str(path), "-o", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: joints[3] (joint 4") and err.count("\n") == 1 and "got ellipse / circle" in err
    assert _entries(tmp_path) == ["mixed.toml"]


def test_joint_states_of_unequal_circles_share_each_angle_in_the_ratio_of_the_radii():
    m = unequal_circles()
    res = vnlkit.solve(m, vnlkit.paper_cases("paper-6")[-1].tensions)
    RL, RU = _radii(m)
    js = vnlkit.joint_states(res)  # the result's own manipulator
    np.testing.assert_allclose(js.positions[0::2], res.joint_angles * RU / (RL + RU), rtol=1e-15)
    np.testing.assert_allclose(js.positions[1::2], res.joint_angles * RL / (RL + RU), rtol=1e-15)
    np.testing.assert_allclose(js.positions[0::2] + js.positions[1::2], res.joint_angles, rtol=1e-15)
    np.testing.assert_array_equal(vnlkit.joint_states(res.joint_angles, manipulator=m).positions, js.positions)
    # equal arcs rolled on the two faces: R_L q_a = R_U q_b
    np.testing.assert_allclose(RL * js.positions[0::2], RU * js.positions[1::2], rtol=1e-15)
    with pytest.raises(vnlkit.ShapeError, match=r"\(\.\.\., 9\)"):
        vnlkit.joint_states(np.zeros(4), manipulator=m)


def test_urdf_without_meshes_and_zero_masses():
    m = vnlkit.load("paper-2")
    text = ros.to_urdf(m)
    assert text == sim.to_urdf(m)  # the sim module's writer is this one
    root = ET.fromstring(text)
    assert len(root.findall("link")) == len(root.findall("link/inertial")) == len(root.findall("link/collision")) + \
        m.n_joints + 1
    assert not root.findall(".//mesh") and len(root.findall("link/visual/geometry/cylinder")) == m.n_disks
    massless = m.replace(disk_masses=np.zeros(m.n_disks))
    masses = [float(e.get("value")) for e in ET.fromstring(ros.to_urdf(massless)).findall("link/inertial/mass")]
    assert masses == [0.0] * (2 * m.n_joints + 2)
    light = m.replace(disk_masses=np.full(m.n_disks, 1e-8))  # 10 micrograms a disk: a thousandth each
    masses = [float(e.get("value")) for e in ET.fromstring(ros.to_urdf(light)).findall("link/inertial/mass")]
    assert min(masses) > 0 and sum(masses) == pytest.approx(1e-8 * m.n_disks, rel=1e-12)


def test_export_urdf_file(tmp_path):
    sim.export_urdf("paper-1", tmp_path / "a.urdf")
    assert (tmp_path / "a.urdf").read_text() == ros.to_urdf("paper-1")
    assert [p.name for p in tmp_path.iterdir()] == ["a.urdf"]


# --------------------------------------------------------------------------------------------- joint_states

def test_joint_states_names_positions_and_batches():
    m = vnlkit.load("paper-6")
    res = vnlkit.solve(m, vnlkit.paper_cases("paper-6")[-1].tensions)
    js = vnlkit.joint_states(res)
    assert js.names == [f"j{k}{s}" for k in range(1, 10) for s in "ab"]
    np.testing.assert_array_equal(js.positions[0::2], res.joint_angles / 2)
    np.testing.assert_array_equal(js.positions[1::2], res.joint_angles / 2)
    assert js.as_dict()["j3b"] == res.joint_angles[2] / 2
    T = np.random.default_rng(0).uniform(0.5, 3.0, (3, 4, 8))
    T[1, 2, 0] = -1.0  # a rejected row: NaN
    batch = vnlkit.solve(m, T)
    jb = vnlkit.joint_states(batch)
    assert jb.positions.shape == (3, 4, 18)
    assert np.isnan(jb.positions[1, 2]).all() and np.isfinite(jb.positions[0]).all()
    np.testing.assert_array_equal(jb.positions[2, 3], vnlkit.joint_states(batch.joint_angles[2, 3]).positions)
    short = vnlkit.joint_states(batch, mimic=False)
    assert short.names == [f"j{k}a" for k in range(1, 10)] and short.positions.shape == (3, 4, 9)
    with pytest.raises(vnlkit.ShapeError):
        vnlkit.joint_states(0.3)


def test_joint_states_drive_the_urdf(package):
    """The names and positions fed to yourdfpy by name (mimic joints included) give vnlkit's tip."""
    m, _, _, robot = package
    phi = np.random.default_rng(9).uniform(-0.5, 0.5, m.n_joints) * m.contact_range
    js = vnlkit.joint_states(phi, manipulator=m)
    cfg = {n: q for n, q in js.as_dict().items() if n in robot.actuated_joint_names}
    robot.update_cfg(cfg)
    # yourdfpy computes j{k}b from j{k}a by the mimic: j{k}b turns by its share, R_L / (R_L + R_U) of phi_k
    for k in range(1, m.n_joints + 1):
        R = robot.get_transform(f"disk{k}", f"roll{k}")[:3, :3]
        assert math.acos(min(1.0, (np.trace(R) - 1) / 2)) == pytest.approx(abs(js.as_dict()[f"j{k}b"]), abs=1e-9)
    assert np.abs(robot.get_transform("tip") - vnlkit.tip_pose(m, phi)).max() <= 1e-9
    robot.update_cfg(np.zeros(m.n_joints))


# --------------------------------------------------------------------------------------------- the CLI

def _entries(parent: Path):
    return sorted(p.name for p in parent.iterdir())


def test_cli_export_ros(tmp_path, capsys):
    out = tmp_path / "p1"
    assert main(["export-ros", "paper-1", "-o", str(out)]) == 0
    assert "paper_1_description" in capsys.readouterr().out
    assert (out / "urdf" / "paper_1_description.urdf").is_file() and (out / "meshes" / "disks.json").is_file()
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    # an existing non-empty directory is refused, untouched
    assert main(["export-ros", "paper-6", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "--overwrite" in err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    # --overwrite replaces it as a whole
    (out / "stray.txt").write_text("x")
    assert main(["export-ros", "paper-6", "-o", str(out), "--overwrite", "--package-name", "snake_bot"]) == 0
    assert not (out / "stray.txt").exists() and (out / "urdf" / "snake_bot.urdf").is_file()
    assert not (out / "urdf" / "paper_1_description.urdf").exists()
    assert _entries(tmp_path) == ["p1"]  # no temporary siblings left
    capsys.readouterr()
    # an empty directory is fine
    (tmp_path / "empty").mkdir()
    assert main(["export-ros", "paper-2", "-o", str(tmp_path / "empty")]) == 0
    assert (tmp_path / "empty" / "package.xml").is_file()


@pytest.mark.parametrize("args, message", [
    (["paper-1", "--package-name", "Bad-Name"], "package name"),
    (["paper-1", "--hole-mm", "0"], "--hole-mm"),
    (["paper-1", "--hole-mm", "9"], "breaks through the rim"),
    (["no-such-thing.toml"], "no-such-thing"),
])
def test_cli_export_ros_bad_input(tmp_path, capsys, args, message):
    out = tmp_path / "pkg"
    assert main(["export-ros", args[0], "-o", str(out), *args[1:]]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and message in err
    assert _entries(tmp_path) == []  # nothing written, no temporary directory left


def test_cli_export_ros_onto_a_file(tmp_path, capsys):
    (tmp_path / "f").write_text("keep")
    assert main(["export-ros", "paper-1", "-o", str(tmp_path / "f"), "--overwrite"]) == 2
    assert "not a directory" in capsys.readouterr().err and (tmp_path / "f").read_text() == "keep"
    assert _entries(tmp_path) == ["f"]
