"""Small tests of ``vnlkit._io`` written to kill mutation-testing survivors (scripts/mutation _io).

The newer keys (faces of every kind, tendon friction, stiffness and pretension) were not read or written by
the module's selection: each is read from both forms against hand-converted SI values, written back in the
units its key names and read back exactly (``loads_toml(dumps_toml(m)) == m``), and every error of theirs is
compared whole (file, field path, index).
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit

FACES = """name = "faces"
[[segments]]
joints = 1
lower_face = { ellipse_mm = [6.5, 5.0] }
upper_face = { radius_mm = 7.0 }
[[segments]]
joints = 1
lower_face = { points_mm = [[0, 0], [1, 0.08], [2, 0.32], [5, 2.5]] }
upper_face = { radius_mm = 6.0 }
[[segments.tendon_sets]]
count = 3
friction = 0.15
stiffness_N_per_mm = 2.5
pretension_N = 0.75
"""


def test_faces_friction_stiffness_and_pretension_are_written_exactly():
    m = vnlkit.loads_toml(FACES)
    text = vnlkit.dumps_toml(m)
    assert vnlkit.loads_toml(text) == m
    for line in ["ellipse_mm = [6.5, 5.0]", "radius_mm = 7.0", "points_mm = [[0.0, 0.0], [1.0, 0.08], [2.0, 0.32], "
                 "[5.0, 2.5]]", "friction = 0.15", "stiffness_N_per_mm = 2.5", "pretension_N = 0.75"]:
        assert line in text, line
    back = vnlkit.loads_toml(text)
    np.testing.assert_array_equal(back.tendon_friction, [0.15] * 3)
    np.testing.assert_allclose(back.tendon_stiffnesses, [2500.0] * 3, rtol=1e-15)  # N/mm -> N/m
    np.testing.assert_array_equal(back.tendon_pretensions, [0.75] * 3)


# ---------------------------------------------------------------------------------------------------------------
# The newer keys -- faces, friction, stiffness_N_per_mm, pretension_N -- read from both forms, against SI values
# converted by hand (1 mm = 1e-3 m, 1 N/mm = 1e3 N/m, 1 deg = pi/180 rad; friction and N are not converted).  A
# conversion is one rounding of a multiplication, hence rtol=1e-15 (as test_units.py): a value left in mm, or
# converted twice, is off by 1e3.

EXACT = dict(rtol=1e-15, atol=0)

# explicit form: joint 0 two equal circles (curve_radius_mm), joint 1 an ellipse on a circle, joint 2 a sampled
# profile on a circle; tendon 0 gives all three new keys, tendon 1 none, tendon 2 friction 0 and a pretension
NEW = """name = "new keys"
[[disks]]
length_mm = 11.0
radius_mm = 5.5
[[disks]]
length_mm = 13.0
radius_mm = 4.75
[[disks]]
length_mm = 9.5
radius_mm = 4.5
[[disks]]
length_mm = 10.5
radius_mm = 4.25
[[joints]]
orientation_deg = 30.0
curve_radius_mm = 6.5
[[joints]]
orientation_deg = -120.0
lower_face = { ellipse_mm = [6.5, 5.0] }
upper_face = { radius_mm = 7.25 }
[[joints]]
orientation_deg = 45.0
lower_face = { points_mm = [[0, 0], [1, 0.08], [2, 0.32], [5, 2.5]] }
upper_face = { radius_mm = 8.0 }
[[tendons]]
angle_deg = 100.0
offset_mm = 3.25
end_disk = 3
stiffness_N_per_mm = 2.5
pretension_N = 0.75
friction = 0.15
[[tendons]]
angle_deg = 250.0
offset_mm = 2.5
end_disk = 3
[[tendons]]
angle_deg = 10.0
offset_mm = 3.0
end_disk = 2
friction = 0.0
pretension_N = 1.5
"""


def rep(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def test_explicit_faces_and_tendon_keys_in_si():
    m = vnlkit.loads_toml(NEW)
    (l0, u0), (l1, u1), (l2, u2) = m.faces
    assert isinstance(l0, vnlkit.Circle) and isinstance(u0, vnlkit.Circle)
    np.testing.assert_allclose([l0.radius, u0.radius], [0.0065, 0.0065], **EXACT)  # curve_radius_mm = 6.5
    assert isinstance(l1, vnlkit.Ellipse) and isinstance(u1, vnlkit.Circle)
    np.testing.assert_allclose([l1.a, l1.b, u1.radius], [0.0065, 0.005, 0.00725], **EXACT)  # ellipse_mm, radius_mm
    assert isinstance(l2, vnlkit.Profile) and isinstance(u2, vnlkit.Circle)
    np.testing.assert_allclose(l2.points, [[0, 0], [0.001, 8e-5], [0.002, 3.2e-4], [0.005, 0.0025]], **EXACT)
    np.testing.assert_allclose(u2.radius, 0.008, **EXACT)
    # curve_radii: the equal-circle joint's radius, NaN where the faces differ
    np.testing.assert_allclose(m.curve_radii, [0.0065, np.nan, np.nan], **EXACT)
    np.testing.assert_allclose(m.joint_orientations, np.radians([30.0, -120.0, 45.0]), **EXACT)
    # tendon keys: stiffness 2.5 N/mm = 2500 N/m, NaN where not given; pretension N, 0 where not given;
    # friction as written, 0 where not given
    np.testing.assert_allclose(m.tendon_stiffnesses, [2500.0, np.nan, np.nan], **EXACT)
    np.testing.assert_array_equal(m.tendon_pretensions, [0.75, 0.0, 1.5])
    np.testing.assert_array_equal(m.tendon_friction, [0.15, 0.0, 0.0])
    np.testing.assert_allclose(m.tendon_offsets, [0.00325, 0.0025, 0.003], **EXACT)
    assert m.tendon_end_disks.tolist() == [3, 3, 2]


def test_explicit_new_keys_write_back_in_file_units():
    m = vnlkit.loads_toml(NEW)
    text = vnlkit.dumps_toml(m)
    assert vnlkit.loads_toml(text) == m
    blocks = text.split("\n\n")
    joints = [b for b in blocks if b.startswith("[[joints]]")]
    assert joints[0].splitlines()[1:] == ["orientation_deg = 30.0", "curve_radius_mm = 6.5"]
    assert joints[1].splitlines()[1:] == ["orientation_deg = -120.0", "lower_face = { ellipse_mm = [6.5, 5.0] }",
                                          "upper_face = { radius_mm = 7.25 }"]
    assert joints[2].splitlines()[2:] == ["lower_face = { points_mm = [[0.0, 0.0], [1.0, 0.08], [2.0, 0.32], "
                                          "[5.0, 2.5]] }", "upper_face = { radius_mm = 8.0 }"]
    tendons = [b.strip() for b in blocks if b.startswith("[[tendons]]")]
    # the file's values in the keys' units; a tendon without a stiffness gets no stiffness line (NaN: not given),
    # every tendon gets a pretension and a friction once any tendon has one (0 where the file gave none)
    assert tendons[0].splitlines()[4:] == ["stiffness_N_per_mm = 2.5", "pretension_N = 0.75", "friction = 0.15"]
    assert tendons[1].splitlines()[4:] == ["pretension_N = 0.0", "friction = 0.0"]
    assert tendons[2].splitlines()[4:] == ["pretension_N = 1.5", "friction = 0.0"]


@pytest.mark.parametrize("key, line, attr, expected", [
    ("stiffness", "stiffness_N_per_mm = 0.4", "tendon_stiffnesses", [np.nan, 400.0, np.nan]),  # 0.4 N/mm = 400 N/m
    ("pretension", "pretension_N = 0.4", "tendon_pretensions", [0.0, 0.4, 0.0]),
    ("friction", "friction = 0.4", "tendon_friction", [0.0, 0.4, 0.0]),
], ids=["stiffness", "pretension", "friction"])
def test_one_tendon_key_alone(key, line, attr, expected):
    """Each key given for one tendon only: that key's array (filled as the Manipulator docstring says), the
    other two None."""
    base = NEW.split("[[tendons]]")[0]
    text = (base + "[[tendons]]\nangle_deg = 100.0\noffset_mm = 3.25\nend_disk = 3\n"
            + "[[tendons]]\nangle_deg = 250.0\noffset_mm = 2.5\nend_disk = 3\n" + line + "\n"
            + "[[tendons]]\nangle_deg = 10.0\noffset_mm = 3.0\nend_disk = 3\n")
    m = vnlkit.loads_toml(text)
    np.testing.assert_allclose(getattr(m, attr), expected, **EXACT)
    for other in {"tendon_stiffnesses", "tendon_pretensions", "tendon_friction"} - {attr}:
        assert getattr(m, other) is None, other
    assert vnlkit.loads_toml(vnlkit.dumps_toml(m)) == m
    plain = vnlkit.loads_toml(text.replace(line + "\n", ""))
    assert plain.tendon_stiffnesses is None and plain.tendon_pretensions is None and plain.tendon_friction is None


def test_equal_circle_faces_are_curve_radii():
    """Two equal circles given as faces are the joint of ``curve_radius_mm``: the same manipulator, with
    ``curve_radii``, written back as ``curve_radius_mm``."""
    with_r = ("[[disks]]\nlength_mm = 11.0\nradius_mm = 5.5\n" * 3
              + "[[joints]]\norientation_deg = 0.0\ncurve_radius_mm = 6.5\n"
              + "[[joints]]\norientation_deg = 90.0\ncurve_radius_mm = 7.25\n"
              + "[[tendons]]\nangle_deg = 0.0\noffset_mm = 3.0\nend_disk = 2\n")
    faces = (with_r.replace("curve_radius_mm = 6.5", "lower_face = {radius_mm = 6.5}\nupper_face = {radius_mm = 6.5}")
             .replace("curve_radius_mm = 7.25", "lower_face = {radius_mm = 7.25}\nupper_face = {radius_mm = 7.25}"))
    a, b = vnlkit.loads_toml(with_r), vnlkit.loads_toml(faces)
    assert a == b
    np.testing.assert_allclose(b.curve_radii, [0.0065, 0.00725], **EXACT)
    assert "curve_radius_mm = 7.25" in vnlkit.dumps_toml(b) and "lower_face" not in vnlkit.dumps_toml(b)
    # two unequal circles are not: general faces, no curve radius for that joint
    c = vnlkit.loads_toml(faces.replace("upper_face = {radius_mm = 7.25}", "upper_face = {radius_mm = 7.5}"))
    np.testing.assert_allclose(c.curve_radii, [0.0065, np.nan], **EXACT)
    np.testing.assert_allclose([c.faces[1][0].radius, c.faces[1][1].radius], [0.00725, 0.0075], **EXACT)
    assert "upper_face = { radius_mm = 7.5 }" in vnlkit.dumps_toml(c)
    # every joint two unequal circles: general faces throughout, none of them taken for equal circles
    d = vnlkit.loads_toml(c_text := faces.replace("upper_face = {radius_mm = 7.25}", "upper_face = {radius_mm = 7.5}")
                          .replace("upper_face = {radius_mm = 6.5}", "upper_face = {radius_mm = 6.0}"))
    assert "upper_face = {radius_mm = 6.0}" in c_text
    np.testing.assert_allclose(d.curve_radii, [np.nan, np.nan])
    np.testing.assert_allclose([f.radius for pair in d.faces for f in pair], [0.0065, 0.006, 0.00725, 0.0075], **EXACT)
    assert vnlkit.loads_toml(vnlkit.dumps_toml(d)) == d


# compact form: segment 0 an ellipse on a circle with a set giving the three keys, segment 1 the defaults (circles
# of 6 mm, 3.5 mm offset) with a set giving none
NEW_COMPACT = """name = "new keys, compact"
[base]
length_mm = 7.5
radius_mm = 5.25
[[segments]]
joints = 2
lower_face = { ellipse_mm = [6.5, 5.0] }
upper_face = { radius_mm = 7.25 }
[[segments.tendon_sets]]
count = 2
first_angle_deg = 40.0
offset_mm = 2.75
stiffness_N_per_mm = 1.25
pretension_N = 0.5
friction = 0.2
[[segments]]
joints = 1
[[segments.tendon_sets]]
angles_deg = [70.0]
"""


def test_compact_faces_and_set_keys_in_si():
    m = vnlkit.loads_toml(NEW_COMPACT)
    assert m.n_joints == 3
    for k in (0, 1):  # the segment's faces on each of its joints
        lo, up = m.faces[k]
        assert isinstance(lo, vnlkit.Ellipse) and isinstance(up, vnlkit.Circle)
        np.testing.assert_allclose([lo.a, lo.b, up.radius], [0.0065, 0.005, 0.00725], **EXACT)
    lo, up = m.faces[2]
    assert isinstance(lo, vnlkit.Circle) and isinstance(up, vnlkit.Circle)
    np.testing.assert_allclose([lo.radius, up.radius], [0.006, 0.006], **EXACT)  # the 6-mm default
    np.testing.assert_allclose(m.curve_radii, [np.nan, np.nan, 0.006], **EXACT)
    np.testing.assert_allclose(m.disk_lengths, [0.0075, 0.012, 0.012, 0.012], **EXACT)
    np.testing.assert_allclose(m.disk_radii, [0.00525, 0.005, 0.005, 0.005], **EXACT)
    # tendons by angle from 0: 40 (set 0, knot on disk 2), 70 (set 1, disk 3), 220 (set 0)
    np.testing.assert_allclose(m.tendon_angles, np.radians([40.0, 70.0, 220.0]), rtol=1e-15, atol=1e-15)
    assert m.tendon_end_disks.tolist() == [2, 3, 2]
    np.testing.assert_allclose(m.tendon_offsets, [0.00275, 0.0035, 0.00275], **EXACT)
    np.testing.assert_allclose(m.tendon_stiffnesses, [1250.0, np.nan, 1250.0], **EXACT)  # 1.25 N/mm
    np.testing.assert_array_equal(m.tendon_pretensions, [0.5, 0.0, 0.5])
    np.testing.assert_array_equal(m.tendon_friction, [0.2, 0.0, 0.2])
    assert vnlkit.loads_toml(vnlkit.dumps_toml(m)) == m


def test_compact_equal_circle_faces_are_curve_radii():
    text = "[[segments]]\njoints = 2\ncurve_radius_mm = 6.5\n[[segments.tendon_sets]]\ncount = 2\n"
    faces = rep(text, "curve_radius_mm = 6.5", "lower_face = { radius_mm = 6.5 }\nupper_face = { radius_mm = 6.5 }")
    a, b = vnlkit.loads_toml(text), vnlkit.loads_toml(faces)
    assert a == b
    np.testing.assert_allclose(b.curve_radii, [0.0065, 0.0065], **EXACT)
    assert b.tendon_stiffnesses is None and b.tendon_pretensions is None and b.tendon_friction is None


def test_compact_set_keys_one_at_a_time():
    one = "[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\n"
    m = vnlkit.loads_toml(one + "stiffness_N_per_mm = 0.5\n")
    np.testing.assert_allclose(m.tendon_stiffnesses, [500.0, 500.0], **EXACT)  # 0.5 N/mm = 500 N/m
    assert m.tendon_pretensions is None and m.tendon_friction is None
    m = vnlkit.loads_toml(one + "pretension_N = 0.0\n")  # 0 N is allowed
    np.testing.assert_array_equal(m.tendon_pretensions, [0.0, 0.0])
    assert m.tendon_stiffnesses is None and m.tendon_friction is None
    m = vnlkit.loads_toml(one + "friction = 0.0\n")  # 0 is allowed, and is not "not given"
    np.testing.assert_array_equal(m.tendon_friction, [0.0, 0.0])
    assert m.tendon_stiffnesses is None and m.tendon_pretensions is None


def test_explicit_edge_values_accepted():
    m = vnlkit.loads_toml(rep(rep(NEW, "pretension_N = 0.75", "pretension_N = 0"), "friction = 0.15", "friction = 0"))
    np.testing.assert_array_equal(m.tendon_pretensions, [0.0, 0.0, 1.5])
    np.testing.assert_array_equal(m.tendon_friction, [0.0, 0.0, 0.0])
    m = vnlkit.loads_toml(rep(NEW, "stiffness_N_per_mm = 2.5", "stiffness_N_per_mm = 1"))  # an int: N/mm
    np.testing.assert_allclose(m.tendon_stiffnesses, [1000.0, np.nan, np.nan], **EXACT)


def test_stiffness_not_a_short_decimal_round_trips_exactly():
    """A stiffness from the API (N/m) that is no short decimal in N/mm is written so it reads back exactly.

    1000/7 N/m is one where the plain conversion does not: ``(x * 1e-3) * 1e3 != x`` (computed here)."""
    m = vnlkit.loads_toml(NEW)
    k = np.array([1000.0 / 3.0, 1000.0 / 7.0, np.nan])
    assert (k[1] * 1e-3) * 1e3 != k[1]
    m2 = m.replace(tendon_stiffnesses=k)
    text = vnlkit.dumps_toml(m2)
    back = vnlkit.loads_toml(text)
    np.testing.assert_array_equal(back.tendon_stiffnesses, k)
    line = next(ln for ln in text.splitlines() if ln.startswith("stiffness_N_per_mm"))
    assert abs(float(line.split("=")[1]) - 1.0 / 3.0) < 1e-15  # N/mm in the file


E_ = NEW
C_ = "[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\n"
S_ = "segments[0].tendon_sets[0]"
K_ = "stiffness_N_per_mm = 2.5"
MESSAGES = [
    (rep(E_, K_, "stiffness_N_per_mm = 0"), "tendons[0].stiffness_N_per_mm: must be positive, got 0"),
    (rep(E_, K_, "stiffness_N_per_mm = -2.5"), "tendons[0].stiffness_N_per_mm: must be positive, got -2.5"),
    (rep(E_, K_, "stiffness_N_per_mm = '2.5'"), "tendons[0].stiffness_N_per_mm: expected a number, got '2.5'"),
    (rep(E_, K_, "stiffness_N_per_mm = inf"), "tendons[0].stiffness_N_per_mm: must be finite, got inf"),
    (rep(E_, "pretension_N = 1.5", "pretension_N = -1.5"), "tendons[2].pretension_N: must be >= 0, got -1.5"),
    (rep(E_, "pretension_N = 1.5", "pretension_N = true"), "tendons[2].pretension_N: expected a number, got True"),
    (rep(E_, "friction = 0.0", "friction = -0.5"), "tendons[2].friction: must be >= 0, got -0.5"),
    (rep(E_, "friction = 0.15", "friction = 'x'"), "tendons[0].friction: expected a number, got 'x'"),
    (rep(E_, "friction = 0.15", "friction = nan"), "tendons[0].friction: must be finite, got nan"),
    (rep(E_, "upper_face = { radius_mm = 7.25 }\n", ""),
     "joints[1]: give both `lower_face` and `upper_face` (or `curve_radius_mm` for two equal circles)"),
    (rep(E_, "lower_face = { ellipse_mm = [6.5, 5.0] }\n", ""),
     "joints[1]: give both `lower_face` and `upper_face` (or `curve_radius_mm` for two equal circles)"),
    (rep(E_, "upper_face = { radius_mm = 7.25 }\n", "upper_face = { radius_mm = 7.25 }\ncurve_radius_mm = 6.0\n"),
     "joints[1]: give `curve_radius_mm` or `lower_face`/`upper_face`, not both"),
    (rep(E_, "upper_face = { radius_mm = 8.0 }", "upper_face = { radius = 8.0 }"),
     "joints[2].upper_face: unknown key(s) ['radius'] (expected one of radius_mm, ellipse_mm, points_mm)"),
    (rep(E_, "[1, 0.08]", "[1, -0.08]"),
     "joints[2].lower_face: profile points[1]: depth must be > 0 (a convex face drops away from its apex), "
     "got -0.08 mm"),
    (rep(E_, "joints]]\norientation_deg = 30.0\n", "joints]]\norientation_deg = 30.0\nupper_face = 3\n"),
     "joints[0]: give both `lower_face` and `upper_face` (or `curve_radius_mm` for two equal circles)"),
    (C_.replace("joints = 2\n", "joints = 2\nlower_face = { radius_mm = 6.0 }\n"),
     "segments[0]: give both `lower_face` and `upper_face` (or `curve_radius_mm` for two equal circles)"),
    (C_.replace("joints = 2\n", "joints = 2\nupper_face = { radius_mm = 6.0 }\n"),
     "segments[0]: give both `lower_face` and `upper_face` (or `curve_radius_mm` for two equal circles)"),
    (C_.replace("joints = 2\n", "joints = 2\nlower_face = {radius_mm = 6.0}\nupper_face = {radius_mm = 6.0}\n"
                                "curve_radius_mm = 6.0\n"),
     "segments[0]: give `curve_radius_mm` or `lower_face`/`upper_face`, not both"),
    (C_.replace("joints = 2\n", "joints = 2\nlower_face = { radius_mm = 6.0 }\nupper_face = { ellipse_mm = [6.0] }\n"),
     "segments[0].upper_face.ellipse_mm: expected [a, b] (two numbers), got [6.0]"),
    (C_ + "stiffness_N_per_mm = -1.5\n", f"{S_}.stiffness_N_per_mm: must be positive, got -1.5"),
    (C_ + "stiffness_N_per_mm = 0.0\n", f"{S_}.stiffness_N_per_mm: must be positive, got 0"),
    (C_ + "pretension_N = -1.5\n", f"{S_}.pretension_N: must be >= 0, got -1.5"),
    (C_ + "friction = -1.5\n", f"{S_}.friction: must be >= 0, got -1.5"),
    (C_ + "friction = true\n", f"{S_}.friction: expected a number, got True"),
    (C_.replace("joints = 2", "joints = 10001"), "segments[0].joints: must be <= 10000 (vnlkit's limit), got 10001"),
    (C_.replace("count = 2", "count = 10001"), f"{S_}.count: must be <= 10000 (vnlkit's limit), got 10001"),
]


@pytest.mark.parametrize("text, message", MESSAGES, ids=[m for _, m in MESSAGES])
def test_new_key_messages_whole(text, message):
    """Each bad value of the newer keys: one line, the field path as in the file, what is wrong."""
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.loads_toml(text)
    assert str(info.value) == "<string>: " + message


def test_new_key_messages_name_the_file(tmp_path):
    p = tmp_path / "faces.toml"
    p.write_text(rep(NEW, "upper_face = { radius_mm = 8.0 }", "upper_face = { radius = 8.0 }"))
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load(p)
    assert str(info.value) == (f"{p}: joints[2].upper_face: unknown key(s) ['radius'] (expected one of radius_mm, "
                               "ellipse_mm, points_mm)")
    p.write_text(C_ + "friction = -1.5\n")
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load(p)
    assert str(info.value) == f"{p}: {S_}.friction: must be >= 0, got -1.5"


@pytest.mark.parametrize("text", [NEW, NEW_COMPACT], ids=["explicit", "compact"])
def test_a_density_uses_each_joints_faces(text):
    """``density_kg_m3`` times each disk's volume less its faces (vnlkit.disk_volumes, checked against quadrature in
    test_kill_geometry.py): the file's own faces, not circles of some curve radius."""
    m = vnlkit.loads_toml("density_kg_m3 = 1250.0\n" + text)
    vol = vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, faces=m.faces)  # m^3
    np.testing.assert_allclose(m.masses, 1250.0 * vol, **EXACT)
    circles = vnlkit.disk_volumes(m.disk_lengths, m.disk_radii, curve_radii=np.full(m.n_joints, 0.0065))
    assert np.abs(vol - circles).max() > 1e-10  # the faces matter (an ellipse/profile sags differently)
    assert m.mass_note == "density 1250 kg/m^3 times each disk's volume"


