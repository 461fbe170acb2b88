"""General rolling faces against a second, independent implementation written from docs/model.md alone.

The oracle below shares no code and no formulas' arrangement with vnlkit's ``_faces`` / ``_statics`` /
``_kinematics`` / ``_loads``; it uses only the documented model (docs/model.md sections 1, 2, 4, 5 and
docs/conventions.md) and, for a sampled ``vnlkit.Profile``, the face's shape through ``face.eval`` alone
(the tension spline is vnlkit's definition of that face).  Its route:

* faces: closed-form ``h`` and ``h'`` for circles and ellipses; arc length by adaptive
  ``scipy.integrate.quad`` of ``sqrt(1 + h'^2)`` (vnlkit: closed form / elliptic integral / Gauss-Legendre);
* contact: ``scipy.optimize.brentq`` on the lateral offset of one face, the other face's offset from the
  tangent-angle condition ``beta_L + beta_U = |phi|`` and the residual the difference of the two arc lengths
  (vnlkit: a 2-D Newton iteration);
* joint: a 4x4 matrix (rotation by phi about the rolling axis u by Rodrigues' formula, translation ``c - R p``),
  disk frames by chaining those matrices, holes and tendon lengths from the chained frames (a polyline
  through every hole exit, in-disk parts included);
* statics: the MINIMUM of the tendon potential ``V = sum_j T_j l_j`` (``minimize_scalar`` per joint, bounded to
  the contact range), polished by a root of the five-point finite-difference slope of the same ``V``
  (vnlkit: Newton on its analytic span derivatives); loaded equilibria are checked as stationary points of
  the total potential by finite differences.

Runtime about 5 s on this project's machine: the slow part, my equilibria (bounded minimisations, ~3 s for the
six layouts' 18 tension rows), is computed once per layout and cached (``my_equilibrium``); everything else
is below 0.6 s a test.
"""

from __future__ import annotations

import types
import warnings
from functools import lru_cache

import numpy as np
import pytest
from scipy import integrate, optimize, special

import vnlkit

MM = 1e-3

# --------------------------------------------------------------------------------------------- the oracle
# A face is described by a tuple: ("circle", R), ("ellipse", a, b) or ("profile", points), all in metres.


def _quad_arc(dh, y, points=None):
    """Arc length from the apex to lateral offset y >= 0: adaptive quadrature of sqrt(1 + h'^2)."""
    if y <= 0.0:
        return 0.0
    pts = None if points is None else [p for p in points if 0.0 < p < y] or None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        val, _ = integrate.quad(lambda x: np.sqrt(1.0 + dh(x) ** 2), 0.0, y, epsabs=1e-18, epsrel=1e-14,
                                limit=200, points=pts)
    return val


class OCircle:
    def __init__(self, R):
        self.R = R
        self.extent = R

    def h(self, y):
        y = abs(y)
        return self.R - np.sqrt(self.R**2 - y * y)

    def dh(self, y):
        return y / np.sqrt(self.R**2 - y * y)

    def s(self, y):
        return _quad_arc(self.dh, y)

    def y_of_beta(self, beta):  # the point whose tangent angle is beta
        return self.R * np.sin(beta)


class OEllipse:
    def __init__(self, a, b):
        self.a, self.b = a, b
        self.extent = a

    def h(self, y):
        y = abs(y)
        return self.b * (1.0 - np.sqrt(1.0 - (y / self.a) ** 2))

    def dh(self, y):
        return (self.b / self.a) * y / np.sqrt(self.a**2 - y * y)

    def s(self, y):
        return _quad_arc(self.dh, y)

    def y_of_beta(self, beta):  # tan(beta) = (b/a) y / sqrt(a^2 - y^2)
        q = (self.a / self.b) * np.tan(beta)
        return self.a * q / np.sqrt(1.0 + q * q)


class OProfile:
    """A sampled face: its shape only through vnlkit's ``face.eval`` (the spline is vnlkit's definition)."""

    def __init__(self, vface, points):
        self.v = vface
        self.knots = [float(p[0]) for p in points]
        self.extent = self.knots[-1]
        self._eval = lru_cache(maxsize=4096)(lambda y: tuple(float(x) for x in self.v.eval(y)))

    def h(self, y):
        return self._eval(abs(float(y)))[0]

    def dh(self, y):
        return self._eval(float(y))[1]

    def s(self, y):  # vnlkit's own arc length; checked against quad in test_profile_arc_length
        return self._eval(float(y))[3]

    def y_of_beta(self, beta):
        t = np.tan(beta)
        if t <= 0.0:
            return 0.0
        if t >= self.dh(self.extent):
            return self.extent
        return optimize.brentq(lambda y: self.dh(y) - t, 0.0, self.extent, xtol=1e-18, rtol=8.9e-16)


