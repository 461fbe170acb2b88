"""Figures, display meshes and printable disks: files written, non-trivial, and geometrically right."""

from __future__ import annotations

import json

import numpy as np
import pytest

import vnlkit
from vnlkit import _mesh
from vnlkit.cli import main

from conftest import random_manipulator
from test_faces import mixed

trimesh = pytest.importorskip("trimesh")


def unequal_circles():
    """paper-6 with unequal circles: 6 | 9 mm, 7.5 | 4.5 mm (smaller than the 5 mm disks: a shoulder), 8 | 8 mm."""
    faces = ([(vnlkit.Circle(0.006), vnlkit.Circle(0.009))] * 3 + [(vnlkit.Circle(0.0075), vnlkit.Circle(0.0045))] * 3
             + [(vnlkit.Circle(0.008), vnlkit.Circle(0.008))] * 3)
    return vnlkit.load("paper-6").replace(faces=faces, disk_lengths=np.full(10, 0.014))


def _hole_volume(m, i, hole):
    """Volume of straight holes of diameter ``hole`` through disk i at every tendon it carries, between its faces
    (the thickness at the hole's centre: the faces' curvature over a 0.8 mm hole is a 1e-5 effect), m^3."""
    out = 0.0
    for j in np.flatnonzero(i <= m.tendon_end_disks):
        thick = m.disk_lengths[i]
        if i >= 1:
            thick -= m.face_depths[j, i - 1, 1]  # bottom: joint i's upper face
        if i < m.n_joints:
            thick -= m.face_depths[j, i, 0]  # top: joint i+1's lower face
        out += np.pi * (hole / 2) ** 2 * thick
    return out


@pytest.mark.parametrize("seed", range(4))
def test_display_mesh_is_closed_and_has_the_disk_volume(seed):
    m = random_manipulator(np.random.default_rng(seed))
    V = vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, m.curve_radii)
    for i in range(m.n_disks):
        v, f = _mesh.disk_mesh(m, i, around=256, rings=64)
        t = trimesh.Trimesh(v, f, process=True)
        assert t.is_watertight and t.is_winding_consistent and t.volume > 0
        assert t.volume == pytest.approx(V[i], rel=5e-3)  # polygonal faces; steep where r < c


