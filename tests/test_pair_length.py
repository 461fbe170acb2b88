"""An antagonistic pair's total length change: the circle formula, symmetry, a mirror-face closed form, and the
faces that examples/antagonistic_pair.py designs (rebuilt from its printed points and checked another way).

``pair_length_change`` runs the general rolling-joint geometry (``JointShape.spans``).  The references here do
not: Kim et al.'s closed form for two equal circles; for the same face on both sides, the mirror symmetry of
the joint about the common tangent at the contact (each span is twice its hole's distance to that tangent:
``dL = 4 (p(beta) - h(y) (1 - cos beta))``, ``beta = phi/2``, ``p`` the distance of the apex from the tangent of
inclination beta, the contact found by root-finding ``h'(y_c) = tan beta`` on the face); and the tendon
lengths of a one-joint :class:`vnlkit.Manipulator` built with the faces.
"""

from __future__ import annotations

import ast

import numpy as np
import pytest
from scipy.optimize import brentq

import vnlkit
from test_examples_output import _after, _line, _run
from vnlkit import Circle, Ellipse, JointShape, Profile, pair_length_change

Y, DISK, RIM_MAX = 3.5e-3, 5e-3, 3e-3  # the example's design rules (m)
FINE = np.radians(np.linspace(-30.0, 30.0, 121))


def _kim(r, y, phi):
    return 4 * r * np.cos(np.arcsin(y / r)) * (1 - np.cos(phi / 2))


def _mirror(face, y, phi):
    """Same face both sides: 4 (p(beta) - h(y)(1 - cos beta)), beta = |phi|/2, contact h'(y_c) = tan beta."""
    out = []
    for b in np.abs(np.atleast_1d(phi)) / 2:
        if b == 0:
            out.append(0.0)
            continue
        yc = brentq(lambda t, tb=np.tan(b): float(face.eval(np.array([t]))[1][0]) - tb, 0.0,
                    face.half_width * (1 - 1e-9), xtol=1e-16, rtol=1e-15)
        p = yc * np.sin(b) - float(face.depth(yc)) * np.cos(b)
        out.append(4 * (p - float(face.depth(y)) * (1 - np.cos(b))))
    return np.array(out)


def _by_tendon_lengths(lower, upper, y, phi):
    m = vnlkit.Manipulator(disk_lengths=[0.01, 0.012], disk_radii=[DISK, DISK], joint_orientations=[0.0],
                           curve_radii=None, faces=[(lower, upper)], tendon_angles=[np.pi / 2, -np.pi / 2],
                           tendon_offsets=[y, y], tendon_end_disks=[1, 1])
    return vnlkit.tendon_lengths(m, np.asarray(phi)[:, None]).sum(axis=-1) - vnlkit.tendon_lengths(m, [0.0]).sum()


@pytest.mark.parametrize("r, y", [(6e-3, 3.5e-3), (6e-3, 0.0), (4e-3, 3.9e-3), (20e-3, 1e-3)])
def test_equal_circles_follow_kim(r, y):
    phi = np.radians(np.linspace(-60.0, 60.0, 25))
    dl = pair_length_change(Circle(r), Circle(r), y, phi)
    np.testing.assert_allclose(dl, _kim(r, y, phi), rtol=0, atol=1e-17 + 1e-13 * r)
    assert np.all(dl[phi != 0] > 0)  # the pair always lengthens: it is never conserved


def test_docstring_value_and_the_paper_circles():
    assert float(pair_length_change(Circle(6e-3), Circle(6e-3), 3.5e-3, np.radians(30.0))) * 1e3 == \
        pytest.approx(0.664228, abs=5e-7)


@pytest.mark.parametrize("lower, upper", [(Circle(8e-3), Circle(4e-3)), (Ellipse(6e-3, 4e-3), Circle(5e-3)),
                                          (Ellipse(5.5e-3, 6e-3), Ellipse(5.5e-3, 6e-3)),
                                          (Profile(((0, 0), (1e-3, 0.1e-3), (3e-3, 1e-3), (5e-3, 2.5e-3))),
                                           Ellipse(6e-3, 3e-3))], ids=lambda f: f.describe())
def test_even_in_phi_and_zero_when_straight(lower, upper):
    # each face is symmetric about its axis: mirroring y -> -y swaps the two tendons and phi -> -phi
    dl = pair_length_change(lower, upper, Y, FINE)
    np.testing.assert_allclose(dl, dl[::-1], rtol=0, atol=1e-15)
    assert pair_length_change(lower, upper, Y, 0.0) == 0.0
    np.testing.assert_allclose(_by_tendon_lengths(lower, upper, Y, FINE), dl, rtol=0, atol=1e-12)


@pytest.mark.parametrize("face", [Circle(6e-3), Ellipse(6e-3, 4e-3), Ellipse(5.5e-3, 6e-3),
                                  Profile(((0, 0), (1e-3, 0.1e-3), (3e-3, 1e-3), (5e-3, 2.5e-3)))],
                         ids=lambda f: f.describe())