def vnl_face(spec):
    if spec[0] == "circle":
        return vnlkit.Circle(spec[1])
    if spec[0] == "ellipse":
        return vnlkit.Ellipse(spec[1], spec[2])
    return vnlkit.Profile(np.asarray(spec[1]))


def oracle_face(spec, vface):
    if spec[0] == "circle":
        return OCircle(spec[1])
    if spec[0] == "ellipse":
        return OEllipse(spec[1], spec[2])
    return OProfile(vface, spec[1])


def circle_samples(R, ymax, n=14):
    y = np.linspace(0.0, ymax, n)
    return np.c_[y, R - np.sqrt(R**2 - y**2)]


def ellipse_samples(a, b, ymax, n=14):
    y = np.linspace(0.0, ymax, n)
    return np.c_[y, b * (1.0 - np.sqrt(1.0 - (y / a) ** 2))]


def _invert_arc(face, s, ymax):
    return optimize.brentq(lambda y: face.s(y) - s, 0.0, ymax, xtol=1e-18, rtol=8.9e-16)


class OJoint:
    """Rolling contact of a lower face (top of disk k-1) on an upper face (bottom of disk k)."""

    def __init__(self, lower, upper, theta, c_lower, c_upper):
        self.lo, self.up, self.theta = lower, upper, theta
        self.ylo_max = min(c_lower, lower.extent)
        self.yup_max = min(c_upper, upper.extent)
        # lower and upper arcs end at the rims (or the face edges): the contact range is the first one reached
        s_lim = min(lower.s(self.ylo_max), upper.s(self.yup_max))
        yl = _invert_arc(lower, s_lim, self.ylo_max)
        yu = _invert_arc(upper, s_lim, self.yup_max)
        self.phi_max = np.arctan(lower.dh(yl)) + np.arctan(upper.dh(yu))
        # the profile (slow to evaluate) is the face whose offset is searched; else the lower face
        self.swap = isinstance(upper, OProfile) and not isinstance(lower, OProfile)
        self.u = np.array([np.cos(theta), np.sin(theta), 0.0])
        self.yax = np.array([-np.sin(theta), np.cos(theta), 0.0])

    def contact_offsets(self, aphi):
        """(y_L, y_U) >= 0 of the contact at |phi| = aphi: equal arcs, tangent angles summing to |phi|."""
        if aphi == 0.0:
            return 0.0, 0.0
        one, two, ymax = (self.up, self.lo, self.yup_max) if self.swap else (self.lo, self.up, self.ylo_max)

        def other(y1):
            b2 = aphi - np.arctan(one.dh(y1))
            return two.y_of_beta(b2) if b2 > 0.0 else 0.0

        y1 = optimize.brentq(lambda y: two.s(other(y)) - one.s(y), 0.0, ymax, xtol=1e-18, rtol=8.9e-16)
        y2 = other(y1)
        return (y2, y1) if self.swap else (y1, y2)

    def planar(self, phi):
        """Contact point c (lower apex frame), p (upper apex frame), upper apex t, all as (y, z)."""
        yl, yu = self.contact_offsets(abs(phi))
        sg = -np.sign(phi)
        c = np.array([sg * yl, -self.lo.h(yl)])
        p = np.array([sg * yu, self.up.h(yu)])
        R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
        return c, p, c - R @ p

    def matrix(self, phi):
        """4x4 pose of the upper disk's bottom apex in the lower disk's top-apex frame."""
        _, _, t = self.planar(phi)
        u = self.u
        K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        A = np.eye(4)
        A[:3, :3] = np.eye(3) + np.sin(phi) * K + (1 - np.cos(phi)) * K @ K
        A[:3, 3] = t[0] * self.yax + t[1] * np.array([0.0, 0.0, 1.0])
        return A

    def contact_point3(self, phi):
        c, _, _ = self.planar(phi)
        return c[0] * self.yax + c[1] * np.array([0.0, 0.0, 1.0])


def _tz(z):
    A = np.eye(4)
    A[2, 3] = z
    return A


