"""The TOML file format: explicit and compact forms, exact round trips, and a corpus of bad files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

import vnlkit

from conftest import manipulators

EXPLICIT = """
name = "example"
[[disks]]
length_mm = 12.0
radius_mm = 5.0
[[disks]]
length_mm = 12.0
radius_mm = 5.0
[[disks]]
length_mm = 10.0
radius_mm = 4.5
[[joints]]
orientation_deg = 0.0
curve_radius_mm = 6.0
[[joints]]
orientation_deg = 90.0
curve_radius_mm = 7.0
[[tendons]]
angle_deg = 90.0
offset_mm = 3.5
end_disk = 2
[[tendons]]
angle_deg = 270.0
offset_mm = 3.5
end_disk = 1
[[tendons]]
angle_deg = 0.0
offset_mm = 3.0
end_disk = 2
"""


def test_explicit_form_in_si():
    # expected values: EXPLICIT's numbers converted by hand (mm -> m, deg -> rad); see also test_units.py
    m = vnlkit.loads_toml(EXPLICIT)
    assert m.name == "example"
    np.testing.assert_allclose(m.disk_lengths, [0.012, 0.012, 0.010])
    np.testing.assert_allclose(m.disk_radii, [0.005, 0.005, 0.0045])
    np.testing.assert_allclose(m.joint_orientations, [0, np.pi / 2])
    np.testing.assert_allclose(m.curve_radii, [0.006, 0.007])
    np.testing.assert_allclose(m.tendon_angles, np.radians([90, 270, 0]))
    assert m.tendon_end_disks.tolist() == [2, 1, 2]
    assert m.crossing.tolist() == [[True, True], [True, False], [True, True]]


def test_load_save_load_is_identical(tmp_path):
    m = vnlkit.loads_toml(EXPLICIT)
    p = tmp_path / "m.toml"
    vnlkit.save(m, p)
    again = vnlkit.load(p)
    assert again == m
    vnlkit.save(again, tmp_path / "m2.toml")
    assert (tmp_path / "m2.toml").read_text() == p.read_text()


@pytest.mark.parametrize("name", vnlkit.builtin_names())
def test_builtins_round_trip_through_the_explicit_form(name, tmp_path):
    m = vnlkit.load(name)
    text = vnlkit.dumps_toml(m)
    assert "[[disks]]" in text and "[[segments]]" not in text
    assert vnlkit.loads_toml(text) == m
    assert "length_mm = 12.0" in text and "offset_mm = 3.5" in text  # short decimals where exact


@given(manipulators())
def test_random_manipulators_round_trip(m):
    """A file's values come back exactly; an API value not representable as mm/deg moves by <= 1 ulp once."""
    first = vnlkit.loads_toml(vnlkit.dumps_toml(m))
    for a in ("disk_lengths", "disk_radii", "joint_orientations", "curve_radii", "tendon_angles", "tendon_offsets"):
        np.testing.assert_allclose(getattr(first, a), getattr(m, a), rtol=3e-16, atol=0)
    assert vnlkit.loads_toml(vnlkit.dumps_toml(first)) == first


def test_round_trip_with_masses_and_loads(tmp_path):
    m = vnlkit.load("paper-1").replace(disk_masses=np.full(10, 0.0011),
                                       loads=vnlkit.Loads(gravity=(0, 0, -9.81), tip_force=(0.1, 0, 0)))
    vnlkit.save(m, tmp_path / "x.toml")
    assert vnlkit.load(tmp_path / "x.toml") == m


def test_compact_form_matches_explicit():
    compact = """
name = "two-seg"
[base]
length_mm = 8.0
[[segments]]
joints = 2
orientations_deg = [0.0, 90.0]
[[segments.tendon_sets]]
count = 4
offset_mm = 3.0
[[segments]]
joints = 3
disk_length_mm = 10.0
curve_radius_mm = 7.0
orientations_deg = [45.0]
[[segments.tendon_sets]]
angles_deg = [30.0, 210.0]
"""
    m = vnlkit.loads_toml(compact)
    np.testing.assert_allclose(m.disk_lengths, [0.008, 0.012, 0.012, 0.010, 0.010, 0.010])
    np.testing.assert_allclose(np.degrees(m.joint_orientations), [0, 90, 45, 45, 45])
    np.testing.assert_allclose(m.curve_radii, [0.006, 0.006, 0.007, 0.007, 0.007])
    # tendons sorted by angle from 0: 0(set 1), 30(set 2), 90, 180, 210, 270
    np.testing.assert_allclose(np.degrees(m.tendon_angles), [0, 30, 90, 180, 210, 270], atol=1e-12)
    assert m.tendon_end_disks.tolist() == [2, 5, 2, 2, 5, 2]
    np.testing.assert_allclose(m.tendon_offsets, [0.003, 0.0035, 0.003, 0.003, 0.0035, 0.003])
    assert vnlkit.loads_toml(vnlkit.dumps_toml(m)) == m


