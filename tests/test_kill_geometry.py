"""Mutation survivors of ``vnlkit._geometry`` (scripts/mutation), each killed by a small check.

Expected values: disk volumes against an independent adaptive quadrature (scipy's QUADPACK ``quad`` of
``2 sqrt(c^2 - y^2) h(y)`` over ``-c .. c``, split where the face ends), not vnlkit's substituted
Gauss-Legendre; validation messages are the module's own wording, the bad inputs converted by hand
(m -> mm, rad -> deg, kg -> g).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import quad

import vnlkit
from vnlkit._faces import Circle, Ellipse, Profile
from vnlkit._geometry import contact_range_bound, disk_volumes


def _removed(face, c):
    """Volume a face takes out of a disk of radius c: the integral of its depth over the disk's cross-section."""
    hw = min(face.half_width, c)
    pts = [p[0] for p in face.points[1:-1] if p[0] < hw] if isinstance(face, Profile) else []
    edges = [0.0, *pts, hw] + ([c] if hw < c else [])
    f = lambda y: 2 * math.sqrt(max(c * c - y * y, 0.0)) * float(face.depth(y))  # noqa: E731
    return 2 * sum(quad(f, a, b, epsabs=0, epsrel=1e-13, limit=200)[0] for a, b in zip(edges[:-1], edges[1:]))


def _profile(a, b, n, y_end):  # points sampled from an ellipse (tests/test_faces.py's _ellipse_points)
    y = np.linspace(0.0, y_end, n)
    return Profile(tuple(zip(y, b * (1 - np.sqrt(1 - (y / a) ** 2)))))


FACES = {
    "circle wider than the disk": Circle(0.006),
    "circle narrower than the disk (a shoulder)": Circle(0.004),
    "ellipse": Ellipse(0.007, 0.004),
    "ellipse narrower than the disk": Ellipse(0.0042, 0.003),
    "profile": _profile(0.008, 0.005, 7, 0.0052),
    "profile narrower than the disk": _profile(0.006, 0.004, 6, 0.0045),
}


@pytest.mark.parametrize("name", list(FACES))
def test_disk_volumes_against_quadrature(name):
    """The volume the faces take out of each disk (a cylinder's less the result), to 1e-13 relative: measured
    agreement 4e-15 (ellipse), 2e-16 (profile); a profile integrated without splitting at one of its knots is
    off by 3e-12 or more."""
    face, other = FACES[name], Circle(0.0055)
    L, c = np.array([0.011, 0.012, 0.013]), np.array([0.005, 0.0048, 0.0052])
    removed = np.pi * c ** 2 * L - disk_volumes(L, c, faces=[(face, other), (other, face)])
    expect = [_removed(face, c[0]), 2 * _removed(other, c[1]), _removed(face, c[2])]
    np.testing.assert_allclose(removed, expect, rtol=1e-13, atol=0)


def test_disk_volumes_from_curve_radii_are_circles():
    L, c, r = np.array([0.012, 0.010]), np.array([0.005, 0.006]), [0.0045]
    removed = np.pi * c ** 2 * L - disk_volumes(L, c, curve_radii=r)
    np.testing.assert_allclose(removed, [_removed(Circle(r[0]), c[0]), _removed(Circle(r[0]), c[1])], rtol=1e-13, atol=0)


def test_contact_range_bound():
    # 2 asin(min(1, c / r)): 2 asin(5/6) = 112.885 deg; c >= r: 180 deg (the face is a half-cylinder)
    np.testing.assert_allclose(np.degrees(contact_range_bound([0.006, 0.004, 0.005], 0.005)),
                               [2 * math.degrees(math.asin(5 / 6)), 180.0, 180.0], rtol=1e-15)


def _p1(**changes):
    return vnlkit.load("paper-1").replace(**changes)  # 10 disks of 12 mm x 5 mm, r = 6 mm, tendons at 90/270 deg, 3.5 mm


def _one(**changes):
    """One joint (two disks of 12 mm x 5 mm), two tendons at 90 / 270 deg, 3.5 mm: cheap to build with any faces."""
    kw = dict(disk_lengths=[0.012, 0.012], disk_radii=[0.005, 0.005], joint_orientations=[0.0], curve_radii=[0.006],
              tendon_angles=[np.pi / 2, 3 * np.pi / 2], tendon_offsets=[0.0035, 0.0035], tendon_end_disks=[1, 1])
    kw.update(changes)
    if "faces" in changes:
        kw.setdefault("curve_radii", None)
        kw["curve_radii"] = changes.get("curve_radii")
    return vnlkit.Manipulator(**kw)


L10, C10, R9 = [0.012] * 10, [0.005] * 10, [0.006] * 9


def _with(values, i, v):
    out = list(values)
    out[i] = v
    return out