@pytest.mark.parametrize("make", [mixed, unequal_circles], ids=["mixed", "unequal"])
def test_display_mesh_of_general_faces(make):
    """Circles of unequal radii, ellipses and a profile: the display mesh is closed, has the disk's volume
    (an independent quadrature of the faces, vnlkit.disk_volumes), and its faces are the manipulator's."""
    m = make()
    V = vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, faces=m.faces)
    for i in range(m.n_disks):
        v, f = _mesh.disk_mesh(m, i, around=128, rings=32)
        t = trimesh.Trimesh(v, f, process=True)
        assert t.is_watertight and t.is_winding_consistent and t.volume > 0
        assert t.volume == pytest.approx(V[i], rel=2e-3)  # polygonal faces and rim; achieved 4.1e-4 .. 4.5e-4
    # the face heights are the faces' depths at the lateral offset from each joint's rolling axis
    i, k = 7, 7  # disk 7's top face: joint 8's lower face (a profile, theta 90 deg)
    v, _ = _mesh.disk_mesh(m, i, around=48, rings=4)
    top = v[v.shape[0] // 2:]
    th = m.joint_orientations[k]
    y = -top[:, 0] * np.sin(th) + top[:, 1] * np.cos(th)
    np.testing.assert_allclose(m.disk_lengths[i] - top[:, 2], m.faces[k][0].depth(y), rtol=0, atol=1e-15)


def test_tendon_paths_of_general_faces_have_the_tendon_lengths():
    m = mixed()
    phi = vnlkit.solve(m, [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]).joint_angles
    assert np.abs(phi).max() > np.radians(5)
    for path, length in zip(_mesh.tendon_paths(m, phi), vnlkit.tendon_lengths(m, phi)):
        assert np.linalg.norm(np.diff(path, axis=0), axis=1).sum() == pytest.approx(length, rel=1e-12)


def test_tendon_paths_have_the_tendon_lengths():
    m = vnlkit.load("paper-6")
    phi = vnlkit.solve(m, vnlkit.paper_cases("paper-6")[-1].tensions).joint_angles
    for path, length in zip(_mesh.tendon_paths(m, phi), vnlkit.tendon_lengths(m, phi)):
        assert np.linalg.norm(np.diff(path, axis=0), axis=1).sum() == pytest.approx(length, rel=1e-12)


def test_figures_are_written_and_non_trivial(tmp_path):
    pytest.importorskip("matplotlib")
    from vnlkit import viz

    for suffix in ("png", "svg", "pdf"):
        p = viz.save_shape("paper-4", [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5], tmp_path / f"s.{suffix}", angles=True)
        assert p.stat().st_size > 20_000
    import matplotlib.image as mpimg

    img = mpimg.imread(tmp_path / "s.png")
    assert img.shape[0] > 500 and img[..., :3].std() > 0.05  # a picture, not a blank canvas
    with pytest.raises(ValueError, match="suffix"):
        viz.save_shape("paper-1", [1, 1], tmp_path / "s.jpg")


def test_figure_of_general_faces(tmp_path, capsys, monkeypatch):
    """``vnlkit plot`` of a manipulator with unequal circles, ellipses and a profile draws the display meshes
    of those faces (checked above), posed where vnlkit puts the disks."""
    pytest.importorskip("matplotlib")
    from mpl_toolkits.mplot3d import art3d

    from vnlkit import viz

    drawn = []

    class Spy(art3d.Poly3DCollection):
        def __init__(self, verts, *args, **kwargs):
            drawn.append(np.array(verts, float))
            super().__init__(verts, *args, **kwargs)

    monkeypatch.setattr(art3d, "Poly3DCollection", Spy)
    m = mixed()
    T = [3.0, 0.3, 0.3, 0.3, 0.3, 0.3, 3.0, 0.3]
    fig = viz.plot_shape(m, T)
    viz._plt().close(fig)
    assert len(drawn) == m.n_disks
    poses = _mesh.disk_apex_poses(m, vnlkit.solve(m, T).joint_angles)
    for i, tris in enumerate(drawn):  # each disk's triangles: its mesh in its pose, mm
        v, f = _mesh.disk_mesh(m, i, around=36, rings=3)
        np.testing.assert_allclose(tris, (v @ poses[i, :3, :3].T + poses[i, :3, 3])[f] * 1e3, rtol=0, atol=1e-9)
    path = tmp_path / "m.toml"
    vnlkit.save(m, path)
    out = tmp_path / "g.png"
    assert main(["plot", str(path), "--tensions", ",".join(map(str, T)), "-o", str(out), "--angles"]) == 0
    assert out.stat().st_size > 20_000


def test_cli_plot_overlay_and_reproduce_plots(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "o.png"
    assert main(["plot", "paper-1", "--tensions", "2,1", "--tensions", "1,2", "--tensions", "1,1", "-o", str(out),
                 "--angles"]) == 0
    assert out.stat().st_size > 20_000
    assert main(["reproduce", "--plots", str(tmp_path / "figs")]) == 0
    files = sorted(p.name for p in (tmp_path / "figs").glob("*.png"))
    assert files == [f"paper-{i}.png" for i in range(1, 7)]
    assert main(["plot", "paper-1", "--tensions", "0,0", "-o", str(out)]) == 2
    assert "error:" in capsys.readouterr().err


def test_printable_disks(tmp_path):
    pytest.importorskip("manifold3d")
    from vnlkit import cad

    m = vnlkit.load("paper-6")
    hole = 0.8e-3
    report = cad.write_disks(m, tmp_path, hole_diameter=hole)
    assert sorted(i for r in report for i in r["disks"]) == list(range(m.n_disks))
    V = vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, m.curve_radii)
    for r in report:
        mesh = trimesh.load(tmp_path / r["file"])
        assert mesh.is_watertight and r["watertight"]
        np.testing.assert_allclose(mesh.extents, [10.0, 10.0, 12.0], atol=2e-3)  # mm: 2c x 2c x L
        i = r["disks"][0]
        # analytic: the disk's volume less a straight hole through it at every tendon it carries
        holes = 0.0
        for j in range(m.n_tendons):
            if i <= m.tendon_end_disks[j]:
                depth = m.disk_lengths[i]
                for k in (i, i + 1):
                    if 1 <= k <= m.n_joints:
                        y, rr = m.lateral_offsets[j, k - 1], m.curve_radii[k - 1]
                        depth -= rr - np.sqrt(rr * rr - y * y)
                holes += np.pi * (hole / 2) ** 2 * depth
        assert mesh.volume == pytest.approx((V[i] - holes) * 1e9, rel=2e-3)
    manifest = json.loads((tmp_path / "disks.json").read_text())
    assert manifest["hole_diameter_mm"] == pytest.approx(0.8) and len(manifest["parts"]) == len(report)
    with pytest.raises(vnlkit.GeometryError, match="breaks through the rim"):
        cad.write_disks(m, tmp_path / "x", hole_diameter=3.5e-3)


@pytest.mark.parametrize("make", [mixed, unequal_circles], ids=["mixed", "unequal"])
def test_printable_disks_of_general_faces(tmp_path, make):
    """The STL parts cut the real faces: watertight, the volume of vnlkit.disk_volumes less the holes (0.5 %),
    the faces' depths at the rim, and one part per distinct shape."""
    pytest.importorskip("manifold3d")
    from vnlkit import cad

    m = make()
    hole = 0.8e-3
    report = cad.write_disks(m, tmp_path, hole_diameter=hole)
    assert sorted(i for r in report for i in r["disks"]) == list(range(m.n_disks))
    V = vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, faces=m.faces)
    for r in report:
        mesh = trimesh.load(tmp_path / r["file"])
        assert mesh.is_watertight and r["watertight"]
        i = r["disks"][0]
        # achieved: 1.6e-4 .. 3.2e-4 (the 128-gon rim, the 48-gon holes)
        assert mesh.volume == pytest.approx((V[i] - _hole_volume(m, i, hole)) * 1e9, rel=5e-3)
        assert mesh.extents[2] == pytest.approx(m.disk_lengths[i] * 1e3, abs=1e-4)  # apex to apex, mm
        # the lowest point of the top face, at the rim: L - h(c) of joint i+1's lower face (the disk's own frame
        # has x along its bottom rolling axis: the top axis is at theta_{i+1} - theta_i)
        if i < m.n_joints:
            c = m.disk_radii[i]
            rim = np.abs(np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1]) - c * 1e3) < 1e-6
            high = mesh.vertices[rim, 2] > m.disk_lengths[i] * 1e3 / 2
            lowest_top = mesh.vertices[rim][high, 2].min()
            expect = m.disk_lengths[i] - float(m.faces[i][0].depth(c))
            assert lowest_top == pytest.approx(expect * 1e3, abs=1e-4)
    # disks that are the same part share a file; different faces make different parts
    for r in report:
        for i in r["disks"][1:]:
            assert m.disk_lengths[i] == m.disk_lengths[r["disks"][0]]
    assert len(report) == len({tuple(r["disks"]) for r in report})


