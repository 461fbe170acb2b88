"""Mutation survivors of ``vnlkit._faces`` (scripts/mutation), each killed by a small check.

Expected values: messages are the module's own wording, inputs converted by hand (m -> mm); a circle's
and an ellipse's depth, slope, curvature and arc length from their closed forms evaluated in the test
(``r - sqrt(r^2 - y^2)``; ``b (1 - sqrt(1 - (y/a)^2))`` and the arc length by adaptive quadrature).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

import vnlkit
from vnlkit._faces import Circle, Ellipse, JointShape, Profile, face_from_mapping, face_to_mapping


@pytest.mark.parametrize("make, message", [
    (lambda: Circle(0.0), "circle radius must be positive and finite, got 0 mm"),
    (lambda: Circle(-0.001), "circle radius must be positive and finite, got -1 mm"),
    (lambda: Circle(math.inf), "circle radius must be positive and finite, got inf"),
    (lambda: Circle(20.0), "circle radius 20000 mm is outside vnlkit's range 1e-06 .. 10000 mm"),
    (lambda: Circle(5e-10), "circle radius 5e-07 mm is outside vnlkit's range 1e-06 .. 10000 mm"),
    (lambda: Ellipse(0.006, math.nan), "ellipse semi-axis b must be positive and finite, got nan"),
    (lambda: Ellipse(11.0, 0.004), "ellipse semi-axis a 11000 mm is outside vnlkit's range 1e-06 .. 10000 mm"),
    (lambda: Profile("x"), "profile: Expected `points` to be real numbers, got str 'x'"),
    (lambda: Profile([[0.0, 0.0]]), "a profile needs at least 2 points [y, h], got shape (1, 2)"),
    (lambda: Profile([[0.0, 0.0, 0.0], [1e-3, 1e-3, 0]]), "a profile needs at least 2 points [y, h], got shape (2, 3)"),
    (lambda: Profile([0.0, 0.0]), "a profile needs at least 2 points [y, h], got shape (2,)"),
    (lambda: Profile([[0.0, 0.0], [0.001, math.inf]]), "profile points must be finite"),
    (lambda: Profile([[0.0, 0.0], [11.0, 0.001]]), "profile points must lie within 10000 mm of the apex"),
    (lambda: Profile([[0.0, 0.001], [0.002, 0.003]]), "profile points[0] must be the apex [0, 0], got [0.0, 1.0] mm"),
    (lambda: Profile([[0.001, 0.0], [0.002, 0.003]]), "profile points[0] must be the apex [0, 0], got [1.0, 0.0] mm"),
    (lambda: Profile([[0.0, 0.0], [0.002, 0.001], [0.002, 0.003]]),
     "profile points[2]: y must increase, got 2 mm after 2 mm"),
    (lambda: Profile([[0.0, 0.0], [0.002, 0.0]]),
     "profile points[1]: depth must be > 0 (a convex face drops away from its apex), got 0 mm"),
    (lambda: Profile([[0.0, 0.0], [0.001, 0.001], [0.002, 0.0015]]),
     "profile points[1]: not convex (the secant slope 0.5 after points[1] does not exceed the one before it, 1)"),
    (lambda: Profile([[0.0, 0.0], [0.001, 0.001], [0.002, 0.002]]),
     "profile points[1]: not convex (the secant slope 1 after points[1] does not exceed the one before it, 1)"),
])
def test_face_messages(make, message):
    with pytest.raises(vnlkit.GeometryError) as info:
        make()
    assert str(info.value) == message


def test_the_size_limits_themselves_are_accepted():
    assert Circle(1e-9).radius == 1e-9 and Circle(10.0).radius == 10.0
    assert Ellipse(10.0, 1e-9).b == 1e-9
    Profile([[0.0, 0.0], [10.0, 10.0]])  # within 10000 mm


W = "joints[2].lower_face"


@pytest.mark.parametrize("table, message", [
    (6.0, f"{W}: expected an inline table such as {{ radius_mm = 6.0 }}, got 6.0"),
    ({"radius_mm": 6.0, "colour": 1}, f"{W}: unknown key(s) ['colour'] (expected one of radius_mm, ellipse_mm, points_mm)"),
    ({}, f"{W}: give exactly one of radius_mm, ellipse_mm, points_mm, got []"),
    ({"radius_mm": 6.0, "ellipse_mm": [6, 4]}, f"{W}: give exactly one of radius_mm, ellipse_mm, points_mm, got "
                                              "['ellipse_mm', 'radius_mm']"),
    ({"radius_mm": True}, f"{W}.radius_mm: the radius must be a finite number, got True"),
    ({"radius_mm": "6"}, f"{W}.radius_mm: the radius must be a finite number, got '6'"),
    ({"radius_mm": math.nan}, f"{W}.radius_mm: the radius must be a finite number, got nan"),
    ({"radius_mm": -6.0}, f"{W}: circle radius must be positive and finite, got -6 mm"),  # in the key's units
    ({"ellipse_mm": [6.0]}, f"{W}.ellipse_mm: expected [a, b] (two numbers), got [6.0]"),
    ({"ellipse_mm": (6.0, 4.0)}, f"{W}.ellipse_mm: expected [a, b] (two numbers), got (6.0, 4.0)"),
    ({"ellipse_mm": [6.0, "4"]}, f"{W}.ellipse_mm: b must be a finite number, got '4'"),
    ({"ellipse_mm": [None, 4.0]}, f"{W}.ellipse_mm: a must be a finite number, got None"),
    ({"points_mm": [[0, 0], [1]]}, f"{W}.points_mm: expected a list of [y, h] pairs, got [[0, 0], [1]]"),
    ({"points_mm": "x"}, f"{W}.points_mm: expected a list of [y, h] pairs, got 'x'"),
    ({"points_mm": [[0, 0], [1, math.inf]]}, f"{W}.points_mm: points[1] h must be a finite number, got inf"),
    ({"points_mm": [[0, 0], ["1", 1]]}, f"{W}.points_mm: points[1] y must be a finite number, got '1'"),
    ({"points_mm": [[0, 0], [1, 0]]},
     f"{W}: profile points[1]: depth must be > 0 (a convex face drops away from its apex), got 0 mm"),
])
def test_file_table_messages(table, message):
    with pytest.raises(vnlkit.GeometryError) as info:
        face_from_mapping(table, W)
    assert str(info.value) == message


def test_file_tables_in_mm():
    assert face_from_mapping({"radius_mm": 6}, W) == Circle(0.006)
    e = face_from_mapping({"ellipse_mm": [6.5, 5]}, W)
    assert isinstance(e, Ellipse) and (e.a, e.b) == pytest.approx((0.0065, 0.005), rel=1e-15, abs=0)  # x 1e-3: 1 rounding
    p = face_from_mapping({"points_mm": [[0, 0], [1, 0.25], [2, 1.0]]}, W)
    np.testing.assert_allclose(p.points, [[0.0, 0.0], [0.001, 0.00025], [0.002, 0.001]], rtol=1e-15, atol=0)
    assert face_to_mapping(Circle(0.006)) == {"radius_mm": 6.0}
    assert face_to_mapping(e) == {"ellipse_mm": [6.5, 5.0]}
    assert face_to_mapping(p) == {"points_mm": [[0.0, 0.0], [1.0, 0.25], [2.0, 1.0]]}
    assert [f.describe() for f in (Circle(0.006), e, p)] == ["circle r 6", "ellipse 6.5 x 5", "profile 3 pts to 2"]


def test_circle_and_ellipse_closed_forms():
    y = np.array([0.0, 0.001, 0.003, 0.0049])
    r = 0.006
    h, h1, h2, s = Circle(r).eval(y)
    q = np.sqrt(r * r - y * y)
    np.testing.assert_allclose(h, r - q, rtol=1e-15, atol=0)
    np.testing.assert_allclose(h1, y / q, rtol=1e-15)
    np.testing.assert_allclose(h2, r * r / q ** 3, rtol=1e-15)
    np.testing.assert_allclose(s, r * np.arcsin(y / r), rtol=1e-15)
    np.testing.assert_allclose(Circle(r).depth(-y), r - q, rtol=1e-15, atol=0)  # even
    assert Circle(r).half_width == r and Circle(r).apex_radius == r
    a, b = 0.007, 0.004
    E = Ellipse(a, b)
    h, h1, h2, s = E.eval(y)
    g = lambda t: b * (1 - np.sqrt(1 - (t / a) ** 2))  # noqa: E731
    np.testing.assert_allclose(h, g(y), rtol=1e-14, atol=1e-20)
    np.testing.assert_allclose(h1, (b / a) * (y / a) / np.sqrt(1 - (y / a) ** 2), rtol=1e-14)
    np.testing.assert_allclose(h2, b / (a * a * (1 - (y / a) ** 2) ** 1.5), rtol=1e-14)
    arc = [quad(lambda t: math.sqrt(1 + ((b / a) * (t / a) / math.sqrt(1 - (t / a) ** 2)) ** 2), 0, v, epsabs=0,
                epsrel=1e-13)[0] for v in y]
    np.testing.assert_allclose(s, arc, rtol=1e-12, atol=0)
    assert E.half_width == a and E.apex_radius == pytest.approx(a * a / b, rel=1e-15)
    # beyond the face: the depth at its edge (a shoulder)
    assert float(E.depth(0.01)) == pytest.approx(b, rel=1e-15) and float(Circle(r).depth(0.01)) == r


# ------------------------------------------------------------------ tension spline coefficients
@pytest.mark.parametrize("dx, p", [(1e-3, 0.9), (2e-3, 0.25), (1e-3, 0.05), (1e-3, 0.0)])
def test_tension_coefficients_small_z_are_the_taylor_series(dx, p):
    # e = dx (z coth z - 1) / z^2, f = dx (1 - z / sinh z) / z^2 (z = p dx < 1e-3): the Taylor series of
    # z coth z = 1 + z^2/3 - z^4/45 + 2 z^6/945 and z / sinh z = 1 - z^2/6 + 7 z^4/360 - 31 z^6/15120
    # (Abramowitz & Stegun 4.5.64, 4.5.62), to one more term than the code keeps
    from vnlkit._faces import _tension_coeffs

    z = p * dx
    e, f = _tension_coeffs(dx, p)
    # the code keeps 2 terms: 4e-15 relative at z = 9e-4
    assert e == pytest.approx(dx * (1 / 3 - z * z / 45 + 2 * z ** 4 / 945), rel=1e-14, abs=0)
    assert f == pytest.approx(dx * (1 / 6 - 7 * z * z / 360 + 31 * z ** 4 / 15120), rel=1e-14, abs=0)


@pytest.mark.parametrize("dx, p", [(1e-3, 500.0), (2e-3, 1500.0), (1e-3, 5e4), (1e-3, 1e6)])
def test_tension_coefficients_large_z_are_the_hyperbolic_forms(dx, p):
    # the definitions e = coth(z)/p - 1/(p^2 dx), f = 1/(p^2 dx) - 1/(p sinh z), with math.cosh / sinh where
    # they do not overflow (z <= 10) and their limits coth -> 1, 1/sinh -> 0 beyond; z >= 0.5, where the
    # difference cancels little (near z = 1e-3 both forms lose ~1e-8 to it)
    from vnlkit._faces import _tension_coeffs

    z = p * dx
    coth, csch = (math.cosh(z) / math.sinh(z), 1 / math.sinh(z)) if z <= 10 else (1.0, 0.0)
    e, f = _tension_coeffs(dx, p)
    assert e == pytest.approx(coth / p - 1 / (p * p * dx), rel=1e-13, abs=0)
    assert f == pytest.approx(1 / (p * p * dx) - csch / p, rel=1e-13, abs=1e-300)


# ------------------------------------------------------------------ the general arc inverse
@pytest.mark.parametrize("face", [Ellipse(0.007, 0.004), Ellipse(0.004, 0.01),
                                  Profile([[0.0, 0.0], [0.002, 0.0004], [0.004, 0.0017], [0.0055, 0.004]])],
                         ids=["flat-ellipse", "tall-ellipse", "profile"])
def test_arc_inverse_inverts_the_arc_length(face):
    # Face.arc_inverse (Newton from a circle guess) against the face's own arc length eval(y)[3]: the round
    # trip y -> s -> y, to 1e-13 of the half-width, from the apex to the last 1 % of the face
    y = np.linspace(0.0, 0.99, 12) * face.half_width
    s = face.eval(y)[3]
    np.testing.assert_allclose(face.arc_inverse(s), y, rtol=0, atol=1e-13 * face.half_width)
    # an arc beyond the face's end: its edge, just inside (the eval range 0 <= y < half_width)
    edge = float(face.arc_inverse(np.array(1.5 * s[-1] / 0.99 + face.half_width)))
    assert edge == face.half_width * (1 - 1e-12)


# ------------------------------------------------------------------ rolling range and contact, independently
def _ellipse_arc(a, b, t):
    """Arc length from the apex of the ellipse (a sin t, b (1 - cos t)) to parameter t: quadrature of
    sqrt(a^2 cos^2 + b^2 sin^2) (smooth in t, unlike the integrand in y at the edge)."""
    return quad(lambda u: math.sqrt((a * math.cos(u)) ** 2 + (b * math.sin(u)) ** 2), 0.0, t, epsabs=0,
                epsrel=1e-13)[0]


def _ellipse_t_of_arc(a, b, s):
    from scipy.optimize import brentq

    return brentq(lambda t: _ellipse_arc(a, b, t) - s, 0.0, math.pi / 2, xtol=1e-18, rtol=1e-15)


def _ellipse_tangent_angle(a, b, t):
    return math.atan((b / a) * math.tan(t))  # h' = (b/a) tan t at y = a sin t


@pytest.mark.parametrize("c_lower, c_upper", [(0.005, 0.006), (0.006, 0.003), (0.01, 0.01), (0.0068, 0.02)])
def test_range_of_two_ellipses_independently(c_lower, c_upper):
    # the largest |phi| keeping the contact within both disk radii (and within each face: the code stops a
    # relative 1e-12 inside the edge, where the slope is finite): equal arcs s = min(arc_L(l_L), arc_U(l_U)),
    # phi = beta_L(s) + beta_U(s), with the arcs by quadrature in the ellipse parameter
    (aL, bL), (aU, bU) = (0.007, 0.004), (0.0065, 0.009)
    js = JointShape(Ellipse(aL, bL), Ellipse(aU, bU))
    tL = math.asin(min(c_lower, aL) * (1 - 1e-12) / aL)
    tU = math.asin(min(c_upper, aU) * (1 - 1e-12) / aU)
    s = min(_ellipse_arc(aL, bL, tL), _ellipse_arc(aU, bU, tU))
    want = (_ellipse_tangent_angle(aL, bL, _ellipse_t_of_arc(aL, bL, s))
            + _ellipse_tangent_angle(aU, bU, _ellipse_t_of_arc(aU, bU, s)))
    assert js.range(c_lower, c_upper) == pytest.approx(want, rel=1e-12, abs=0)  # achieved 2e-16


@pytest.mark.parametrize("c_lower, c_upper", [(0.005, 0.006), (0.006, 0.003), (0.01, 0.01), (0.0055, 0.02)])
def test_range_of_two_unequal_circles_is_the_closed_form(c_lower, c_upper):
    # circles of radii R: the contact at arc s sits at R sin(s/R) and turns the joint by s/R_L + s/R_U; the arc
    # to a disk radius c is R asin(c/R) (pi R / 2 once c >= R: the circle's edge)
    RL, RU = 0.006, 0.009
    sL = RL * (math.asin(c_lower / RL) if c_lower < RL else math.pi / 2)
    sU = RU * (math.asin(c_upper / RU) if c_upper < RU else math.pi / 2)
    s = min(sL, sU)
    got = JointShape(Circle(RL), Circle(RU)).range(c_lower, c_upper)
    assert got == pytest.approx(s / RL + s / RU, rel=1e-14, abs=0)


@pytest.mark.parametrize("phi", [0.3, -0.9, 1.6])
def test_contact_of_two_ellipses_independently(phi):
    # rolling by equal arcs: the contact at the same arc s from both apexes with tangent angles adding up to
    # |phi|; solved here for (t_L, t_U) in the ellipse parameters with the quadrature arcs; the rates
    # dy/d|phi| against central differences of the contact itself
    from scipy.optimize import fsolve

    (aL, bL), (aU, bU) = (0.007, 0.004), (0.0065, 0.009)
    js = JointShape(Ellipse(aL, bL), Ellipse(aU, bU))
    a = abs(phi)

    def eqs(t):
        return [(_ellipse_arc(aL, bL, t[0]) - _ellipse_arc(aU, bU, t[1])) / aL,
                _ellipse_tangent_angle(aL, bL, t[0]) + _ellipse_tangent_angle(aU, bU, t[1]) - a]

    tL, tU = fsolve(eqs, [a / 2, a / 2], xtol=1e-13)
    yL, yU, s, dyL, dyU = js.contact(phi)
    assert float(yL) == pytest.approx(aL * math.sin(tL), rel=1e-10, abs=0)
    assert float(yU) == pytest.approx(aU * math.sin(tU), rel=1e-10, abs=0)
    assert float(s) == pytest.approx(_ellipse_arc(aL, bL, tL), rel=1e-10, abs=0)
    h = 1e-6
    up, dn = js.contact(a + h), js.contact(a - h)
    assert float(dyL) == pytest.approx((up[0] - dn[0]) / (2 * h), rel=1e-7, abs=0)
    assert float(dyU) == pytest.approx((up[1] - dn[1]) / (2 * h), rel=1e-7, abs=0)


# ------------------------------------------------------------------ the tension spline itself
def test_sinh_and_cosh_ratios():
    # sinh(x)/sinh(z), cosh(x)/sinh(z) written without overflow; against numpy's where it does not overflow
    from vnlkit._faces import _cosh_ratio, _sinh_ratio

    x = np.array([0.0, 0.3, 1.7, 4.0])
    z = 4.0
    den = 1 - math.exp(-2 * z)  # the interval's denominator, as Profile keeps it
    np.testing.assert_allclose(_sinh_ratio(x, z, den), np.sinh(x) / np.sinh(z), rtol=1e-14, atol=0)
    np.testing.assert_allclose(_cosh_ratio(x, z, den), np.cosh(x) / np.sinh(z), rtol=1e-14, atol=0)
    assert float(_sinh_ratio(np.array(900.0), 1000.0, 1 - math.exp(-2000.0))) == pytest.approx(math.exp(-100.0),
                                                                                           rel=1e-13, abs=0)


# uneven knots (a cubic spline, p = 0: sampled from the ellipse 7 x 5 mm) and points that need a tension
# (p dx from 1.6 to 4.8 on the intervals)
CUBIC = [[0.0, 0.0]] + [[v, 0.005 * (1 - math.sqrt(1 - (v / 0.007) ** 2))]
                        for v in (8e-4, 2e-3, 3.1e-3, 4.5e-3, 5.2e-3)]
TENSE = [[0.0, 0.0], [1e-3, 2e-5], [1.5e-3, 4.1e-5], [3e-3, 3e-4], [3.6e-3, 9e-4]]
MILD = [[0.0, 0.0], [1e-3, 5e-5], [2e-3, 2.35e-4], [3e-3, 9e-4], [4e-3, 1.8e-3]]  # a small tension: p dx = 0.85


@pytest.mark.parametrize("pts", [CUBIC, TENSE, MILD], ids=["cubic", "tension", "mild-tension"])
def test_profile_spline_conditions(pts):
    # the interpolant's defining conditions, each checked on its own: through every point, h'(0) = 0 at the
    # apex, h, h', h'' continuous at the inner knots (one-sided values from the two intervals), the last
    # interval's curvature carried on (h'' equal at its two ends), h'''' = p^2 h'' inside every interval
    # (a tension spline; h'''' = 0 for the cubic), h' and h'' the derivatives of h (central differences)
    f = Profile(pts)
    P = np.array(pts)
    n = len(P) - 1
    assert (f._p > 0) == (pts is not CUBIC)
    np.testing.assert_allclose(f.depth(P[:, 0]), P[:, 1], rtol=1e-13, atol=1e-19)
    assert abs(float(f._local(0, np.array(0.0))[1])) <= 1e-15
    for k in range(1, n):
        left = np.array(f._local(k - 1, np.array(P[k, 0])))
        right = np.array(f._local(k, np.array(P[k, 0])))
        np.testing.assert_allclose(left, right, rtol=1e-9, atol=1e-17)
    last = f._local(n - 1, np.array([P[n - 1, 0], P[n, 0]]))[2]
    assert last[1] == pytest.approx(last[0], rel=1e-9, abs=0)
    for k in range(n):
        y = (P[k, 0] + P[k + 1, 0]) / 2
        h, h1, h2 = (float(v) for v in f._local(k, np.array(y)))
        d = (P[k + 1, 0] - P[k, 0]) * 1e-4
        hp, h1p, _ = f._local(k, np.array(y + d))
        hm, h1m, _ = f._local(k, np.array(y - d))
        assert (hp - hm) / (2 * d) == pytest.approx(h1, rel=1e-7, abs=0)
        assert (h1p - h1m) / (2 * d) == pytest.approx(h2, rel=1e-7, abs=0)
        d = (P[k + 1, 0] - P[k, 0]) * 1e-2
        h2p, h2m = f._local(k, np.array(y + d))[2], f._local(k, np.array(y - d))[2]
        fourth = (h2p - 2 * h2 + h2m) / d ** 2  # truncation (p d)^2 / 12 <= 2e-4
        assert fourth == pytest.approx(f._p ** 2 * h2, rel=1e-3, abs=1e-9 * h2 / d ** 2)


# ------------------------------------------------------------------ span terms of a whole manipulator
def test_span_terms_closed_form_equals_the_general_joint_code():
    # equal circles take the closed form 2 r (1 - cos(psi + phi/2)) and its derivatives in span_terms; each
    # joint against JointShape.spans (the rolling-contact construction, not the closed form) on the tendons
    # that cross it, zero elsewhere; one pose (phi 1-D: results (n_tendons, n_joints)) and a batch of 2 x 3
    from vnlkit._faces import span_terms

    m = vnlkit.load("paper-6")  # 8 tendons, 9 joints; joints 7-9 crossed by 4 only
    rng = np.random.default_rng(3)
    for phi in (rng.uniform(-0.5, 0.5, m.n_joints), rng.uniform(-0.5, 0.5, (2, 3, m.n_joints))):
        g, g1, g2 = span_terms(m, phi)
        assert g.shape == g1.shape == g2.shape == phi.shape[:-1] + (m.n_tendons, m.n_joints)
        for k in range(m.n_joints):
            sel = m.crossing[:, k]
            r = m.curve_radii[k]
            want = JointShape(Circle(r), Circle(r)).spans(m.lateral_offsets[sel, k], phi[..., k])
            for got, w in zip((g, g1, g2), want):
                np.testing.assert_allclose(got[..., sel, k], w, rtol=0, atol=1e-15)
                assert np.all(got[..., ~sel, k] == 0.0)


SLIGHT = [[0.0, 0.0], [1e-3, 5e-5], [2e-3, 2.37e-4], [3e-3, 9e-4], [4e-3, 1.8e-3]]  # needs p ~ 380 per m only


@pytest.mark.parametrize("pts", [TENSE, MILD, SLIGHT], ids=["tension", "mild-tension", "slight-tension"])
def test_profile_tension_is_the_smallest_that_makes_it_convex(pts):
    # the docstring's "smallest tension that makes it convex": the smallest p with every M_i >= 0, found here
    # by bisection on the spline system itself; the search steps by 1.5, so it lands in [p*, 1.5 p*)
    f = Profile(pts)
    P = np.array(pts, float)
    lo, hi = 0.0, f._p
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if np.all(Profile._solve_M(P[:, 0], P[:, 1], mid) >= 0) else (mid, hi)
    assert hi <= f._p < 1.5 * hi


def test_a_nearly_flat_profile_is_a_cubic_spline():
    # sampled from a circle of radius 5 m: the cubic spline (no tension) is already convex, its curvature
    # about 1/R = 0.2 per m everywhere, so the apex radius is R (to 1e-6 with 6 points)
    R = 5.0
    y = np.linspace(0.0, 0.005, 6)
    f = Profile(list(zip(y, R - np.sqrt(R * R - y * y))))
    assert f._p == 0.0 and f.apex_radius == pytest.approx(R, rel=1e-6, abs=0)


def test_profile_points_equality_and_messages():
    # the points are kept as a tuple of float pairs (hashable; equal profiles are equal and hash alike)
    f = Profile([[0, 0], [0.001, 0.0005], [0.002, 0.0015]])
    assert f.points == ((0.0, 0.0), (0.001, 0.0005), (0.002, 0.0015))
    assert all(type(v) is float for pt in f.points for v in pt)
    g = Profile(np.array(f.points))
    assert f == g and hash(f) == hash(g) and len({f, g}) == 1
    assert f != Profile([[0.0, 0.0], [0.001, 0.0005], [0.002, 0.0016]])
    assert f != Circle(0.002) and (f == "profile") is False
    with pytest.raises(vnlkit.GeometryError) as info:  # the depth of points[1] in mm (the module's wording)
        Profile([[0.0, 0.0], [0.002, -0.0015]])
    assert str(info.value) == ("profile points[1]: depth must be > 0 (a convex face drops away from its apex), "
                               "got -1.5 mm")


def test_circle_radius_is_a_float_and_its_arc_inverse_the_closed_form():
    c = Circle(np.float32(0.005))
    assert type(c.radius) is float and type(Ellipse(1, 2).a) is float
    R = 0.006
    s = np.array([0.0, 0.002, 0.009, math.pi / 2 * R, 0.5])  # y = R sin(s / R), up to the quarter circle
    np.testing.assert_allclose(Circle(R).arc_inverse(s), R * np.sin(np.minimum(s / R, math.pi / 2)), rtol=1e-15,
                               atol=0)
    assert Circle(R).arc_inverse(0.5) == R


@pytest.mark.parametrize("face", [Circle(0.006), Ellipse(0.006, 0.004)], ids=["circle", "ellipse"])
def test_the_face_edge_evaluates_without_warnings(face):
    # at the edge y = half-width the slope and curvature are infinite (h' = y / sqrt(R^2 - y^2)): inf, silently
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        h, h1, h2, s = face.eval(np.array([face.half_width]))
    assert h1[0] == np.inf and h2[0] == np.inf and np.isfinite(h[0]) and np.isfinite(s[0])


def test_unequal_circles_contact_rates_and_the_contact_beyond_the_range():
    # two circles: s = |phi| RL RU / (RL + RU), y = R sin(s / R), dy/d|phi| = cos(s / R) ds/d|phi| (differentiated
    # by hand); beyond a joint's range (general faces) the contact stays on both faces (|y| <= half-width)
    RL, RU = 0.006, 0.009
    phi = np.array([-0.7, 0.2, 1.1])
    yL, yU, s, dyL, dyU = JointShape(Circle(RL), Circle(RU)).contact(phi)
    k = RL * RU / (RL + RU)
    np.testing.assert_allclose(s, np.abs(phi) * k, rtol=1e-15)
    np.testing.assert_allclose(yU, RU * np.sin(np.abs(phi) * k / RU), rtol=1e-15)
    np.testing.assert_allclose(dyL, np.cos(np.abs(phi) * k / RL) * k, rtol=1e-15)
    np.testing.assert_allclose(dyU, np.cos(np.abs(phi) * k / RU) * k, rtol=1e-15)
    for pair in ((Ellipse(0.007, 0.004), Ellipse(0.0065, 0.009)), (Ellipse(0.0065, 0.009), Ellipse(0.007, 0.004))):
        js = JointShape(*pair)
        yL, yU, *_ = js.contact(np.array([2.9, -3.1]))  # the range is 2.85 rad
        assert np.all(yL <= pair[0].half_width) and np.all(yU <= pair[1].half_width)


@pytest.mark.parametrize("face", [Ellipse(0.006, 0.006), Ellipse(0.007, 0.004)], ids=["circle", "ellipse"])
def test_a_shut_span_and_its_neighbourhood(face):
    # two equal faces (the general code): a tendon at y = 3.5 mm shuts (both holes at the contact) where the
    # contact reaches it, phi0 = -2 atan h'(y).  There g = 0, g' = 0 and g'' is the second central difference
    # of g (for the circle, the closed form r/2 of 2 r (1 - cos(asin(y/r) + phi/2))); 1e-6 rad away the span is
    # open: g' against the closed form r sin(asin(y/r) + phi/2) (circle) or a central difference (ellipse).
    # span_vectors: |v| = g where open, and at the shut span the docstring's limit -(w + J dc), J(a, b) = (-b, a)
    js = JointShape(face, face)
    y = np.array([0.0035, -0.002])
    phi0 = -2 * math.atan(float(face.eval(np.array([0.0035]))[1][0]))
    g, g1, g2 = (v[0] for v in js.spans(y, np.array([phi0])))
    assert g[0] <= 1e-17 and g1[0] == 0.0
    h = 1e-4
    gp, gm = js.spans(y, np.array([phi0 + h]))[0][0], js.spans(y, np.array([phi0 - h]))[0][0]
    np.testing.assert_allclose(g2, (gp + gm - 2 * g) / h ** 2, rtol=1e-6)
    if face.a == face.b:
        assert g2[0] == pytest.approx(face.a / 2, rel=1e-9, abs=0)
    d = 1e-6
    go, g1o, _ = (v[0] for v in js.spans(y, np.array([phi0 + d])))
    if face.a == face.b:
        want = face.a * np.sin(np.arcsin(y / face.a) + (phi0 + d) / 2)
    else:
        e = 1e-8
        want = (js.spans(y, np.array([phi0 + d + e]))[0][0] - js.spans(y, np.array([phi0 + d - e]))[0][0]) / (2 * e)
    np.testing.assert_allclose(g1o, want, rtol=1e-3, atol=1e-12)
    hL = hU = face.depth(y)
    (v0, v1), _, _, _, _ = js.span_vectors(y, hL, hU, np.array([phi0 + d]))
    np.testing.assert_allclose(np.hypot(v0, v1)[0], go, rtol=1e-6)
    (v0, v1), (w0, w1), _, dc, _ = js.span_vectors(y, hL, hU, np.array([phi0]))
    assert v0[0, 0] == -(w0[0, 0] - dc[0, 1]) and v1[0, 0] == -(w1[0, 0] + dc[0, 0])
    assert np.hypot(v0[0, 0], v1[0, 0]) == pytest.approx(g2[0], rel=1e-6, abs=0)  # |J dc| with w = 0: the g'' above


def test_a_bad_face_size_in_a_file_is_reported_in_the_keys_millimetres():
    # the file says -7.25 (radius_mm) or 0 (ellipse_mm): the message repeats those numbers in mm, not metres
    from vnlkit._faces import face_from_mapping

    for t, want in (({"radius_mm": -7.25}, "circle radius must be positive and finite, got -7.25 mm"),
                    ({"ellipse_mm": [0, 2]}, "ellipse semi-axis a must be positive and finite, got 0 mm"),
                    ({"ellipse_mm": [3, -2.5]}, "ellipse semi-axis b must be positive and finite, got -2.5 mm")):
        with pytest.raises(vnlkit.GeometryError) as info:
            face_from_mapping(t, "joints[1].upper_face")
        assert str(info.value) == f"joints[1].upper_face: {want}"


# TENSE with a knot 1e-4 mm after its second point (on a slope between its neighbours' secants): that interval
# takes the cubic formula (p dx < 1e-3) and the others the tension one -- both in one array
MIXED = TENSE[:2] + [[1e-3 + 1e-7, 2e-5 + 1e-7 * 0.03]] + TENSE[2:]


@pytest.mark.parametrize("pts", [CUBIC, TENSE, MIXED], ids=["cubic", "tension", "mixed"])
def test_profile_on_an_array_is_the_profile_at_each_point(pts):
    # batch against a loop: eval and depth of an array (any shape, points on several intervals at once) give,
    # bit for bit, the numbers of one point at a time
    f = Profile(pts)
    if pts is MIXED:  # the case is what it says: one interval of each formula
        pd = f._p * np.diff(f._y)
        assert (pd < 1e-3).sum() == 1 and (pd >= 1e-3).sum() == len(pts) - 2
    y = np.linspace(0.0, f.half_width, 42)
    y[[5, 17]] = 1e-3 + 3e-8, 1e-3 + 7e-8  # two points inside MIXED's short interval
    y = y.reshape(6, 7)
    one = [[f.eval(np.array(v)) for v in row] for row in y]
    for q, arr in enumerate(f.eval(y)):
        assert arr.shape == (6, 7)
        np.testing.assert_array_equal(arr, [[o[q] for o in row] for row in one])
    np.testing.assert_array_equal(f.depth(-y), [[f.depth(np.array(v)) for v in row] for row in y])
    assert all(isinstance(v, np.ndarray) and v.shape == () for v in (*f.eval(np.array(1e-3)), f.depth(1e-3)))
    if pts is MIXED:
        # the short interval takes the cubic spline: h'' linear between its knots, so at its middle the mean of
        # the knots' M (the tension formula there would differ by ~(p dx)^2 / 6 ~ 2e-8 relative)
        k = int(np.flatnonzero(f._p * np.diff(f._y) < 1e-3)[0])
        mid = f.eval(np.array([(f._y[k] + f._y[k + 1]) / 2]))[2][0]
        assert mid == pytest.approx((f._M[k] + f._M[k + 1]) / 2, rel=1e-11, abs=0)


@pytest.mark.parametrize("pts", [TENSE, MILD, MIXED], ids=["tension", "mild-tension", "mixed"])
def test_profile_tension_is_the_first_of_its_grid_that_is_convex(pts):
    # the docstring's rule: the smallest tension of the grid p_q = 0.05 * 1.5**(q - 1) / mean(dx), q = 1, 2, ...
    # (p = 0 first) whose spline is convex (every M_i >= 0); so p is on the grid and the one before it is not convex
    f = Profile(pts)
    y, h = f._y, f._h
    scale = float(np.mean(np.diff(y)))
    q = math.log(f._p * scale / 0.05) / math.log(1.5) + 1
    assert q == pytest.approx(round(q), abs=1e-9) and round(q) >= 1
    before = 0.0 if round(q) == 1 else 0.05 * 1.5 ** (round(q) - 2) / scale
    assert np.min(Profile._solve_M(y, h, before)) < 0 <= np.min(f._M)