BAD = [  # (builder, changes, the whole message)
    (_p1, dict(disk_lengths=[L10]), "Expected `disk_lengths` to be one-dimensional, got shape (1, 10)"),
    (_p1, dict(tendon_offsets="abc"), "Expected `tendon_offsets` to be real numbers, got str 'abc'"),
    (_p1, dict(tendon_end_disks=[[9, 9]]), "Expected `tendon_end_disks` to be one-dimensional, got shape (1, 2)"),
    (_p1, dict(tendon_end_disks=[9, 8.5]), "`tendon_end_disks` must be whole disk numbers, got [9.0, 8.5]"),
    (_p1, dict(tendon_end_disks=[9, np.inf]), "`tendon_end_disks` must be whole disk numbers, got [9.0, inf]"),
    (_p1, dict(disk_masses=[0.001] * 9), "Expected `disk_masses` to have shape (10,) (one per disk), got (9,)"),
    (_p1, dict(tendon_stiffnesses=[1e3] * 3), "Expected `tendon_stiffnesses` to have shape (2,) (one per tendon), got (3,)"),
    (_p1, dict(tendon_pretensions=[1.0]), "Expected `tendon_pretensions` to have shape (2,) (one per tendon), got (1,)"),
    (_p1, dict(tendon_friction=[0.1] * 3), "Expected `tendon_friction` to have shape (2,) (one per tendon), got (3,)"),
    (_p1, dict(tendon_friction=[0.1, -0.1]), "tendons[1]: friction must be non-negative and finite, got -0.1"),
    (_p1, dict(tendon_friction=[np.inf, 0.1]), "tendons[0]: friction must be non-negative and finite, got inf"),
    (_p1, dict(curve_radii=None), "give `curve_radii` (circular faces) or `faces` (per joint, (lower, upper))"),
    (_p1, dict(curve_radii=[R9]), "Expected `curve_radii` to be one-dimensional, got shape (1, 9)"),
    (_p1, dict(curve_radii=_with(R9, 2, -0.001)), "joints[2]: must be positive and finite, got curve radius -1 mm"),
    (_p1, dict(curve_radii=_with(R9, 2, np.nan)), "joints[2]: must be positive and finite, got nan"),
    (_p1, dict(curve_radii=_with(R9, 2, 20.0)),
     "joints[2]: curve radius 20000 mm is outside vnlkit's range 1e-06 mm .. 10000 mm"),
    (_p1, dict(faces=[(Circle(0.006),)] * 9),
     "joints[1]: faces must be a pair (lower, upper) of vnlkit faces, got (Circle(radius=0.006),)"),
    (_p1, dict(faces=[(Circle(0.006), 0.006)] * 9),
     "joints[1]: faces must be a pair (lower, upper) of vnlkit faces, got (Circle(radius=0.006), 0.006)"),
    (_p1, dict(faces=[(Circle(0.006), Circle(0.006))] * 9, curve_radii=_with(R9, 8, 0.007)),
     "give either `curve_radii` or `faces`, not both (they disagree)"),
    (_p1, dict(faces=[(Circle(0.006), Circle(0.006))] * 9, curve_radii=R9[:8]),
     "give either `curve_radii` or `faces`, not both (they disagree)"),
    (_one, dict(disk_lengths=[0.012], disk_radii=[0.005], joint_orientations=[], curve_radii=[]),
     "a manipulator needs at least 2 disks (the base and one more), got 1"),
    (_one, dict(tendon_angles=np.zeros(10001), tendon_offsets=np.full(10001, 0.001), tendon_end_disks=np.ones(10001)),
     "a manipulator may have at most 10000 joints and 10000 tendons, got 1 and 10001"),
    (_p1, dict(disk_radii=C10[:9]), "got 10 disk lengths but 9 disk radii"),
    (_p1, dict(joint_orientations=[0.0] * 8), "10 disks need 9 joints, got 8 joint orientations"),
    (_p1, dict(curve_radii=R9[:8]), "10 disks need 9 joints, got 8 curve radii / face pairs"),
    (_p1, dict(tendon_angles=[], tendon_offsets=[], tendon_end_disks=[]), "a manipulator needs at least one tendon"),
    (_p1, dict(tendon_offsets=[0.0035]), "got 2 tendon angles, 1 offsets and 2 end disks; they must match"),
    (_p1, dict(tendon_end_disks=[9]), "got 2 tendon angles, 2 offsets and 1 end disks; they must match"),
    (_p1, dict(disk_lengths=_with(L10, 3, -0.001)), "disks[3]: must be positive and finite, got length -1 mm"),
    (_p1, dict(disk_lengths=_with(L10, 3, np.inf)), "disks[3]: must be positive and finite, got inf"),
    (_p1, dict(disk_lengths=_with(L10, 3, 20.0)), "disks[3]: length 20000 mm is outside vnlkit's range 1e-06 mm .. 10000 mm"),
    (_p1, dict(disk_radii=_with(C10, 0, 0.0)), "disks[0]: must be positive and finite, got radius 0 mm"),
    (_p1, dict(disk_radii=_with(C10, 0, 5e-10)), "disks[0]: radius 5e-07 mm is outside vnlkit's range 1e-06 mm .. 10000 mm"),
    (_p1, dict(tendon_offsets=[0.0035, 0.0]), "tendons[1]: must be positive and finite, got offset 0 mm"),
    (_p1, dict(joint_orientations=_with([0.0] * 9, 4, np.nan)), "joints[5]: orientation must be finite, got nan"),
    (_p1, dict(joint_orientations=_with([0.0] * 9, 4, 2e4)),  # 2e4 rad = 1145915.6 deg; the limit 1e4 rad = 572957.8 deg
     "joints[5]: orientation 1.14592e+06 deg is beyond vnlkit's limit of +-572958 deg (its sine is no longer defined in floats)"),
    (_p1, dict(joint_orientations=_with([0.0] * 9, 4, -2e4)),
     "joints[5]: orientation -1.14592e+06 deg is beyond vnlkit's limit of +-572958 deg (its sine is no longer defined in floats)"),
    (_p1, dict(tendon_angles=[np.inf, 0.0]), "tendons[0]: angle must be finite, got inf"),
    (_p1, dict(tendon_angles=[0.0, -2e4]),
     "tendons[1]: angle -1.14592e+06 deg is beyond vnlkit's limit of +-572958 deg (its sine is no longer defined in floats)"),
    (_p1, dict(disk_masses=_with([0.001] * 10, 0, -0.001)), "disks[0]: mass must be non-negative and finite, got -1 g"),
    (_p1, dict(disk_masses=_with([0.001] * 10, 1, np.nan)), "disks[1]: mass must be non-negative and finite, got nan g"),
    (_p1, dict(disk_masses=_with([0.001] * 10, 2, 2e3)), "disks[2]: mass 2e+06 g is beyond vnlkit's limit of 1e+06 g"),
    (_p1, dict(tendon_stiffnesses=[-5.0, np.nan]), "tendons[0]: stiffness must be positive and finite, got -0.005 N/mm"),
    (_p1, dict(tendon_stiffnesses=[np.nan, np.inf]), "tendons[1]: stiffness must be positive and finite, got inf"),
    (_p1, dict(tendon_stiffnesses=[0.0, 1.0]), "tendons[0]: stiffness must be positive and finite, got 0 N/mm"),
    (_p1, dict(tendon_pretensions=[0.0, -1.0]), "tendons[1]: pretension must be non-negative and finite, got -1 N"),
    (_p1, dict(tendon_pretensions=[np.inf, 0.0]), "tendons[0]: pretension must be non-negative and finite, got inf N"),
    (_p1, dict(tendon_end_disks=[9, 10]), "tendons[1]: end disk must be in 1..9, got 10"),
    (_p1, dict(tendon_end_disks=[0, 9]), "tendons[0]: end disk must be in 1..9, got 0"),
    (_p1, dict(tendon_offsets=[0.005, 0.0035]), "tendons[0]: offset 5 mm puts the hole outside disks[0] (radius 5 mm)"),
    (_p1, dict(disk_radii=_with(C10, 3, 0.003)), "tendons[0]: offset 3.5 mm puts the hole outside disks[3] (radius 3 mm)"),
    (_p1, dict(disk_radii=_with(C10, 9, 0.003), tendon_end_disks=[8, 9]),
     "tendons[1]: offset 3.5 mm puts the hole outside disks[9] (radius 3 mm)"),
    (_p1, dict(curve_radii=_with(R9, 4, 0.0035)),
     "tendons[0]: offset 3.5 mm puts the hole off the curved face of joints[5] (curve radius 3.5 mm)"),
    (_p1, dict(faces=[(Circle(0.006), Circle(0.006))] * 4 + [(Circle(0.006), Circle(0.003))] * 5),
     "tendons[0]: offset 3.5 mm puts the hole off the curved face of joints[5] (upper face radius 3 mm)"),
    (_p1, dict(faces=[(Circle(0.003), Circle(0.006))] * 9),
     "tendons[0]: offset 3.5 mm puts the hole off the curved face of joints[1] (lower face radius 3 mm)"),
    (_p1, dict(tendon_end_disks=[5, 5]), "joints[6]: no tendon crosses it (every tendon ends below disk 6)"),
]