def test_paper_geometry():
    # the paper's Section IV and Table I: joint orientations, 45/60-deg hole spacing, d = 3.5 mm, r = 6 mm,
    # c = 5 mm, L = 12 mm, knots on disks 4/8 (paper-4, 5) and 6/9 (paper-6)
    m4 = vnlkit.load("paper-4")
    np.testing.assert_allclose(np.degrees(m4.joint_orientations), [0, 90, 0, 90, 45, 135, 45, 135])
    np.testing.assert_allclose(np.degrees(m4.tendon_angles), np.arange(0, 360, 45), atol=1e-12)
    assert m4.tendon_end_disks.tolist() == [4, 8] * 4
    m5 = vnlkit.load("paper-5")
    np.testing.assert_allclose(np.degrees(m5.tendon_angles), np.arange(0, 360, 60), atol=1e-12)
    assert m5.tendon_end_disks.tolist() == [4, 8] * 3
    m6 = vnlkit.load("paper-6")
    np.testing.assert_allclose(np.degrees(m6.joint_orientations), [0, 90, 0, 45, 135, 45, 0, 90, 0])
    assert m6.tendon_end_disks.tolist() == [9, 6] * 4
    for name in vnlkit.builtin_names():
        m = vnlkit.load(name)
        assert (m.disk_lengths == 0.012).all() and (m.curve_radii == 0.006).all()
        assert (m.tendon_offsets == 0.0035).all() and (m.disk_radii == 0.005).all()


def _mutate(text, old, new):
    assert old in text
    return text.replace(old, new, 1)


BAD = [
    # (file text, pieces the one-line message must contain)
    ("name = 'x'\n[[disks]\n", ["not valid TOML"]),
    ("", ["no manipulator"]),
    (_mutate(EXPLICIT, "radius_mm = 5.0", "radius_mn = 5.0"), ["disks[0].radius_mn", "unknown key"]),
    (_mutate(EXPLICIT, "length_mm = 10.0", "length_mm = -1.0"), ["disks[2].length_mm", "positive"]),
    (_mutate(EXPLICIT, "length_mm = 10.0", "length_mm = nan"), ["disks[2].length_mm", "finite"]),
    (_mutate(EXPLICIT, "length_mm = 10.0", 'length_mm = "ten"'), ["disks[2].length_mm", "expected a number"]),
    (_mutate(EXPLICIT, "curve_radius_mm = 7.0", "curve_radius_mm = 0.0"), ["joints[1].curve_radius_mm"]),
    (_mutate(EXPLICIT, "end_disk = 1", "end_disk = 3"), ["tendons[1].end_disk", "1..2"]),
    (_mutate(EXPLICIT, "end_disk = 1", "end_disk = 0"), ["tendons[1].end_disk", ">= 1"]),
    (_mutate(EXPLICIT, "end_disk = 1", "end_disk = 1.5"), ["tendons[1].end_disk", "whole number"]),
    (_mutate(EXPLICIT, "offset_mm = 3.0", "offset_mm = 4.6"), ["tendons[2]", "outside disks[2]"]),
    (_mutate(EXPLICIT, "offset_mm = 3.0", "offset_mm = 6.5"), ["tendons[2]", "outside disks[0]"]),
    (_mutate(EXPLICIT.replace("radius_mm = 5.0", "radius_mm = 9.0").replace("radius_mm = 4.5", "radius_mm = 9.0"),
             "offset_mm = 3.0", "offset_mm = 6.5"), ["tendons[2]", "off the curved face of joints[1]"]),
    (_mutate(EXPLICIT, "[[joints]]\norientation_deg = 0.0\ncurve_radius_mm = 6.0\n", ""),
     ["joints", "3 [[disks]] need 2 [[joints]], got 1"]),
    (_mutate(EXPLICIT, "orientation_deg = 90.0\n", ""), ["joints[1]", "missing key `orientation_deg`"]),
    (_mutate(EXPLICIT, 'name = "example"', 'name = "example"\ncolour = "red"'), ["colour", "unknown key"]),
    (EXPLICIT.replace("end_disk = 2", "end_disk = 1"), ["joints[2]", "no tendon crosses it"]),
    ("[[segments]]\njoints = 0\n[[segments.tendon_sets]]\ncount = 2\n", ["segments[0].joints", ">= 1"]),
    ("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\nspacing = 3\n",
     ["segments[0].tendon_sets[0].spacing", "unknown key"]),
    ("[[segments]]\njoints = 2\n", ["segments[0]", "missing key `tendon_sets`"]),
    ("[[segments]]\njoints = 2\norientations_deg = []\n[[segments.tendon_sets]]\ncount = 2\n",
     ["segments[0].orientations_deg", "non-empty"]),
    ("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\n[loads]\ngravity_m_s2 = [0, 0]\n",
     ["loads.gravity_m_s2", "3 numbers"]),
    ("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\nangles_deg = [1.0]\n",
     ["segments[0].tendon_sets[0]", "not both"]),
    (EXPLICIT + "[[segments]]\njoints = 1\n", ["mixes the explicit form"]),
    (EXPLICIT + "[loads]\npoint_forces = 3\n", ["loads.point_forces", "expected"]),
    (EXPLICIT + "[loads]\ntip_force_N = [0, 0, true]\n", ["loads.tip_force_N[2]", "finite number"]),
    (EXPLICIT + "[loads]\n[[loads.point_forces]]\ndisk = 1\nforce_N = [0, 0, 1]\n", ["point_forces[0]", "point_mm"]),
    (_mutate(EXPLICIT, "length_mm = 12.0\nradius_mm = 5.0", "length_mm = 12.0\nradius_mm = 5.0\nmass_g = 1.0"),
     ["disks[1]", "mass_g"]),
]