class Oracle:
    """The whole manipulator, built from the same specification as the vnlkit one."""

    def __init__(self, spec):
        self.spec = spec
        self.L = np.asarray(spec["L"], float)
        self.c = np.asarray(spec["c"], float)
        self.theta = np.asarray(spec["theta"], float)
        self.tau = np.asarray(spec["tau"], float)
        self.d = np.asarray(spec["d"], float)
        self.ends = np.asarray(spec["ends"], int)
        self.n = len(self.theta)
        vf = [(vnl_face(lo), vnl_face(up)) for lo, up in spec["faces"]]
        self.vfaces = vf
        self.joints = []
        for k, (lo, up) in enumerate(spec["faces"], start=1):
            olo, oup = oracle_face(lo, vf[k - 1][0]), oracle_face(up, vf[k - 1][1])
            self.joints.append(OJoint(olo, oup, self.theta[k - 1], self.c[k - 1], self.c[k]))
        # y_jk = d_j sin(tau_j - theta_k)
        self.y = self.d[:, None] * np.sin(self.tau[:, None] - self.theta[None, :])

    def manipulator(self, masses=None):
        return vnlkit.Manipulator(disk_lengths=self.L, disk_radii=self.c, joint_orientations=self.theta,
                                  curve_radii=None, tendon_angles=self.tau, tendon_offsets=self.d,
                                  tendon_end_disks=self.ends, disk_masses=masses, faces=self.vfaces)

    # ---- kinematics
    def chain(self, phi):
        """World poses of every disk's bottom apex B, mid-length frame D and top apex Tp, (n+1, 4, 4) each."""
        B, D, Tp = [np.eye(4)], [_tz(self.L[0] / 2)], [_tz(self.L[0])]
        for k in range(1, self.n + 1):
            Bk = Tp[-1] @ self.joints[k - 1].matrix(phi[k - 1])
            B.append(Bk)
            D.append(Bk @ _tz(self.L[k] / 2))
            Tp.append(Bk @ _tz(self.L[k]))
        return np.array(B), np.array(D), np.array(Tp)

    def holes(self, phi, chain=None):
        """(n_tendons, n_joints, 2, 3): exit on top of disk k-1, entry on the bottom of disk k (NaN if not crossed)."""
        B, _, Tp = self.chain(phi) if chain is None else chain
        out = np.full((len(self.tau), self.n, 2, 3), np.nan)
        for j in range(len(self.tau)):
            lat = self.d[j] * np.array([np.cos(self.tau[j]), np.sin(self.tau[j])])
            for k in range(1, self.ends[j] + 1):
                J = self.joints[k - 1]
                yk = self.y[j, k - 1]
                out[j, k - 1, 0] = (Tp[k - 1] @ [lat[0], lat[1], -J.lo.h(yk), 1.0])[:3]
                out[j, k - 1, 1] = (B[k] @ [lat[0], lat[1], J.up.h(yk), 1.0])[:3]
        return out

    def tendon_lengths(self, phi, chain=None):
        """Polyline through base bottom, every exit and entry, and the knot on the top face of the end disk."""
        ch = self.chain(phi) if chain is None else chain
        H = self.holes(phi, ch)
        out = np.zeros(len(self.tau))
        for j, e in enumerate(self.ends):
            lat = self.d[j] * np.array([np.cos(self.tau[j]), np.sin(self.tau[j])])
            top = 0.0 if e == self.n else -self.joints[e].lo.h(self.d[j] * np.sin(self.tau[j] - self.theta[e]))
            pts = [np.array([lat[0], lat[1], 0.0])]
            for k in range(e):
                pts += [H[j, k, 0], H[j, k, 1]]
            pts.append((ch[2][e] @ [lat[0], lat[1], top, 1.0])[:3])
            out[j] = np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))
        return out

    # ---- statics
    def joint_potential(self, k, T, phi):
        """sum_j T_j (span length at joint k), in disk k-1's top-apex frame (the in-disk parts are constant)."""
        J = self.joints[k - 1]
        A = J.matrix(phi)
        V = 0.0
        for j in np.nonzero(self.ends >= k)[0]:
            lat = self.d[j] * np.array([np.cos(self.tau[j]), np.sin(self.tau[j])])
            yk = self.y[j, k - 1]
            lo = np.array([lat[0], lat[1], -J.lo.h(yk)])
            up = (A @ [lat[0], lat[1], J.up.h(yk), 1.0])[:3]
            V += T[j] * np.linalg.norm(up - lo)
        return V

    def joint_equilibrium(self, k, T, polish=True):
        """argmin over phi_k of the joint's tendon potential, inside 0.95 of its contact range: the global minimum
        (vnlkit's documented choice where a joint has more than one stable balance), found from the lowest of
        401 grid values and a bounded minimisation in the two grid cells around it."""
        V = lambda p: self.joint_potential(k, T, p)
        b = 0.95 * self.joints[k - 1].phi_max
        grid = np.linspace(-b, b, 401)
        i = int(np.argmin([V(p) for p in grid]))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        phi0 = optimize.minimize_scalar(V, bounds=(lo, hi), method="bounded", options=dict(xatol=1e-9)).x
        if not polish:
            return phi0
        h = 1e-4  # five-point slope of V: truncation ~h^4 V^(5)/30, negligible; round-off ~1e-11 N m
        dV = lambda p: (V(p - 2 * h) - 8 * V(p - h) + 8 * V(p + h) - V(p + 2 * h)) / (12 * h)
        w = 1e-6
        while np.sign(dV(phi0 - w)) == np.sign(dV(phi0 + w)):
            w *= 10
        return optimize.brentq(dV, phi0 - w, phi0 + w, xtol=1e-15)

    def equilibrium(self, T, polish=True):
        return np.array([self.joint_equilibrium(k, T, polish) for k in range(1, self.n + 1)])

    def total_potential(self, phi, T, masses, g, F):
        """sum_j T_j l_j - sum_i m_i g . p_i - F . p_tip: tendons, disk masses at mid-length, tip force."""
        ch = self.chain(phi)
        V = float(np.dot(T, self.tendon_lengths(phi, ch)))
        V -= sum(masses[i] * np.dot(g, ch[1][i][:3, 3]) for i in range(1, self.n + 1))
        V -= float(np.dot(F, ch[2][-1][:3, 3]))
        return V