def test_cli_cad_general_faces(tmp_path, capsys):
    pytest.importorskip("manifold3d")
    path = tmp_path / "m.toml"
    vnlkit.save(mixed(), path)
    assert main(["cad", str(path), "-o", str(tmp_path / "parts"), "--hole-mm", "0.8"]) == 0
    out = capsys.readouterr().out
    assert "watertight True" in out and "watertight False" not in out
    assert len(json.loads((tmp_path / "parts" / "disks.json").read_text())["parts"]) == 7


def test_cli_cad(tmp_path, capsys):
    pytest.importorskip("manifold3d")
    assert main(["cad", "paper-1", "-o", str(tmp_path), "--hole-mm", "1.0"]) == 0
    out = capsys.readouterr().out
    assert "watertight True" in out and (tmp_path / "disk-0.stl").exists()
    assert main(["cad", "paper-1", "-o", str(tmp_path), "--hole-mm", "-1"]) == 2


def test_a_disk_whose_faces_cross_at_the_rim_solves_but_is_not_printable(tmp_path, capsys):
    pytest.importorskip("manifold3d")
    from vnlkit import cad

    # r = c = 5 mm: each face drops 5 mm at the rim, so a 9 mm disk's faces cross there; the holes are fine
    m = vnlkit.Manipulator(disk_lengths=[0.012, 0.009, 0.012], disk_radii=[0.005] * 3, joint_orientations=[0, 0],
                           curve_radii=[0.005, 0.005], tendon_angles=[np.pi / 2, -np.pi / 2],
                           tendon_offsets=[0.002, 0.002], tendon_end_disks=[2, 2])
    assert m.rim_clearance(1)[0] < 0 < m.rim_clearance(0)[0]
    assert vnlkit.solve(m, [2.0, 1.0]).valid
    with pytest.raises(vnlkit.GeometryError, match=r"disks\[1\]: its curved faces cross"):
        cad.write_disks(m, tmp_path)
    path = tmp_path / "m.toml"
    vnlkit.save(m, path)
    assert main(["show", str(path)]) == 0
    assert "disks[1]: its curved faces cross" in capsys.readouterr().out


