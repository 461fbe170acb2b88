"""Every unit conversion at the boundary (file keys, CLI flags, JSON keys) against hand-converted SI values.

The rule (docs/conventions.md): the Python API is SI (m, rad, kg, N); files and flags use mm, deg and g
only where the key or flag says so.  Each test writes distinct, non-default values so that a
conversion that is dropped, doubled or applied to the wrong field changes the answer.  Expected values
are the file's numbers converted by hand (1 mm = 1e-3 m, 1 g = 1e-3 kg, 1 deg = pi/180 rad); a
conversion may differ from the exact quotient by one rounding, hence ``rtol=1e-15``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import vnlkit
from vnlkit.cli import main

EXACT = dict(rtol=1e-15, atol=0)  # one rounding of a multiplication by 1e-3 or pi/180

EXPLICIT = """
name = "units"
[[disks]]
length_mm = 11.0
radius_mm = 5.5
mass_g = 1.25
[[disks]]
length_mm = 13.0
radius_mm = 4.75
mass_g = 0.5
[[disks]]
length_mm = 9.5
radius_mm = 4.5
mass_g = 0.75
[[joints]]
orientation_deg = 30.0
curve_radius_mm = 6.5
[[joints]]
orientation_deg = -120.0
curve_radius_mm = 7.25
[[tendons]]
angle_deg = 100.0
offset_mm = 3.25
end_disk = 2
[[tendons]]
angle_deg = 250.0
offset_mm = 2.5
end_disk = 1
[[tendons]]
angle_deg = 10.0
offset_mm = 3.0
end_disk = 2

[loads]
gravity_m_s2 = [0.5, -1.5, -9.75]
tip_force_N = [0.01, 0.02, -0.03]
tip_moment_Nm = [0.0004, -0.0005, 0.0006]

[[loads.point_forces]]
disk = 2
force_N = [0.1, -0.2, 0.3]
point_mm = [1.5, -2.0, 4.0]
"""


def test_explicit_form_every_key_in_si():
    m = vnlkit.loads_toml(EXPLICIT)
    np.testing.assert_allclose(m.disk_lengths, [0.011, 0.013, 0.0095], **EXACT)
    np.testing.assert_allclose(m.disk_radii, [0.0055, 0.00475, 0.0045], **EXACT)
    np.testing.assert_allclose(m.disk_masses, [0.00125, 0.0005, 0.00075], **EXACT)  # g -> kg
    np.testing.assert_allclose(m.masses, [0.00125, 0.0005, 0.00075], **EXACT)
    np.testing.assert_allclose(m.joint_orientations, [math.pi / 6, -2 * math.pi / 3], **EXACT)
    np.testing.assert_allclose(m.curve_radii, [0.0065, 0.00725], **EXACT)
    np.testing.assert_allclose(m.tendon_angles, [100 * math.pi / 180, 250 * math.pi / 180, math.pi / 18], **EXACT)
    np.testing.assert_allclose(m.tendon_offsets, [0.00325, 0.0025, 0.003], **EXACT)
    assert m.straight_length == pytest.approx(0.0335, rel=1e-15)


def test_loads_table_every_key_in_si():
    L = vnlkit.loads_toml(EXPLICIT).loads
    assert L.gravity == (0.5, -1.5, -9.75)  # m/s^2, no conversion
    assert L.tip_force == (0.01, 0.02, -0.03)  # N
    assert L.tip_moment == (0.0004, -0.0005, 0.0006)  # N m
    (p,) = L.point_forces
    assert p.disk == 2 and p.force == (0.1, -0.2, 0.3)
    np.testing.assert_allclose(p.point, [0.0015, -0.002, 0.004], **EXACT)  # point_mm -> m


def test_the_point_force_acts_at_the_converted_point():
    """The file's point force moves the manipulator exactly as the same force at the SI point does."""
    m = vnlkit.loads_toml(EXPLICIT)
    T = np.array([1.0, 1.5, 2.0])
    api = vnlkit.Loads(point_forces=[vnlkit.PointForce(disk=2, force=(0.1, -0.2, 0.3), point=(0.0015, -0.002, 0.004))])
    fl = vnlkit.Loads(point_forces=m.loads.point_forces)
    np.testing.assert_allclose(vnlkit.solve(m, T, loads=fl).joint_angles,
                               vnlkit.solve(m, T, loads=api).joint_angles, rtol=0, atol=1e-14)


def test_density_in_kg_per_m3():
    text = EXPLICIT.replace("mass_g = 1.25\n", "").replace("mass_g = 0.5\n", "").replace("mass_g = 0.75\n", "")
    m = vnlkit.loads_toml('density_kg_m3 = 2000.0\n' + text)
    vol = vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, m.curve_radii)  # m^3
    np.testing.assert_allclose(m.masses, 2000.0 * vol, **EXACT)
    assert 1e-7 < vol.min() < vol.max() < 1e-6  # ~0.5-0.9 cm^3 disks: m^3, not mm^3