@pytest.mark.parametrize("text, pieces", BAD)
def test_malformed_files_name_file_field_and_index(tmp_path, text, pieces):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load(p)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(p) + ": ")
    for piece in pieces:
        assert piece in msg


def test_missing_file_and_unknown_builtin():
    with pytest.raises(vnlkit.FileFormatError, match="no such file.*paper-1"):
        vnlkit.load("paper-7")
    with pytest.raises(vnlkit.FileFormatError, match="no such file"):
        vnlkit.load("/nonexistent/m.toml")


def test_geometry_errors_from_the_api_name_the_item():
    base = dict(disk_lengths=[0.01, 0.01, 0.01], disk_radii=[0.005] * 3, joint_orientations=[0, 0],
                curve_radii=[0.006, 0.006], tendon_angles=[0.0], tendon_offsets=[0.003], tendon_end_disks=[2])
    vnlkit.Manipulator(**base)
    cases = [
        (dict(disk_radii=[0.005] * 2), "got 3 disk lengths but 2 disk radii"),
        (dict(curve_radii=[0.006, -0.006]), r"joints\[1\]: must be positive"),
        (dict(tendon_offsets=[0.0055]), r"tendons\[0\]: offset 5.5 mm puts the hole outside disks\[0\]"),
        (dict(tendon_end_disks=[1]), r"joints\[2\]: no tendon crosses it"),
        (dict(tendon_end_disks=[3]), r"tendons\[0\]: end disk must be in 1..2, got 3"),
        (dict(joint_orientations=[0.0]), "3 disks need 2 joints"),
        (dict(tendon_angles=[np.inf]), r"tendons\[0\]: angle must be finite"),
    ]
    for change, pattern in cases:
        with pytest.raises(vnlkit.GeometryError, match=pattern):
            vnlkit.Manipulator(**{**base, **change})
    m = vnlkit.Manipulator(**base)
    with pytest.raises(ValueError):  # immutable arrays
        m.disk_lengths[0] = 1.0


def test_a_disk_thinner_than_its_faces_at_a_hole_warns_but_solves(tmp_path):
    text = _mutate(EXPLICIT, "length_mm = 10.0", "length_mm = 0.5")
    with pytest.warns(vnlkit.GeometryWarning, match=r"disks\[2\]: length 0.5 mm is shorter than its faces' drop"):
        m = vnlkit.loads_toml(text)
    assert vnlkit.solve(m, [1.0, 2.0, 1.0]).valid
    assert any("cannot be printed" in n for n in m.geometry_notes())