# --------------------------------------------------------------------------------------------- layouts
def C(r_mm):
    return ("circle", r_mm * MM)


def E(a_mm, b_mm):
    return ("ellipse", a_mm * MM, b_mm * MM)


def _spec(faces, theta_deg, tau_deg, d_mm, ends, c_mm=4.5, L_mm=12.0):
    n = len(faces)
    return dict(faces=faces, theta=np.radians(theta_deg), tau=np.radians(tau_deg), d=np.asarray(d_mm) * MM,
                ends=ends, c=np.full(n + 1, c_mm * MM), L=np.full(n + 1, L_mm * MM))


def _layouts():
    rng = np.random.default_rng(20261213)
    out = {}
    # planar, unequal circles; one tendon knotted on an intermediate disk
    out["planar-circles"] = _spec([(C(5), C(8)), (C(9), C(6)), (C(7), C(7.5)), (C(6), C(10))],
                                  [0, 0, 0, 0], [90, 270, 90], [3.5, 3.5, 2.5], [4, 4, 2])
    # alternating 0/90, ellipse/ellipse (flat b < a and pointed b > a)
    out["alternating-ellipses"] = _spec([(E(7, 4), E(6, 9)), (E(8, 5), E(8, 5)), (E(6, 6.5), E(9, 3)),
                                         (E(7, 10), E(6, 4))], [0, 90, 0, 90], [0, 90, 180, 270, 45, 225],
                                        [3.2, 3.2, 3.2, 3.2, 2.0, 2.0], [4, 4, 4, 4, 2, 2])
    # random orientations, circle/ellipse mixed both ways
    out["random-mixed"] = _spec([(C(6), E(7, 4)), (E(6, 8), C(9)), (C(7), C(5.5)), (E(7, 5), E(5.5, 6)),
                                 (C(8), E(8, 3))], rng.uniform(-180, 180, 5), rng.uniform(-180, 180, 3),
                                rng.uniform(1.5, 3.5, 3), [5, 3, 4])
    # sampled profiles (a circle and an ellipse) against circles and ellipses, alternating
    out["profiles"] = _spec([(("profile", circle_samples(7 * MM, 5 * MM)), C(6)),
                             (E(7, 5), ("profile", ellipse_samples(6.5 * MM, 4.5 * MM, 5 * MM)))],
                            [0, 90], [0, 90, 180, 270], [3.0] * 4, [2, 2, 2, 2])
    # spatial, random orientations, two segments of different faces
    seg1 = [(E(6, 4), E(7, 6))] * 3
    seg2 = [(C(6), E(6.5, 8))] * 3
    out["two-segments"] = _spec(seg1 + seg2, np.r_[rng.uniform(-180, 180, 3), rng.uniform(-180, 180, 3)],
                                [10, 130, 250, 70, 190, 310], [3.0, 3.0, 3.0, 2.0, 2.0, 2.0], [3, 3, 3, 6, 6, 6])
    # equal circles given as faces (third route: the README's closed form), alternating 0/90
    out["equal-circles"] = _spec([(C(6), C(6)), (C(8), C(8)), (C(5), C(5))], [0, 90, 0],
                                 [0, 90, 180, 270], [3.5, 3.0, 2.5, 3.2], [3, 3, 3, 2])
    return out


LAYOUTS = _layouts()
_ORACLES = {}


def oracle(name) -> Oracle:
    if name not in _ORACLES:
        _ORACLES[name] = Oracle(LAYOUTS[name])
    return _ORACLES[name]


def tensions(name, rows=3):
    o = oracle(name)
    seed = sum(ord(ch) for ch in name)  # stable across runs (str hash is salted)
    return np.random.default_rng(seed).uniform(0.5, 3.0, (rows, len(o.tau)))


_EQ = {}