def _panels(fig):
    return [a for a in fig.axes if a.get_visible()]


def test_figure_layout_tendons_and_legend_outside(tmp_path):
    """A 3D view and three orthographic projections (4 axes; 5 with the angle chart), every state's tendon
    lines in every projection with the tendons' projected coordinates, and the legends outside every panel."""
    pytest.importorskip("matplotlib")
    from vnlkit import viz

    m = vnlkit.load("paper-6")
    T = [[2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5], [1.5, 1.5, 1, 1, 1, 1, 1, 1]]
    fig = viz.plot_shape(m, T)
    assert len(_panels(fig)) == 4 and fig.axes[0].name == "3d"
    assert [a.get_title() for a in fig.axes[1:]] == ["x-z projection", "y-z projection", "x-y projection"]
    phi = vnlkit.solve(m, T).joint_angles
    for a, (u, w) in zip(fig.axes[1:], [(0, 2), (1, 2), (0, 1)]):
        assert a.get_aspect() == 1.0
        lines = {ln.get_gid(): ln for ln in a.get_lines() if ln.get_gid()}
        for s in range(2):
            for j, path in enumerate(_mesh.tendon_paths(m, phi[s])):
                ln = lines[f"tendon {j} state {s}"]
                np.testing.assert_allclose(np.c_[ln.get_xdata(), ln.get_ydata()], path[:, [u, w]] * 1e3, atol=1e-9)
                assert ln.get_zorder() > max(p.get_zorder() for p in a.patches)  # drawn over the disks
        # tight limits: the data (disks, tendons, frame) reach each side to within the pad (3 % of the longest
        # extent, 3.6 mm here) and nothing is clipped
        data = np.concatenate([p.get_xy() for p in a.patches] + [ln.get_xydata() for ln in a.get_lines()])
        pad = 0.0301 * np.ptp(np.concatenate([ln.get_xydata() for ln in fig.axes[1].get_lines()]
                                             + [p.get_xy() for p in fig.axes[1].patches])[:, 1])  # z: the longest
        for q, (lo, hi) in enumerate((a.get_xlim(), a.get_ylim())):
            assert 0 <= data[:, q].min() - lo < pad and 0 <= hi - data[:, q].max() < pad
    # tendon colours: distinct from each other, from the frame (black/grey dashes) and from the states
    assert len(set(viz.TENDON_COLOURS)) == len(viz.TENDON_COLOURS)
    assert not set(viz.TENDON_COLOURS) & ({c for c, _ in viz.FRAME_STYLE} | set(viz.STATE_COLOURS))
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    assert len(fig.legends) == 2
    for leg in fig.legends:
        box = leg.get_window_extent(r)
        for a in _panels(fig):
            assert not box.overlaps(a.get_window_extent(r)), a.get_title()
    viz._plt().close(fig)
    fig = viz.plot_shape(m, T[0], angles=True)
    assert len(_panels(fig)) == 5
    viz._plt().close(fig)