@pytest.mark.parametrize("build, changes, message", BAD, ids=[str(i) for i in range(len(BAD))])
def test_validation_message(build, changes, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        with pytest.raises(vnlkit.GeometryError) as info:
            build(**changes)
    assert str(info.value) == message


FACE_BAD = [  # one joint at theta = 0: the tendon at tau = 90 deg has lateral offset y = d = 3.5 mm
    (dict(faces=[(Ellipse(0.0034, 0.003), Circle(0.006))]),
     "tendons[0]: its hole (lateral offset 3.5 mm) lies outside the lower face of joints[1] (half-width 3.4 mm)"),
    (dict(faces=[(Circle(0.006), _profile(0.006, 0.004, 5, 0.0034))]),
     "tendons[0]: its hole (lateral offset 3.5 mm) lies outside the upper face of joints[1] (half-width 3.4 mm)"),
    (dict(faces=[(Circle(0.006), Ellipse(0.005, 0.003))]),
     "joints[1]: the rim of disks[1] (radius 5 mm) lies outside its upper face (half-width 5 mm; an ellipse needs a > c)"),
    (dict(faces=[(_profile(0.006, 0.004, 6, 0.0045), Circle(0.006))]),
     "joints[1]: the rim of disks[0] (radius 5 mm) lies outside its lower face (half-width 4.5 mm)"),
]


@pytest.mark.parametrize("changes, message", FACE_BAD, ids=[str(i) for i in range(len(FACE_BAD))])
def test_face_validation_message(changes, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        with pytest.raises(vnlkit.GeometryError) as info:
            _one(**changes)
    assert str(info.value) == message


def test_the_limits_themselves_are_accepted():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        m = _p1(disk_lengths=_with(L10, 3, 1e-9), disk_masses=_with([0.0] * 10, 2, 1e3),
                joint_orientations=_with([0.0] * 9, 1, 1e4), tendon_angles=[-1e4, 1e4],
                tendon_pretensions=[0.0, 2.0], tendon_end_disks=[9, 1])
        assert m.disk_lengths[3] == 1e-9 and m.disk_masses[2] == 1e3 and m.tendon_end_disks.tolist() == [9, 1]
        _p1(disk_lengths=_with(L10, 0, 10.0), curve_radii=_with(R9, 0, 10.0))
        _p1(tendon_offsets=[0.0049999, 1e-9])  # just inside the 5 mm disks and the 6 mm faces
        _one(faces=[(Circle(0.006), _profile(0.007, 0.004, 6, 0.005))])  # a profile exactly as wide as the disk
    assert _p1(tendon_stiffnesses=[np.nan, np.nan]).tendon_stiffnesses is None  # all NaN: none given
    assert _p1(tendon_stiffnesses=[np.nan, 2e3]).tendon_stiffnesses[1] == 2e3
    np.testing.assert_array_equal(_p1(tendon_friction=0.2).tendon_friction, [0.2, 0.2])  # one for every tendon
    assert _p1(tendon_friction=0.2).tendon_friction.flags.writeable is False
    assert _p1().tendon_friction is None


SEG = [  # (segments, message)
    ([dict(joints=2, colour="red", tendon_sets=[dict(count=2)])], "segments[0]: unknown field(s) ['colour']"),
    ([dict(joints=0, tendon_sets=[dict(count=2)])], "segments[0]: `joints` must be a whole number >= 1, got 0"),
    ([dict(joints=True, tendon_sets=[dict(count=2)])], "segments[0]: `joints` must be a whole number >= 1, got True"),
    ([dict(joints=2.0, tendon_sets=[dict(count=2)])], "segments[0]: `joints` must be a whole number >= 1, got 2.0"),
    ([dict(tendon_sets=[dict(count=2)])], "segments[0]: `joints` must be a whole number >= 1, got None"),
    ([dict(joints=5000, tendon_sets=[dict(count=2)]), dict(joints=5001, tendon_sets=[dict(count=2)])],
     "segments[1]: `joints` 5001 makes more than vnlkit's limit of 10000 joints"),
    ([dict(joints=2, lower_face=Circle(0.006), tendon_sets=[dict(count=2)])],
     "segments[0]: give `curve_radius` or both `lower_face` and `upper_face`"),
    ([dict(joints=2, upper_face=Circle(0.006), tendon_sets=[dict(count=2)])],
     "segments[0]: give `curve_radius` or both `lower_face` and `upper_face`"),
    ([dict(joints=2, lower_face=Circle(0.006), upper_face=Circle(0.006), curve_radius=0.006, tendon_sets=[dict(count=2)])],
     "segments[0]: give `curve_radius` or both `lower_face` and `upper_face`"),
    ([dict(joints=2, orientations=[], tendon_sets=[dict(count=2)])], "segments[0]: `orientations` must not be empty"),
    ([dict(joints=2, tendon_sets=[dict(count=2), dict(count=2, spacing=3)])],
     "segments[0].tendon_sets[1]: unknown field(s) ['spacing']"),
    ([dict(joints=2, tendon_sets=[dict(angles=[0.0], count=1)])],
     "segments[0].tendon_sets[0]: give either `angles` or `count`/`first_angle`, not both"),
    ([dict(joints=2, tendon_sets=[dict(angles=[0.0], first_angle=1.0)])],
     "segments[0].tendon_sets[0]: give either `angles` or `count`/`first_angle`, not both"),
    ([dict(joints=2, tendon_sets=[dict(count=0)])], "segments[0].tendon_sets[0]: `count` must be a whole number >= 1, got 0"),
    ([dict(joints=2, tendon_sets=[dict(count=False)])],
     "segments[0].tendon_sets[0]: `count` must be a whole number >= 1, got False"),
    ([dict(joints=2, tendon_sets=[dict()])], "segments[0].tendon_sets[0]: `count` must be a whole number >= 1, got None"),
    ([dict(joints=2, tendon_sets=[dict(count=5000)]), dict(joints=2, tendon_sets=[dict(count=5001)])],
     "segments[1].tendon_sets[0]: `count` 5001 makes more than vnlkit's limit of 10000 tendons"),
    ([dict(joints=2, disk_mass=0.001, tendon_sets=[dict(count=2)]), dict(joints=1, tendon_sets=[dict(count=2)])],
     "give a mass for every disk (base and every segment) or for none"),
]


@pytest.mark.parametrize("segments, message", SEG, ids=[str(i) for i in range(len(SEG))])
def test_from_segments_messages(segments, message):
    with pytest.raises(vnlkit.GeometryError) as info:
        vnlkit.Manipulator.from_segments(segments)
    assert str(info.value) == message


def test_from_segments_builds_what_it_is_given():
    """Every field from the segments, by hand: two segments, a planar-then-alternating pattern, one set of
    three evenly spaced tendons (30, 150, 270 deg) and one of explicit angles (-90 and 30 deg), ordered by
    angle in [0, 360) then by end disk (the paper's Table I order)."""
    pi = math.pi
    m = vnlkit.Manipulator.from_segments([
        dict(joints=3, disk_length=0.011, disk_radius=0.0052, curve_radius=0.007, orientations=(0.0, pi / 2),
             disk_mass=0.002, tendon_sets=[dict(count=3, first_angle=pi / 6, offset=0.003, stiffness=1e4,
                                                pretension=0.5, friction=0.1)]),
        dict(joints=2, lower_face=Circle(0.006), upper_face=Circle(0.008), disk_mass=0.001,
             tendon_sets=[dict(angles=[-pi / 2, pi / 6], offset=0.0025)]),
    ], base_length=0.013, base_radius=0.0055, base_mass=0.003, name="two")
    assert m.name == "two"
    np.testing.assert_array_equal(m.disk_lengths, [0.013, 0.011, 0.011, 0.011, 0.012, 0.012])
    np.testing.assert_array_equal(m.disk_radii, [0.0055, 0.0052, 0.0052, 0.0052, 0.005, 0.005])
    np.testing.assert_array_equal(m.disk_masses, [0.003, 0.002, 0.002, 0.002, 0.001, 0.001])
    np.testing.assert_array_equal(m.joint_orientations, [0.0, pi / 2, 0.0, 0.0, 0.0])
    assert m.faces == ((Circle(0.007), Circle(0.007)),) * 3 + ((Circle(0.006), Circle(0.008)),) * 2
    np.testing.assert_array_equal(m.curve_radii, [0.007, 0.007, 0.007, np.nan, np.nan])
    np.testing.assert_array_equal(m.tendon_angles, [pi / 6, pi / 6, pi / 6 + 2 * pi / 3, pi / 6 + 4 * pi / 3, -pi / 2])
    np.testing.assert_array_equal(m.tendon_end_disks, [3, 5, 3, 3, 5])
    np.testing.assert_array_equal(m.tendon_offsets, [0.003, 0.0025, 0.003, 0.003, 0.0025])
    np.testing.assert_array_equal(m.tendon_stiffnesses, [1e4, np.nan, 1e4, 1e4, np.nan])
    np.testing.assert_array_equal(m.tendon_pretensions, [0.5, 0.0, 0.5, 0.5, 0.0])
    np.testing.assert_array_equal(m.tendon_friction, [0.1, 0.0, 0.1, 0.1, 0.0])


def test_from_segments_defaults():
    m = vnlkit.Manipulator.from_segments([dict(joints=2, tendon_sets=[dict(count=2)])])
    # the documented defaults: base 12 x 5 mm, disks 12 x 5 mm, r = 6 mm, planar, holes at 0 and 180 deg, 3.5 mm
    np.testing.assert_array_equal(m.disk_lengths, [0.012] * 3)
    np.testing.assert_array_equal(m.disk_radii, [0.005] * 3)
    np.testing.assert_array_equal(m.curve_radii, [0.006] * 2)
    np.testing.assert_array_equal(m.joint_orientations, [0.0, 0.0])
    np.testing.assert_array_equal(m.tendon_angles, [0.0, math.pi])
    np.testing.assert_array_equal(m.tendon_offsets, [0.0035] * 2)
    assert m.disk_masses is None and m.tendon_stiffnesses is None and m.tendon_pretensions is None
    assert m.tendon_friction is None and m.name == ""
    e = vnlkit.Manipulator.from_segments([dict(joints=2, lower_face=Circle(0.006), upper_face=Circle(0.006),
                                                tendon_sets=[dict(count=2)])])
    assert e == m and e.equal_circles  # two equal circles given as faces: the closed-form path


def test_equality_looks_at_every_field():
    base = _p1(disk_masses=[0.001] * 10, tendon_stiffnesses=[1e4, np.nan], tendon_pretensions=[0.5, 0.0],
               tendon_friction=[0.1, 0.2])
    same = _p1(disk_masses=[0.001] * 10, tendon_stiffnesses=[1e4, np.nan], tendon_pretensions=[0.5, 0.0],
               tendon_friction=[0.1, 0.2])
    assert base == same and not (base != same)  # NaN stiffnesses compare equal (not given)
    assert base.__eq__(3) is NotImplemented and base != 3
    for changes in [dict(disk_lengths=_with(L10, 4, 0.013)), dict(disk_radii=_with(C10, 4, 0.0051)),
                    dict(joint_orientations=_with([0.0] * 9, 4, 0.1)), dict(tendon_angles=[1.5, 4.7]),
                    dict(tendon_offsets=[0.0035, 0.003]), dict(tendon_end_disks=[9, 8]),
                    dict(curve_radii=_with(R9, 4, 0.0065)), dict(disk_masses=None),
                    dict(disk_masses=_with([0.001] * 10, 9, 0.002)), dict(tendon_stiffnesses=None),
                    dict(tendon_stiffnesses=[1e4, 2e4]), dict(tendon_pretensions=None),
                    dict(tendon_pretensions=[0.5, 0.1]), dict(tendon_friction=None),
                    dict(tendon_friction=[0.1, 0.3]), dict(name="other"),
                    dict(loads=vnlkit.Loads(gravity=(0.0, 0.0, -9.81)))]:
        other = base.replace(**changes)
        assert other != base and base != other, changes
        assert not (other == base), changes


def test_from_segments_limits_themselves_are_accepted():
    assert vnlkit.Manipulator.from_segments([dict(joints=1, tendon_sets=[dict(count=10000)])]).n_tendons == 10000
    m = vnlkit.Manipulator.from_segments([dict(joints=10000, disk_length=0.0005, tendon_sets=[dict(count=1)])])
    assert m.n_joints == 10000


@pytest.mark.parametrize("r, message", [
    (-0.001, "joints[0]: must be positive and finite, got curve radius -1 mm"),
    (0.0, "joints[0]: must be positive and finite, got curve radius 0 mm"),
    (math.inf, "joints[0]: must be positive and finite, got inf"),
    (math.nan, "joints[0]: must be positive and finite, got nan"),
])
def test_from_segments_bad_curve_radius_is_the_manipulator_message(r, message):
    with pytest.raises(vnlkit.GeometryError) as info:
        vnlkit.Manipulator.from_segments([dict(joints=2, curve_radius=r, tendon_sets=[dict(count=2)])])
    assert str(info.value) == message


def test_from_segments_mixed_faces_and_tendon_order():
    pi = math.pi
    m = vnlkit.Manipulator.from_segments([
        dict(joints=2),  # no tendon sets: the next segment's tendons cross these joints; default r = 6 mm
        dict(joints=2, lower_face=Circle(0.006), upper_face=Circle(0.008),
             tendon_sets=[dict(angles=[-7.0, 1.0, pi / 2 + 2 * pi, pi / 2 + 4e-13], stiffness=2e3)]),
        dict(joints=1, tendon_sets=[dict(angles=[pi / 2], pretension=0.3)]),
    ])
    assert m.faces[:2] == ((Circle(0.006), Circle(0.006)),) * 2 and m.faces[2] == (Circle(0.006), Circle(0.008))
    # order: angle in [0, 2 pi) rounded to 12 decimals (-7 rad -> 2 pi - 0.7168; pi/2 + 4e-13 ties with pi/2),
    # then end disk, then as given
    np.testing.assert_array_equal(m.tendon_angles, [1.0, pi / 2 + 2 * pi, pi / 2 + 4e-13, pi / 2, -7.0])
    np.testing.assert_array_equal(m.tendon_end_disks, [4, 4, 4, 5, 4])
    np.testing.assert_array_equal(m.tendon_stiffnesses, [2e3, 2e3, 2e3, np.nan, 2e3])  # stiffness only on set 1
    np.testing.assert_array_equal(m.tendon_pretensions, [0.0, 0.0, 0.0, 0.3, 0.0])  # pretension only on set 2
    assert m.tendon_friction is None
    only = vnlkit.Manipulator.from_segments([dict(joints=1, tendon_sets=[dict(count=2, stiffness=1e3)])])
    np.testing.assert_array_equal(only.tendon_stiffnesses, [1e3, 1e3])
    assert only.tendon_pretensions is None and only.tendon_friction is None
    pre = vnlkit.Manipulator.from_segments([dict(joints=1, tendon_sets=[dict(count=2, pretension=0.2)])])
    np.testing.assert_array_equal(pre.tendon_pretensions, [0.2, 0.2])
    assert pre.tendon_stiffnesses is None and pre.tendon_friction is None


def test_replace_keeps_every_field():
    m = _p1(disk_masses=[0.001] * 10, tendon_stiffnesses=[1e4, 2e4], tendon_pretensions=[0.5, 0.0],
            tendon_friction=[0.1, 0.2], loads=vnlkit.Loads(gravity=(0.0, 0.0, -9.81)), mass_source="weighed")
    r = m.replace()
    assert r == m and r.name == "paper-1" and r.mass_source == "weighed" and r.loads == m.loads
    np.testing.assert_array_equal(r.tendon_stiffnesses, [1e4, 2e4])
    np.testing.assert_array_equal(r.tendon_pretensions, [0.5, 0.0])
    np.testing.assert_array_equal(r.tendon_friction, [0.1, 0.2])
    np.testing.assert_array_equal(r.disk_masses, [0.001] * 10)


def _h(r, y):
    return r - math.sqrt(r * r - y * y)  # a circle's drop at lateral offset y


def test_rim_clearance():
    """Disk i's thinnest place: L less the largest sum of its two faces' drops around the rim (radius c), each
    face's drop h(c sin(a - theta_k)) about its own joint's axis.  Joints at 30, 0 and 45 deg with circles
    (6, 7), (8, 9) and (6.5, 7.5) mm (45.25 deg: its peak is on the method's 0.25 deg grid, not on a coarser one); the end disks have one curved face: its drop is largest at theta + 90 deg."""
    deg = math.pi / 180
    m = vnlkit.Manipulator(
        disk_lengths=[0.012] * 4, disk_radii=[0.005] * 4, curve_radii=None,
        joint_orientations=[30 * deg, 0.0, 45.25 * deg],
        faces=[(Circle(0.006), Circle(0.007)), (Circle(0.008), Circle(0.009)), (Circle(0.0065), Circle(0.0075))],
        tendon_angles=[0.0, math.pi], tendon_offsets=[0.001] * 2, tendon_end_disks=[3, 3])
    c = 0.005
    t, where = m.rim_clearance(0)  # the base: its top (joint 1's lower face, 6 mm, 30 deg)
    assert t == pytest.approx(0.012 - _h(0.006, c), rel=1e-14) and where == "at the rim, 120.0 deg from the x axis"
    t, where = m.rim_clearance(3)  # the distal disk: its bottom (joint 3's upper face, 7.5 mm, 45 deg)
    assert t == pytest.approx(0.012 - _h(0.0075, c), rel=1e-14) and where == "at the rim, 135.2 deg from the x axis"  # 135.25
    a = np.linspace(0, 2 * np.pi, 200001)  # a grid 140 times finer than the method's 0.25 deg
    for i, (up, lo) in enumerate([(Circle(0.007), Circle(0.008)), (Circle(0.009), Circle(0.0065))], start=1):
        th_up, th_lo = m.joint_orientations[i - 1], m.joint_orientations[i]
        drop = up.depth(c * np.sin(a - th_up)) + lo.depth(c * np.sin(a - th_lo))
        t, _ = m.rim_clearance(i)
        # the method samples every 0.25 deg and may miss the peak a little (measured 1.3e-8 m at disk 1)
        assert 0.012 - drop.max() <= t <= 0.012 - drop.max() + 3e-8


def test_hole_notes_name_the_thin_disks():
    """A disk is noted when its length is at most the drop of its two faces at a tendon hole, each face's drop
    h(y) at y = d sin(tau - theta) of its own joint: holes at 60 and 240 deg, 3 mm; disk 1 (0.1626 + 0.4336 =
    0.5962 mm) at 0.55 mm and the distal disk (one face, 0.0403 mm) at 0.04 mm are noted; disk 2 (0.4297 mm)
    at 0.45 mm and the base (0.1905 mm) are not."""
    deg = math.pi / 180
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", vnlkit.GeometryWarning)
        m = vnlkit.Manipulator(
            disk_lengths=[0.012, 0.00055, 0.00045, 0.00004], disk_radii=[0.005] * 4, curve_radii=None,
            joint_orientations=[30 * deg, 0.0, 45 * deg],
            faces=[(Circle(0.006), Circle(0.007)), (Circle(0.008), Circle(0.009)), (Circle(0.0065), Circle(0.0075))],
            tendon_angles=[60 * deg, 240 * deg], tendon_offsets=[0.003] * 2, tendon_end_disks=[3, 3])
    y = lambda tau, th: 0.003 * math.sin(tau - th)  # noqa: E731
    d1 = _h(0.007, y(60 * deg, 30 * deg)) + _h(0.008, y(60 * deg, 0.0))
    d3 = _h(0.0075, y(60 * deg, 45 * deg))
    assert d1 == pytest.approx(0.59623e-3, rel=1e-5) and d3 == pytest.approx(0.0403007e-3, rel=1e-5)
    note = "disks[{}]: length {:.6g} mm is shorter than its faces' drop {:.6g} mm at the hole of tendons[{}]: " \
           "the hole would enter above its exit"
    expect = [note.format(1, 0.55, d1 * 1e3, 0), note.format(3, 0.04, d3 * 1e3, 0),
              note.format(1, 0.55, d1 * 1e3, 1), note.format(3, 0.04, d3 * 1e3, 1)]  # tendon 1 at -y: the same drops
    assert sorted(m.geometry_notes(holes_only=True)) == sorted(expect)
    assert sorted(str(w.message) for w in caught) == sorted(expect)


def test_repr_and_notebook_display():
    # the label, the counts and the straight length in mm (10 disks of 12 mm = 120 mm)
    assert repr(_p1()) == "Manipulator('paper-1', 10 disks, 9 joints, 2 tendons, 120 mm)"
    assert repr(_one(disk_lengths=[0.0125, 0.012])) == "Manipulator(2 disks, 1 joints, 2 tendons, 24.5 mm)"
    from vnlkit._display import manipulator_html

    m = _p1()
    assert m._repr_html_() == manipulator_html(m) and "paper-1" in m._repr_html_()


def test_more_limits_and_the_caller_sees_the_warning():
    _p1(tendon_stiffnesses=[0.5, np.nan])  # 0.5 N/m: positive, accepted
    with pytest.raises(vnlkit.GeometryError) as info:  # the hole at a joint's own lateral offset (joint 2 at 90 deg)
        _one(disk_lengths=[0.012] * 3, disk_radii=[0.005] * 3, joint_orientations=[0.0, math.pi / 2],
             curve_radii=None, faces=[(Circle(0.006), Circle(0.006)), (Ellipse(0.0034, 0.003), Circle(0.006))],
             tendon_angles=[0.0, math.pi], tendon_end_disks=[2, 2])
    assert str(info.value) == ("tendons[0]: its hole (lateral offset 3.5 mm) lies outside the lower face of joints[2] "
                               "(half-width 3.4 mm)")
    with pytest.raises(vnlkit.GeometryError, match=r"lateral offset 3.5 mm\) lies outside the lower face of joints\[1\] "
                                                    r"\(half-width 3.5 mm\)"):
        _one(faces=[(Ellipse(0.0035, 0.003), Circle(0.006))])  # exactly at the edge: outside
    arr = np.full(10, 0.012)
    m = _p1(disk_lengths=arr)
    arr[0] = 0.02  # the caller's array is copied, not frozen or shared
    assert m.disk_lengths[0] == 0.012 and not m.disk_lengths.flags.writeable
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", vnlkit.GeometryWarning)
        vnlkit.Manipulator(disk_lengths=[0.012, 0.0001], disk_radii=[0.005] * 2, joint_orientations=[0.0],
                           curve_radii=[0.006], tendon_angles=[math.pi / 2], tendon_offsets=[0.0035],
                           tendon_end_disks=[1])
    assert caught
    if not hasattr(vnlkit._geometry, "_mutmut_mutated"):  # mutmut's trampolines add frames: stacklevel differs there
        assert {w.filename for w in caught} == {__file__}  # points at the line that built it


def test_a_disk_exactly_as_long_as_its_drop_is_noted_and_rim_notes():
    r, d = 0.006, 0.0035
    drop = r - math.sqrt(r * r - d * d)  # the distal disk's one face at its hole (tau = 90 deg, theta = 0: y = d)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        m = _one(disk_lengths=[0.012, drop])
    assert m.geometry_notes(holes_only=True) == [
        f"disks[1]: length {drop * 1e3:.6g} mm is shorter than its faces' drop {drop * 1e3:.6g} mm at the hole of "
        f"tendons[{j}]: the hole would enter above its exit" for j in (0, 1)]
    assert _p1().geometry_notes() == []
    rim = r - math.sqrt(r * r - 0.005 ** 2)  # the distal disk's drop at its rim (c = 5 mm), at 90 deg
    notes = m.geometry_notes()
    assert notes[-1] == (f"disks[1]: its curved faces cross at the rim, 90.0 deg from the x axis ({(rim - drop) * 1e3:.6g} "
                         f"mm too short for a solid disk); the statics do not depend on it, but it cannot be printed")


def test_fields_are_named_and_stored_as_read_only_arrays():
    with pytest.raises(vnlkit.GeometryError, match=r"^Expected `tendon_end_disks` to be real numbers, got str 'x'$"):
        _p1(tendon_end_disks="x")
    with pytest.raises(vnlkit.GeometryError, match=r"^Expected `disk_masses` to be real numbers, got str 'x'$"):
        _p1(disk_masses="x")
    m = _p1(disk_masses=[1e-3] * 10, name=5, tendon_stiffnesses=[np.nan, np.nan], tendon_pretensions=[0.5, 1])
    assert m.name == "5"
    for a in ("disk_masses", "tendon_pretensions"):  # pretensions too, after an all-NaN (absent) stiffness
        v = getattr(m, a)
        assert isinstance(v, np.ndarray) and v.dtype == float and not v.flags.writeable, a
    assert m.tendon_stiffnesses is None


def test_curve_radius_name_and_its_lower_limit():
    with pytest.raises(vnlkit.GeometryError, match=r"^Expected `curve_radii` to be real numbers, got str 'x'$"):
        _p1(curve_radii="x")
    with pytest.raises(vnlkit.GeometryError) as info:  # 1e-9 m is in range: the hole check is what refuses it
        _p1(curve_radii=_with(R9, 0, 1e-9))
    assert str(info.value) == ("tendons[0]: offset 3.5 mm puts the hole off the curved face of joints[1] "
                               "(curve radius 1e-06 mm)")