def my_equilibrium(name):
    """(tensions (rows, n_tendons), my angles (rows, n_joints)), computed once per layout."""
    if name not in _EQ:
        T = tensions(name)
        _EQ[name] = (T, np.array([oracle(name).equilibrium(t) for t in T]))
    return _EQ[name]


# --------------------------------------------------------------------------------------------- the oracle, checked
def test_oracle_arc_lengths_third_route():
    """quad arc lengths against closed forms: R asin(y/R) and a E(t | 1 - b^2/a^2) (scipy.special)."""
    for R in (5 * MM, 9 * MM):
        for y in (0.5 * MM, 3 * MM, 4.5 * MM):
            assert abs(OCircle(R).s(y) - R * np.arcsin(y / R)) < 1e-17  # measured <= 8.7e-19 m
    for a, b in ((7 * MM, 4 * MM), (6 * MM, 9 * MM)):
        for y in (0.5 * MM, 3 * MM, 4.5 * MM):
            t = np.arcsin(y / a)
            assert abs(OEllipse(a, b).s(y) - a * special.ellipeinc(t, 1 - b**2 / a**2)) < 1e-17  # measured <= 8.7e-19 m


def test_profile_arc_length_and_shape():
    """A Profile's eval: arc length = quad of sqrt(1 + h'^2) of its own slope; close to the sampled circle."""
    R = 7 * MM
    pts = circle_samples(R, 5 * MM)
    face = vnlkit.Profile(pts)
    o = OProfile(face, pts)
    for y in np.linspace(0.1, 4.99, 12) * MM:
        # measured <= 8.7e-19 m: vnlkit's Gauss-Legendre arc length is consistent with its own h'
        assert abs(_quad_arc(o.dh, y, points=o.knots) - o.s(y)) < 1e-17
        # the spline through circle samples 0.38 mm apart (on a 2001-point grid): measured <= 2.2e-9 m up to
        # 3.3 mm, up to 4.4e-7 m (at 4.86 mm) in the last intervals, where h'''' grows and the end condition acts
        assert abs(o.h(y) - OCircle(R).h(y)) < 1e-6


def test_oracle_unequal_circles_third_route():
    """Two circles R_L, R_U: the line of centres turns by phi R_U/(R_L+R_U) about the lower centre."""
    for RL, RU in ((5 * MM, 8 * MM), (9 * MM, 6 * MM), (6 * MM, 6 * MM)):
        J = OJoint(OCircle(RL), OCircle(RU), 0.3, 4.5 * MM, 4.5 * MM)
        for phi in (-0.7, -0.2, 0.1, 0.6):
            _, _, t = J.planar(phi)
            rot = lambda a: np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            cu = np.array([0.0, -RL]) + (RL + RU) * rot(phi * RU / (RL + RU)) @ [0.0, 1.0]
            ref = cu - rot(phi) @ [0.0, RU]
            assert np.max(np.abs(t - ref)) < 1e-17  # measured <= 2.4e-18 m
            yl, yu = J.contact_offsets(abs(phi))
            s = abs(phi) * RL * RU / (RL + RU)
            # measured <= 8.7e-19 m
            assert abs(RL * np.arcsin(yl / RL) - s) < 1e-17 and abs(RU * np.arcsin(yu / RU) - s) < 1e-17
        if RL == RU:  # the documented contact range of equal circles, 2 asin(c / r)
            assert abs(J.phi_max - 2 * np.arcsin(4.5 * MM / RL)) < 1e-13


def test_oracle_equal_circles_closed_form():
    """My minimum of V for equal circles vs the README's closed form tan(phi/2) = -sum T y / sum T sqrt(r^2-y^2)."""
    o = oracle("equal-circles")
    T, mine = my_equilibrium("equal-circles")
    for t, phi in zip(T, mine):
        for k in range(o.n):
            r = LAYOUTS["equal-circles"]["faces"][k][0][1]
            sel = o.ends >= k + 1
            y = o.y[sel, k]
            ref = 2 * np.arctan(-np.sum(t[sel] * y) / np.sum(t[sel] * np.sqrt(r**2 - y**2)))
            assert abs(phi[k] - ref) < 1e-9  # measured <= 2.7e-12 rad (finite-difference polish of the minimum)