def test_colliding_disks_are_marked():
    pytest.importorskip("matplotlib")
    from vnlkit import viz

    m = vnlkit.load("paper-1")
    res = vnlkit.solve(m, [3.0, 0.5])
    hit = vnlkit.colliding_disks(res)
    assert hit  # paper-1 curls into itself under 3 N
    fig = viz.plot_shape(m, [3.0, 0.5])
    xz = fig.axes[1]
    red = [p for p in xz.patches if p.get_edgecolor()[:3] == pytest.approx((0xe4 / 255, 0x1a / 255, 0x1c / 255))]
    assert len(red) == len(hit)
    assert "collide" in fig.legends[0].get_title().get_text()
    viz._plt().close(fig)
    fig = viz.plot_shape("paper-6", [1.0] * 8)
    assert not any(p.get_edgecolor()[:3] == pytest.approx((0xe4 / 255, 0x1a / 255, 0x1c / 255))
                   for p in fig.axes[1].patches) and "collide" not in fig.legends[0].get_title().get_text()
    viz._plt().close(fig)


def test_reproduce_plots_show_every_case_and_the_papers_values(tmp_path, monkeypatch):
    """``reproduce --plots``: one file per manipulator, every Table I case overlaid, Table II's angles as markers
    where the paper printed them (paper-1..3), a note where it did not."""
    pytest.importorskip("matplotlib")
    from vnlkit import viz

    figures = {}
    real = viz.plot_shape

    def spy(m, T, *args, **kwargs):
        fig = real(m, T, *args, **kwargs)
        figures[m] = (np.atleast_2d(T), fig)
        return fig

    monkeypatch.setattr(viz, "plot_shape", spy)
    monkeypatch.setattr(viz._plt(), "close", lambda fig: None)
    paths = viz.reproduce_plots(tmp_path / "figs")
    assert [p.name for p in paths] == [f"paper-{i}.png" for i in range(1, 7)] and all(p.exists() for p in paths)
    for name, (T, fig) in figures.items():
        cases = vnlkit.paper_cases(name)
        np.testing.assert_array_equal(T, [c.tensions for c in cases])
        bars = fig.axes[4]
        marks = [ln for ln in bars.get_lines() if (ln.get_gid() or "").startswith("reference")]
        head = fig.legends[0].get_title().get_text()
        if name in vnlkit.TABLE_II:
            assert len(marks) == 1 and marks[0].get_gid() == f"reference {len(cases) - 1}"
            np.testing.assert_array_equal(marks[0].get_ydata(), vnlkit.TABLE_II[name])
            # vnlkit's bars of that case agree with the paper's markers to 0.05 deg (Table II is printed to 0.01)
            n = vnlkit.load(name).n_joints
            heights = np.array([b.get_height() for b in bars.patches])[(len(cases) - 1) * n:len(cases) * n]
            np.testing.assert_allclose(heights, vnlkit.TABLE_II[name], atol=0.05)
        else:
            assert not marks and "printed no joint angles" in head