def test_same_face_both_sides_matches_the_mirror_formula(face):
    phi = np.radians(np.linspace(-30.0, 30.0, 13))
    np.testing.assert_allclose(pair_length_change(face, face, Y, phi), _mirror(face, Y, phi), rtol=0, atol=1e-14)


@pytest.mark.parametrize("face", [Ellipse(6e-3, 4e-3), Ellipse(5.5e-3, 6e-3),
                                  Profile(((0, 0), (1e-3, 0.1e-3), (3e-3, 1e-3), (5e-3, 2.5e-3)))],
                         ids=lambda f: f.describe())
def test_same_face_to_second_order(face):
    # docs/model.md section 5: dL ~ 4 (rho_apex - h(y)) (1 - cos(phi/2)) for small phi, any face (a cubic
    # spline's curvature varies linearly from the apex: the relative error is O(phi), 1.8e-3 at 0.1 deg)
    phi = np.radians(0.02)
    ref = 4 * (face.apex_radius - float(face.depth(Y))) * (1 - np.cos(phi / 2))
    assert float(pair_length_change(face, face, Y, phi)) == pytest.approx(ref, rel=1e-3)


def _design(out, name):
    """The example's printed design: the rebuilt face, its printed max |dL| and bound (m)."""
    head = _line(out, f"{name}: max |dL|")
    worst, bound = _after(out, f"{name}: max |dL|")[[0, -1]] * 1e-6
    assert head.endswith("met)") and "not met" not in head
    points = ast.literal_eval(_line(out, f"{name} points (mm):").split(":", 1)[1].strip())
    return Profile(tuple((a * 1e-3, b * 1e-3) for a, b in points)), worst, bound


@pytest.mark.parametrize("name, upper", [("optimised same face", None), ("optimised lower face", Circle(6e-3))])
def test_example_designs_are_valid_and_meet_their_bound(name, upper):
    code, out, err = _run("antagonistic_pair.py")
    assert code == 0, err
    face, worst, bound = _design(out, name)
    upper = upper or face
    assert worst <= bound <= 2.5e-6  # the stated bounds: 1 um for the same face, 2.5 um against the r 6 circle
    # valid: convex everywhere (the spline's h'' >= 0), covers the rim, <= 3 mm deep there, rolls +-30 deg on it
    _, _, h2, _ = face.eval(np.linspace(0.0, face.half_width, 4001)[:-1])
    assert h2.min() >= 0
    assert face.points[-1][0] >= DISK and float(face.depth(DISK)) <= RIM_MAX
    assert JointShape(face, upper).range(DISK, DISK) >= np.radians(30.0)
    # meets the bound by an independent path: the tendon lengths of a one-joint manipulator
    via_lengths = _by_tendon_lengths(face, upper, Y, FINE)
    np.testing.assert_allclose(via_lengths, pair_length_change(face, upper, Y, FINE), rtol=0, atol=1e-12)
    assert np.abs(via_lengths).max() <= bound
    # (rebuilt from 12 significant digits, the face gives the printed max to its 6 decimals in um)
    dl = pair_length_change(face, upper, Y, np.radians(np.linspace(-30.0, 30.0, 241)))
    assert np.abs(dl).max() == pytest.approx(worst, abs=5e-13 + 1e-15)
    if upper is face:  # ... and by the mirror closed form, which knows nothing of the rolling solver
        np.testing.assert_allclose(_mirror(face, Y, FINE[::6]), dl[::12], rtol=0, atol=1e-14)
        # the design rule it found: holes level with the apex's centre of curvature (h(y) = rho_apex, 1 %)
        assert float(face.depth(Y)) == pytest.approx(face.apex_radius, rel=0.01)
    assert _after(out, f"{name} vs tendon_lengths")[0] <= 1e-12


def test_example_reference_faces():
    code, out, _ = _run("antagonistic_pair.py")
    assert code == 0
    kim = _kim(6e-3, Y, np.radians(30.0)) * 1e6  # um
    paper = _after(out, "circles r 6 / r 6 (paper, Kim et al. 2014)")
    np.testing.assert_allclose(paper[[-3, -1]], [kim, kim], rtol=0, atol=5e-7 + 1e-9)  # max and at +30 deg
    assert _after(out, "Kim et al. closed form")[-1] == pytest.approx(kim, abs=5e-7 + 1e-9)
    for label, (lo, up) in {"circles r 8 / r 4 (unequal)": (Circle(8e-3), Circle(4e-3)),
                            "ellipses 6 x 4 / 6 x 4 (flat)": (Ellipse(6e-3, 4e-3), Ellipse(6e-3, 4e-3)),
                            "ellipses 5.5 x 6 / 5.5 x 6 (tall)": (Ellipse(5.5e-3, 6e-3), Ellipse(5.5e-3, 6e-3))}.items():
        ref = _by_tendon_lengths(lo, up, Y, np.radians([30.0]))[0] * 1e6
        v = _after(out, label)
        np.testing.assert_allclose(v[[-3, -1]], [ref, ref], rtol=0, atol=5e-7 + 1e-9)
        if lo != up:
            continue
        assert _mirror(lo, Y, np.radians(30.0))[0] * 1e6 == pytest.approx(ref, abs=1e-8)
    assert _line(out, "wrote") == "wrote pair-length.png"