# --------------------------------------------------------------------------------------------- vnlkit vs the oracle
@pytest.mark.parametrize("name", list(LAYOUTS))
def test_kinematics_at_random_angles(name):
    """Disk poses, tip pose, hole positions and tendon lengths at random angles inside the contact range."""
    o = oracle(name)
    m = o.manipulator()
    rng = np.random.default_rng(len(name))
    for _ in range(3):
        phi = rng.uniform(-0.7, 0.7, o.n) * np.array([J.phi_max for J in o.joints])
        B, D, Tp = o.chain(phi)
        # measured <= 3.3e-16 (poses, rotation and m), 1.4e-17 m (holes) on every layout
        np.testing.assert_allclose(vnlkit.disk_poses(m, phi), D, rtol=0, atol=1e-13)
        np.testing.assert_allclose(vnlkit.tip_pose(m, phi), Tp[-1], rtol=0, atol=1e-13)
        np.testing.assert_allclose(vnlkit.hole_positions(m, phi), o.holes(phi), rtol=0, atol=1e-13)
        # brief: 1e-9 m; measured <= 4.2e-17 m
        np.testing.assert_allclose(vnlkit.tendon_lengths(m, phi), o.tendon_lengths(phi), rtol=0, atol=1e-12)
    # straight: every tendon as long as the disks it passes less the face depth at its knot (measured: equal)
    np.testing.assert_allclose(vnlkit.tendon_lengths(m, np.zeros(o.n)), o.tendon_lengths(np.zeros(o.n)),
                               rtol=0, atol=1e-15)


def my_stiffness(o, k, T, phi, h=1e-4):
    """V_k'' by a five-point second difference of my potential (round-off ~5e-18 J / h^2 ~ 5e-10 N m/rad)."""
    V = lambda p: o.joint_potential(k, T, p)
    return (-V(phi + 2 * h) + 16 * V(phi + h) - 30 * V(phi) + 16 * V(phi - h) - V(phi - 2 * h)) / (12 * h**2)


def tie_resolved(o, T, phi, mine, rel=1e-6):
    """vnlkit's angles, with each joint where it and my argmin disagree (> 1e-7 rad) replaced by mine when both
    are minima of my potential (slope ~0, V'' > 0) whose values tie within ``rel`` -- and only then.

    Two minima of one joint's potential can lie closer than the decoupled solver's finer scan resolves (a
    single tendon nearly closing its span: random-mixed joint 5, minima 0.4211 and 0.4270 rad, V equal to
    5.8e-7 relative, the finer scan's spacing 0.0064 rad); vnlkit then returns one of the two (a known gap,
    docs/testing.md), the oracle the other.
    """
    out = np.array(phi, dtype=float)
    for i, t in enumerate(T):
        for k in range(1, o.n + 1):
            a, b = out[i, k - 1], mine[i, k - 1]
            if abs(a - b) <= 1e-7:
                continue
            V = lambda x: o.joint_potential(k, t, x)
            h = 1e-6
            slope_scale = np.sum((t * o.d)[o.ends >= k])
            for x in (a, b):
                assert abs(V(x + h) - V(x - h)) / (2 * h) < 1e-9 * slope_scale, ("not a balance", i, k, x)
                assert my_stiffness(o, k, t, x) > 0, ("not a minimum", i, k, x)
            assert abs(V(a) - V(b)) <= rel * abs(V(b)), ("not a tie", i, k, V(a), V(b))
            out[i, k - 1] = b
    return out


@pytest.mark.parametrize("name", list(LAYOUTS))
def test_equilibrium_against_minimum_of_potential(name):
    """vnlkit's angles = my argmin of V (1e-7 rad, brief; and as a moment), tip pose (1e-7 m), stiffness = V''."""
    o = oracle(name)
    m = o.manipulator()
    T, mine = my_equilibrium(name)
    res = vnlkit.solve(m, T)
    assert res.valid.all()
    # brief: 1e-7 rad.  Measured <= 3e-12 rad on 23 of the 24 joints of the six layouts, except two where the
    # error is this oracle's, as a 40-digit mpmath solution of the same model (a diagnostic, not in the suite)
    # shows: random-mixed joint 5, crossed by one tendon only (K = 2.9e-5 N m/rad): vnlkit 2.3e-14 rad from
    # the exact root, mine 8.1e-10 (my slope's round-off ~2e-14 N m over that small K); two-segments joint 3,
    # where two tendons pass within 0.3 mm of the contact (V nearly kinked, large fifth derivative): vnlkit
    # 6.8e-16 rad from it, mine 5.7e-11 (the five-point slope's truncation at h = 1e-4).
    phi = tie_resolved(o, T, res.joint_angles, mine)
    np.testing.assert_allclose(phi, mine, rtol=0, atol=1e-7)
    K = vnlkit.joint_stiffness(m, T)
    for i, t in enumerate(T):
        for k in range(1, o.n + 1):
            Kk = my_stiffness(o, k, t, res.joint_angles[i, k - 1])
            moment_scale = np.sum((t * o.d)[o.ends >= k])
            # the angle difference as a moment, K dphi: measured <= 1.0e-10 of sum T d (two-segments joint 3,
            # above), <= 3.5e-12 elsewhere
            assert Kk * abs(phi[i, k - 1] - mine[i, k - 1]) < 1e-9 * moment_scale, (i, k)
            # vnlkit's stiffness (diagonal without loads) = my V'', compared on the joint's moment scale sum T d
            # (per rad).  Measured <= 1.4e-7 relative to K itself except at random-mixed joint 5 (K = 1.7e-5 to
            # 3.4e-5 N m/rad), where my finite difference is off by 3.4e-6 to 5.1e-5 of K while mpmath (40
            # digits) puts vnlkit's within 3.2e-12 of the exact V''; on the sum T d scale: <= 2.0e-7
            assert abs(K[i, k - 1, k - 1] - Kk) < 1e-6 * moment_scale, (i, k, K[i, k - 1, k - 1], Kk)
        # brief: 1e-7 m (and 1e-7 in the rotation); measured <= 6.4e-10 in the rotation and 6.9e-12 m, from my
        # 8.1e-10 rad at random-mixed joint 5 (above); <= 5.6e-11 on the other layouts
        np.testing.assert_allclose(res.tip_pose[i], o.chain(res.joint_angles[i])[2][-1], rtol=0, atol=1e-8)
    offdiag = K - np.einsum("...ij,ij->...ij", K, np.eye(o.n))
    assert np.all(offdiag == 0.0)  # the joints decouple without loads