def test_a_set_needs_count_or_angles_and_the_limit_itself_is_allowed():
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.loads_toml("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\noffset_mm = 3.0\n")
    assert str(info.value) == "<string>: segments[0].tendon_sets[0]: missing key `count`"
    # vnlkit's limit (vnlkit._geometry.COUNT_LIMIT = 10000) is allowed; 10001 is not (MESSAGES above); ~0.5 s
    m = vnlkit.loads_toml("[[segments]]\njoints = 1\n[[segments.tendon_sets]]\ncount = 10000\noffset_mm = 1.0\n")
    assert m.n_tendons == 10000


def test_files_are_read_as_utf8_whatever_the_locale(tmp_path, monkeypatch):
    """A UTF-8 file reads in an ASCII locale too (LC_ALL=C without Python's UTF-8 mode, where ``read_text()``
    without an encoding decodes ASCII): the locale's encoding emulated here for ``Path.read_text``, in-process
    (a child process under LC_ALL=C shows the same, but takes ~1 s to import vnlkit)."""
    import pathlib

    p = tmp_path / "name.toml"
    p.write_bytes(b'name = "m\xc3\xa9canisme"\n' + b"[[segments]]\njoints = 1\n[[segments.tendon_sets]]\ncount = 2\n")
    real = pathlib.Path.read_text

    def ascii_locale(self, encoding=None, errors=None):
        return real(self, encoding="ascii" if encoding is None else encoding, errors=errors)

    monkeypatch.setattr(pathlib.Path, "read_text", ascii_locale)
    with pytest.raises(UnicodeDecodeError):
        p.read_text()  # the emulated locale
    assert vnlkit.load(p).name == "m\u00e9canisme"


def test_masses_given_later_are_not_from_the_file():
    """A file without masses, then masses from the API: ``mass_note`` says they were given per disk, not
    "file (mass_g)" (``replace`` keeps the file's mass source, which is empty when the file gave none)."""
    m = vnlkit.loads_toml(NEW)
    assert m.disk_masses is None and m.mass_source == ""
    assert m.replace(disk_masses=[0.001] * 4).mass_note == "given per disk"
    c = vnlkit.loads_toml(NEW_COMPACT)
    assert c.replace(disk_masses=[0.001] * 4).mass_note == "given per disk"