COMPACT = """
name = "compact-units"
[base]
length_mm = 7.5
radius_mm = 5.25
mass_g = 2.5
[[segments]]
joints = 2
disk_length_mm = 10.5
disk_radius_mm = 4.75
curve_radius_mm = 6.25
orientations_deg = [15.0, 105.0]
disk_mass_g = 0.625
[[segments.tendon_sets]]
count = 2
first_angle_deg = 40.0
offset_mm = 2.75
[[segments.tendon_sets]]
angles_deg = [70.0]
offset_mm = 3.25
"""


def test_compact_form_every_key_in_si():
    m = vnlkit.loads_toml(COMPACT)
    np.testing.assert_allclose(m.disk_lengths, [0.0075, 0.0105, 0.0105], **EXACT)
    np.testing.assert_allclose(m.disk_radii, [0.00525, 0.00475, 0.00475], **EXACT)
    np.testing.assert_allclose(m.disk_masses, [0.0025, 0.000625, 0.000625], **EXACT)  # base mass_g, disk_mass_g
    np.testing.assert_allclose(m.curve_radii, [0.00625, 0.00625], **EXACT)
    np.testing.assert_allclose(m.joint_orientations, np.radians([15.0, 105.0]), **EXACT)
    # sorted by angle from 0: 40 (set 0), 70 (set 1), 220 (set 0)
    np.testing.assert_allclose(m.tendon_angles, np.radians([40.0, 70.0, 220.0]), rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(m.tendon_offsets, [0.00275, 0.00325, 0.00275], **EXACT)


def test_compact_form_defaults_are_the_papers_disks():
    """Defaults, in SI: L = 12 mm, c = 5 mm, r = 6 mm, d = 3.5 mm, theta = 0, first angle 0 (the paper's
    Section IV disks, as in every built-in file)."""
    m = vnlkit.loads_toml("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\n")
    np.testing.assert_allclose(m.disk_lengths, [0.012] * 3, **EXACT)
    np.testing.assert_allclose(m.disk_radii, [0.005] * 3, **EXACT)
    np.testing.assert_allclose(m.curve_radii, [0.006] * 2, **EXACT)
    np.testing.assert_allclose(m.tendon_offsets, [0.0035] * 2, **EXACT)
    np.testing.assert_allclose(m.tendon_angles, [0.0, math.pi], **EXACT)
    np.testing.assert_allclose(m.joint_orientations, [0.0, 0.0], atol=0)
    assert m.disk_masses is None


def test_the_writer_writes_mm_deg_and_g():
    m = vnlkit.loads_toml(EXPLICIT)
    text = vnlkit.dumps_toml(m)
    for line in ["length_mm = 11.0", "radius_mm = 4.75", "mass_g = 1.25", "mass_g = 0.5", "orientation_deg = 30.0",
                 "orientation_deg = -120.0", "curve_radius_mm = 7.25", "angle_deg = 250.0", "offset_mm = 3.25",
                 "gravity_m_s2 = [0.5, -1.5, -9.75]", "tip_force_N = [0.01, 0.02, -0.03]",
                 "tip_moment_Nm = [0.0004, -0.0005, 0.0006]", "force_N = [0.1, -0.2, 0.3]"]:
        assert line in text, line
    point = next(ln for ln in text.splitlines() if ln.startswith("point_mm"))
    np.testing.assert_allclose(json.loads(point.split("=", 1)[1]), [1.5, -2.0, 4.0], rtol=1e-15)
    assert vnlkit.loads_toml(text) == m


# ---------------------------------------------------------------- CLI flags and JSON keys
def _json(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_solve_json_units(capsys):
    T = [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]
    d = _json(capsys, "solve", "paper-4", "--tensions", ",".join(map(str, T)), "--json")
    ref = vnlkit.solve("paper-4", T)
    np.testing.assert_allclose(d["joint_angles_deg"], np.asarray(d["joint_angles_rad"]) * 180 / np.pi, rtol=1e-15)
    np.testing.assert_allclose(d["joint_angles_rad"], ref.joint_angles, atol=1e-13)
    np.testing.assert_allclose(d["tip_position_mm"], ref.tip_pose[:3, 3] * 1000, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(d["tip_pose_m"])[:3, 3], ref.tip_pose[:3, 3], rtol=1e-13)  # metres
    np.testing.assert_allclose(d["tendon_length_changes_mm"], ref.tendon_length_changes * 1000, rtol=1e-12)
    # README's worked example, 3 decimals: tip at (20.455, -25.425, 101.011) mm
    np.testing.assert_allclose(d["tip_position_mm"], [20.455, -25.425, 101.011], atol=5e-4)


def test_load_flags_are_si(capsys):
    d = _json(capsys, "solve", "paper-2", "--tensions", "1,1,1,1", "--gravity", "0,-9.81,0", "--tip-force",
              "0.01,0,0", "--tip-moment", "0,0.001,0", "--json")
    assert d["loads"] == {"gravity_m_s2": [0, -9.81, 0], "tip_force_N": [0.01, 0, 0], "tip_moment_Nm": [0, 0.001, 0]}
    ref = vnlkit.solve("paper-2", [1, 1, 1, 1], loads=vnlkit.Loads(gravity=(0, -9.81, 0), tip_force=(0.01, 0, 0),
                                                                     tip_moment=(0, 0.001, 0)))
    np.testing.assert_allclose(d["joint_angles_rad"], ref.joint_angles, atol=1e-13)


def test_show_json_units(capsys, tmp_path):
    m = vnlkit.loads_toml(EXPLICIT)
    p = tmp_path / "units.toml"
    p.write_text(EXPLICIT)
    d = _json(capsys, "show", str(p), "--json")
    assert d["straight_length_mm"] == pytest.approx(33.5, rel=1e-15)
    assert [x["length_mm"] for x in d["disks"]] == pytest.approx([11.0, 13.0, 9.5], rel=1e-15)
    assert [x["radius_mm"] for x in d["disks"]] == pytest.approx([5.5, 4.75, 4.5], rel=1e-15)
    assert [x["mass_g"] for x in d["disks"]] == pytest.approx([1.25, 0.5, 0.75], rel=1e-15)
    assert [x["orientation_deg"] for x in d["joints"]] == pytest.approx([30.0, -120.0], rel=1e-15)
    assert [x["curve_radius_mm"] for x in d["joints"]] == pytest.approx([6.5, 7.25], rel=1e-15)
    assert [x["contact_range_deg"] for x in d["joints"]] == pytest.approx(np.degrees(m.contact_range), rel=1e-15)
    assert [x["angle_deg"] for x in d["tendons"]] == pytest.approx([100.0, 250.0, 10.0], rel=1e-15)
    assert [x["offset_mm"] for x in d["tendons"]] == pytest.approx([3.25, 2.5, 3.0], rel=1e-15)


def test_inverse_tip_mm_is_millimetres(capsys):
    """--tip-mm 30,-30,100 is the API's position (0.03, -0.03, 0.1) m; the reached tip is printed in mm."""
    d = _json(capsys, "inverse", "paper-6", "--tip-mm", "30,-30,100", "--json")
    sol = vnlkit.tensions_for_tip("paper-6", [0.03, -0.03, 0.1], min_tension=0.1)
    np.testing.assert_allclose(d["tensions_N"], sol.tensions, rtol=1e-12)
    np.testing.assert_allclose(d["tip_position_mm"], [30.0, -30.0, 100.0], atol=1e-6)  # position_tol 1e-7 m = 1e-4 mm
    assert d["position_error_mm"] == pytest.approx(sol.position_error * 1e3, rel=1e-9, abs=1e-12)
    assert d["reachable"] is True


def test_inverse_angles_deg_and_rpy_deg_are_degrees(capsys):
    d = _json(capsys, "inverse", "paper-1", "--angles-deg=" + ",".join(["-20"] * 9), "--min-tension", "0.5", "--json")
    T = vnlkit.tensions_for_angles("paper-1", np.full(9, -math.pi / 9), min_tension=0.5)
    np.testing.assert_allclose(d["tensions_N"], T, rtol=1e-12)
    np.testing.assert_allclose(d["joint_angles_deg"], -20.0, atol=1e-9)
    # a pose paper-6 reaches (Table I case 3), asked for as position (mm) and roll-pitch-yaw (deg)
    from scipy.spatial.transform import Rotation

    pose = vnlkit.solve("paper-6", [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]).tip_pose
    rpy = Rotation.from_matrix(pose[:3, :3]).as_euler("xyz", degrees=True)
    d = _json(capsys, "inverse", "paper-6", "--tip-mm", ",".join(repr(float(v)) for v in pose[:3, 3] * 1e3),
              "--rpy-deg", ",".join(repr(float(v)) for v in rpy), "--json")
    assert d["reachable"] is True and d["orientation_error_deg"] < 1e-4
    np.testing.assert_allclose(np.asarray(d["tip_pose_m"])[:3, :3], pose[:3, :3], atol=1e-6)


def test_cad_hole_mm_is_millimetres(tmp_path, capsys, monkeypatch):
    """--hole-mm 0.8 reaches write_disks as 0.0008 m (the writer itself is tested in test_viz.py)."""
    import vnlkit.cad

    seen = {}

    def fake(m, out, hole_diameter):
        seen["d"] = hole_diameter
        return []

    monkeypatch.setattr(vnlkit.cad, "write_disks", fake)
    assert main(["cad", "paper-1", "-o", str(tmp_path), "--hole-mm", "0.8"]) == 0
    capsys.readouterr()
    assert seen["d"] == pytest.approx(0.0008, rel=1e-15)