def test_unpolished_minimum():
    """The bare bounded minimisation (no finite-difference polish) lands within 1e-7 rad of vnlkit."""
    for name in ("planar-circles", "alternating-ellipses"):
        o = oracle(name)
        T, _ = my_equilibrium(name)
        raw = o.equilibrium(T[0], polish=False)
        # measured <= 1.6e-8 rad: ~sqrt(2 eps V / V''), the limit of minimising a double-precision function
        # (a poorly conditioned joint, e.g. random-mixed joint 5 with K = 2.9e-5 N m/rad, is off by 2.4e-7)
        np.testing.assert_allclose(vnlkit.solve(o.manipulator(), T[0]).joint_angles, raw, rtol=0, atol=1e-7)


@pytest.mark.parametrize("name", ["planar-circles", "alternating-ellipses", "random-mixed", "profiles",
                                  "two-segments"])
def test_moment_about_every_contact_line(name):
    """At vnlkit's equilibrium, the spans at joint k have zero moment about MY contact line (vnlkit's holes)."""
    o = oracle(name)
    m = o.manipulator()
    T = tensions(name)
    res = vnlkit.solve(m, T)

    def relative_moment(t, phi, k):
        H = vnlkit.hole_positions(m, phi)
        _, _, Tp = o.chain(phi)
        J = o.joints[k - 1]
        c = (Tp[k - 1] @ np.r_[J.contact_point3(phi[k - 1]), 1.0])[:3]
        axis = Tp[k - 1][:3, :3] @ J.u
        moment, scale = 0.0, 0.0
        for j in np.nonzero(o.ends >= k)[0]:
            lo, up = H[j, k - 1, 0], H[j, k - 1, 1]
            f = t[j] * (lo - up) / np.linalg.norm(lo - up)  # on the upper disk, toward the lower hole
            moment += axis @ np.cross(up - c, f)
            scale += t[j] * o.d[j]
        return moment / scale

    for i, t in enumerate(T):
        for k in range(1, o.n + 1):
            # brief: 1e-8 relative; measured <= 5.1e-15 relative on every layout
            assert abs(relative_moment(t, res.joint_angles[i], k)) < 1e-12, (name, i, k)
    # the check has teeth: joint 1 turned 1e-6 rad off its equilibrium leaves K 1e-6 / sum T d, measured 1e-6
    off = res.joint_angles[0] + np.r_[1e-6, np.zeros(o.n - 1)]
    assert abs(relative_moment(T[0], off, 1)) > 1e-8


def test_curve_radius_equals_equal_circle_faces():
    """curve_radii=r and faces=[(Circle(r), Circle(r))] are the same manipulator: exactly equal arrays."""
    o = oracle("equal-circles")
    radii = [f[0][1] for f in LAYOUTS["equal-circles"]["faces"]]
    a = o.manipulator(masses=np.full(o.n + 1, 1.2e-3))
    b = a.replace(curve_radii=radii)
    assert b.faces is not None and np.array_equal(a.curve_radii, b.curve_radii)
    T, _ = my_equilibrium("equal-circles")
    loads = vnlkit.Loads(gravity=(0.0, -9.81, 0.0), tip_force=(0.01, 0.0, 0.0))
    for kw in (dict(), dict(method="recursion"), dict(loads=loads)):
        ra, rb = vnlkit.solve(a, T, **kw), vnlkit.solve(b, T, **kw)
        for attr in ("joint_angles", "tip_pose", "disk_poses", "contact_forces", "contact_moments"):
            assert np.array_equal(getattr(ra, attr), getattr(rb, attr)), (kw, attr)
    phi = vnlkit.solve(a, T).joint_angles
    for f in (vnlkit.hole_positions, vnlkit.tendon_lengths, vnlkit.tip_pose):
        assert np.array_equal(f(a, phi), f(b, phi), equal_nan=True)
    assert np.array_equal(vnlkit.joint_stiffness(a, T), vnlkit.joint_stiffness(b, T))


