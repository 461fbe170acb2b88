"""Figures, display meshes and printable disks: files written, non-trivial, and geometrically right."""

from __future__ import annotations

import json

import numpy as np
import pytest

import vnlkit
from vnlkit import _mesh
from vnlkit.cli import main

from conftest import random_manipulator

trimesh = pytest.importorskip("trimesh")


@pytest.mark.parametrize("seed", range(4))
def test_display_mesh_is_closed_and_has_the_disk_volume(seed):
    m = random_manipulator(np.random.default_rng(seed))
    V = vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, m.curve_radii)
    for i in range(m.n_disks):
        v, f = _mesh.disk_mesh(m, i, around=256, rings=64)
        t = trimesh.Trimesh(v, f, process=True)
        assert t.is_watertight and t.is_winding_consistent and t.volume > 0
        assert t.volume == pytest.approx(V[i], rel=5e-3)  # polygonal faces; steep where r < c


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