def _fd_gradient(W, phi, h=1e-4):
    """Five-point central differences of W along every joint angle."""
    grad = np.zeros(len(phi))
    for k in range(len(phi)):
        e = np.zeros(len(phi))
        e[k] = h
        grad[k] = (W(phi - 2 * e) - 8 * W(phi - e) + 8 * W(phi + e) - W(phi + 2 * e)) / (12 * h)
    return grad


@pytest.mark.parametrize("name", ["alternating-ellipses", "two-segments"])
def test_whole_tendon_potential_is_stationary_without_loads(name):
    """Decoupling, checked on the whole chain: sum_j T_j l_j (full tendon lengths) is stationary at vnlkit's angles."""
    o = oracle(name)
    T = tensions(name)[0]
    phi = vnlkit.solve(o.manipulator(), T).joint_angles
    grad = _fd_gradient(lambda p: float(np.dot(T, o.tendon_lengths(p))), phi)
    # measured <= 5.0e-11 of sum T d (round-off of l ~ 0.05 m over h); every angle 1e-6 rad off: 1.6e-6
    assert np.max(np.abs(grad)) < 1e-9 * np.sum(T * o.d), grad


@pytest.mark.parametrize("name", ["random-mixed", "two-segments", "profiles"])
def test_loaded_equilibrium_is_stationary_for_my_potential(name):
    """Gravity + tip force: vnlkit's loaded angles make my total potential stationary (finite differences)."""
    o = oracle(name)
    masses = np.linspace(1.0, 1.6, o.n + 1) * 1e-3  # kg
    m = o.manipulator(masses=masses)
    T = tensions(name)[0]
    g, F = np.array([0.0, -9.81, -3.0]), np.array([0.02, -0.015, 0.01])
    res = vnlkit.solve(m, T, loads=vnlkit.Loads(gravity=tuple(g), tip_force=tuple(F)))
    assert res.converged and res.stable
    phi = res.joint_angles
    free = my_equilibrium(name)[1][0]
    assert np.max(np.abs(phi - free)) > 0.02  # the loads matter (measured 0.029 to 0.118 rad)
    grad = _fd_gradient(lambda p: o.total_potential(p, T, masses, g, F), phi)
    L = o.L.sum()
    scale = np.sum(T * o.d) + np.sum(masses[1:]) * np.linalg.norm(g) * L + np.linalg.norm(F) * L
    # brief: "small relative to its scale"; measured <= 2.1e-11 relative (finite-difference round-off of
    # W ~ 0.3-0.5 J); an angle 1e-6 rad off gives 1e-6, so this resolves ~1e-9 rad
    assert np.max(np.abs(grad)) < 1e-9 * scale, (grad, scale)


@pytest.mark.parametrize("name", list(LAYOUTS))
def test_recursion_matches_default(name):
    """solve(method="recursion") vs the default on general faces: angles 1e-10 rad, contact loads."""
    m = oracle(name).manipulator()
    T = tensions(name, rows=4)
    a, b = vnlkit.solve(m, T), vnlkit.solve(m, T, method="recursion")
    tie = np.abs(b.joint_angles - a.joint_angles) > 1e-10
    if name == "random-mixed":  # joint 5's two tied minima (tie_resolved): the recursion may take the other
        assert not tie[:, :4].any()
        o = oracle(name)
        tie_resolved(o, T, a.joint_angles, b.joint_angles)  # both balances, tied in V; raises otherwise
        a_phi = np.where(tie, b.joint_angles, a.joint_angles)
    else:
        a_phi = a.joint_angles
    np.testing.assert_allclose(b.joint_angles, a_phi, rtol=0, atol=1e-10)  # measured <= 4.9e-14 rad
    if tie.any():  # the contact loads of the default path at the recursion's angles, as the default computes them
        f, mo = vnlkit.contact_loads(m, T, b.joint_angles)
        a = types.SimpleNamespace(contact_forces=f, contact_moments=mo)
    scale = T.sum(axis=-1)[:, None, None]
    # measured <= 6.9e-13 N per N of tension (forces) and 2.1e-15 m (moments per N)
    np.testing.assert_allclose(b.contact_forces / scale, a.contact_forces / scale, rtol=0, atol=1e-11)
    np.testing.assert_allclose(b.contact_moments / scale, a.contact_moments / scale, rtol=0, atol=1e-14)
