"""Rolling faces and the rolling joint: the one place that knows a joint's shape.

A joint's two faces (the top face of disk ``k-1`` and the bottom face of disk
``k``) are convex profiles in the plane normal to the joint's rolling axis,
extruded along that axis.  Each is symmetric about the disk axis and described
by its depth ``h(y) >= 0`` below (lower face) or above (upper face) its apex at
lateral offset ``y`` from the axis:

* :class:`Circle` -- ``h = R - sqrt(R^2 - y^2)`` (the paper's faces);
* :class:`Ellipse` -- semi-axis ``a`` across the face, ``b`` along the disk axis;
* :class:`Profile` -- sampled points ``(y_i, h_i)``, interpolated by a convex
  C2 tension spline through every point.

Rolling without slip means equal arc lengths from the two apexes: at joint
angle ``phi`` the contact lies at arc length ``s`` from both apexes, on the
side ``-sign(phi) y``, where the tangent angles add up,
``beta_L(s) + beta_U(s) = |phi|``.  From that contact point (``c`` in the lower
apex frame, ``p`` in the upper) the upper apex sits at ``t = c - R(phi) p``.
Everything else follows: the span of a tendon at offset ``y`` is the distance
between its hole exits ``(y, -h_L(y))`` and ``t + R(phi) (y, h_U(y))``; its rate
is the moment arm about the contact line (the instantaneous axis), and so on
(derivations in ``docs/model.md``).  Two equal circles reduce to the closed
forms used everywhere else in vnlkit, which stay the fast path.

The functions here work in a joint's 2-D plane: coordinates ``(y, z)`` with
``y`` along ``(-sin theta, cos theta, 0)`` and ``z`` along the disk axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ._errors import GeometryError, ShapeError, as_real_array

_SIZE = (1e-9, 10.0)  # m, as vnlkit._geometry.LENGTH_RANGE
#: points of a joint's contact range scanned for the minima of its potential (general faces; the statics'
#: numpy reference and the compiled kernel scan the same grid)
SCAN_POINTS = 33


def _size_ok(v, what):
    if not (math.isfinite(v) and v > 0):
        # in mm, as the range message below and the file keys (``radius_mm``): a file's -7.25 reads back as -7.25
        raise GeometryError(f"{what} must be positive and finite, got {f'{v * 1e3:g} mm' if math.isfinite(v) else v}")
    if not _SIZE[0] <= v <= _SIZE[1]:
        raise GeometryError(f"{what} {v * 1e3:.6g} mm is outside vnlkit's range {_SIZE[0] * 1e3:g} .. "
                            f"{_SIZE[1] * 1e3:g} mm")

__all__ = ["Circle", "Ellipse", "Profile", "Face", "face_from_mapping", "face_to_mapping", "JointShape",
           "span_terms", "rolling_transforms", "contact_geometry", "pair_length_change"]


def _mm(x) -> float:
    """m -> mm to 12 significant digits (for display and JSON; files use the exact writer in ``_io``)."""
    return float(f"{x * 1e3:.12g}")


@lru_cache(maxsize=4)
def _gauss(order):
    x, w = np.polynomial.legendre.leggauss(order)
    return x, w


class Face:
    """A convex, symmetric rolling face (base class; see :class:`Circle`, :class:`Ellipse`, :class:`Profile`).

    Subclasses give ``half_width`` (m: the largest ``|y|`` the face covers),
    ``apex_radius`` (m: radius of curvature at the apex) and ``eval(y)``.
    """

    kind = "face"
    half_width: float
    apex_radius: float

    def eval(self, y):  # pragma: no cover - abstract
        """``h, h', h'', s`` at ``0 <= y < half_width``: depth, slope, second derivative, arc length from the apex."""
        raise NotImplementedError

    def depth(self, y):
        """Depth ``h(|y|)`` below the apex, m (for ``|y|`` beyond the face: its depth at the edge)."""
        ya = np.minimum(np.abs(np.asarray(y, float)), self.half_width)
        return self.eval(ya)[0]

    def arc_inverse(self, s):
        """``y`` with arc length ``s`` from the apex (``0 <= s``), by Newton from a circle guess."""
        s = np.asarray(s, float)
        R = self.apex_radius
        y = R * np.sin(np.minimum(s / R, np.pi / 2 * 0.999))
        y = np.minimum(y, self.half_width * (1 - 1e-12))
        for _ in range(40):
            h, h1, _, si = self.eval(y)
            dy = (si - s) / np.sqrt(1 + h1 * h1)
            y = np.clip(y - dy, 0.0, self.half_width * (1 - 1e-12))
            if np.all(np.abs(dy) <= 1e-15 * (1 + np.abs(y))):
                break
        return y

    def mapping(self) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self) -> str:
        """A short label in mm, e.g. ``circle r 6``."""
        if isinstance(self, Circle):
            return f"circle r {self.radius * 1e3:g}"
        if isinstance(self, Ellipse):
            return f"ellipse {self.a * 1e3:g} x {self.b * 1e3:g}"
        return f"profile {len(self.points)} pts to {self.half_width * 1e3:g}"


@dataclass(frozen=True)
class Circle(Face):
    """A circular face of radius ``radius`` (m), as in the paper.

    Where the radius is smaller than the disk, the face is the circle within
    ``|y| < radius`` and a vertical shoulder beyond (as vnlkit has always taken it).
    """

    radius: float
    kind = "circle"

    def __post_init__(self):
        _size_ok(self.radius, "circle radius")
        object.__setattr__(self, "radius", float(self.radius))

    @property
    def half_width(self):
        return self.radius

    @property
    def apex_radius(self):
        return self.radius

    def eval(self, y):
        R = self.radius
        y = np.asarray(y, float)
        q = np.sqrt(np.maximum(R * R - y * y, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            h1 = y / q
            h2 = R * R / q ** 3
        return R - q, h1, h2, R * np.arcsin(np.minimum(y / R, 1.0))

    def depth(self, y):
        R = self.radius
        y = np.asarray(y, float)
        return R - np.sqrt(np.maximum(R * R - y * y, 0.0))

    def arc_inverse(self, s):
        return self.radius * np.sin(np.minimum(np.asarray(s, float) / self.radius, np.pi / 2))

    def mapping(self):
        return {"radius_mm": _mm(self.radius)}


@dataclass(frozen=True)
class Ellipse(Face):
    """An elliptical face: semi-axis ``a`` (m) across the face, ``b`` (m) along the disk axis; apex at the end of b."""

    a: float
    b: float
    kind = "ellipse"

    def __post_init__(self):
        for name in ("a", "b"):
            v = getattr(self, name)
            _size_ok(v, f"ellipse semi-axis {name}")
            object.__setattr__(self, name, float(v))

    @property
    def half_width(self):
        return self.a

    @property
    def apex_radius(self):
        return self.a * self.a / self.b

    def eval(self, y):
        from scipy.special import ellipeinc

        a, b = self.a, self.b
        y = np.asarray(y, float)
        st = np.minimum(y / a, 1.0)
        t = np.arcsin(st)
        ct = np.sqrt(np.maximum(1.0 - st * st, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            h1 = (b / a) * st / ct
            h2 = b / (a * a * ct ** 3)
        # arc length: integral of sqrt(a^2 cos^2 t + b^2 sin^2 t) dt = a E(t | 1 - b^2/a^2)
        s = a * ellipeinc(t, 1.0 - (b / a) ** 2)
        return b * (1.0 - ct), h1, h2, s

    def mapping(self):
        return {"ellipse_mm": [_mm(self.a), _mm(self.b)]}


def _tension_coeffs(dx, p):
    """``e = coth(p dx)/p - 1/(p^2 dx)`` and ``f = 1/(p^2 dx) - 1/(p sinh(p dx))`` (cubic limits dx/3, dx/6)."""
    z = p * dx
    if z < 1e-3:
        return dx / 3 - dx * z * z / 45, dx / 6 - 7 * dx * z * z / 360
    q = math.exp(-2 * z)  # coth z = (1 + q)/(1 - q), 1/sinh z = 2 sqrt(q)/(1 - q): no overflow at any tension
    return (1 + q) / ((1 - q) * p) - 1 / (p * z), 1 / (p * z) - 2 * math.exp(-z) / ((1 - q) * p)


def _sinh_ratio(x, z, den):
    """``sinh(x) / sinh(z)`` for ``0 <= x <= z`` without overflow; ``den = 1 - exp(-2 z)``."""
    return np.exp(x - z) * (1 - np.exp(-2 * x)) / den


def _cosh_ratio(x, z, den):
    """``cosh(x) / sinh(z)`` for ``0 <= x <= z`` without overflow; ``den = 1 - exp(-2 z)``."""
    return np.exp(x - z) * (1 + np.exp(-2 * x)) / den


@dataclass(frozen=True, eq=False)
class Profile(Face):
    """A face sampled as one half of a symmetric convex profile.

    ``points`` ``(N, 2)`` m: ``(y_i, h_i)`` with ``y_0 = h_0 = 0`` (the apex),
    ``y`` increasing and the depths strictly convex (secant slopes increasing,
    the first one positive).  Between the points the face is a tension spline:
    C2, through every point, with zero slope at the apex, and with the
    smallest tension (from 0, the cubic spline) that makes it convex
    everywhere -- so a face sampled from a circle or an ellipse is close to it.
    """

    points: tuple
    kind = "profile"
    _y: np.ndarray = field(init=False, repr=False)
    _h: np.ndarray = field(init=False, repr=False)
    _M: np.ndarray = field(init=False, repr=False)
    _p: float = field(init=False, repr=False)
    _s: np.ndarray = field(init=False, repr=False)
    _sinh_den: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        try:
            P = as_real_array(self.points, "points")
        except ShapeError as e:
            raise GeometryError(f"profile: {e}") from None
        if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 2:
            raise GeometryError(f"a profile needs at least 2 points [y, h], got shape {P.shape}")
        if not np.all(np.isfinite(P)):
            raise GeometryError("profile points must be finite")
        if np.abs(P).max() > _SIZE[1]:
            raise GeometryError(f"profile points must lie within {_SIZE[1] * 1e3:g} mm of the apex")
        if P[0, 0] != 0 or P[0, 1] != 0:
            raise GeometryError(f"profile points[0] must be the apex [0, 0], got {(P[0] * 1e3).tolist()} mm")
        dy = np.diff(P[:, 0])
        bad = np.flatnonzero(dy <= 0)
        if bad.size:
            raise GeometryError(f"profile points[{bad[0] + 1}]: y must increase, got {P[bad[0] + 1, 0] * 1e3:g} mm "
                                f"after {P[bad[0], 0] * 1e3:g} mm")
        slopes = np.diff(P[:, 1]) / dy
        if slopes[0] <= 0:
            raise GeometryError(f"profile points[1]: depth must be > 0 (a convex face drops away from its apex), "
                                f"got {P[1, 1] * 1e3:g} mm")
        bad = np.flatnonzero(np.diff(slopes) <= 0)
        if bad.size:
            i = bad[0] + 1
            raise GeometryError(f"profile points[{i}]: not convex (the secant slope {slopes[i]:.6g} after points"
                                f"[{i}] does not exceed the one before it, {slopes[i - 1]:.6g})")
        object.__setattr__(self, "points", tuple(map(tuple, P.tolist())))
        y, h = P[:, 0], P[:, 1]
        scale = float(np.mean(dy))
        for q in range(200):  # as the tension grows the M_i tend to (delta_i - delta_{i-1}) p / 2 > 0
            p = 0.0 if q == 0 else 0.05 * 1.5 ** (q - 1) / scale
            M = self._solve_M(y, h, p)
            if np.all(M >= 0):
                break
        else:  # pragma: no cover - strictly convex points always reach M >= 0 (Spath)
            raise GeometryError("profile: no convex interpolant found (the points are too nearly collinear)")
        object.__setattr__(self, "_y", y)
        object.__setattr__(self, "_h", h)
        object.__setattr__(self, "_M", M)
        object.__setattr__(self, "_p", p)
        # 1 - exp(-2 p d) of every interval, the denominator of its sinh and cosh ratios (math.exp, as a scalar)
        object.__setattr__(self, "_sinh_den", np.array([1 - math.exp(-2 * (p * d)) for d in dy]))
        # cumulative arc length at the knots
        s = np.zeros_like(y)
        for i in range(len(dy)):
            s[i + 1] = s[i] + self._arc_in(i, y[i], y[i + 1])
        object.__setattr__(self, "_s", s)

    @staticmethod
    def _solve_M(y, h, p):
        from scipy.linalg import solve_banded

        n = y.size - 1
        dy = np.diff(y)
        delta = np.diff(h) / dy
        ef = [(_tension_coeffs(d, p)) for d in dy]
        e = np.array([v[0] for v in ef])
        f = np.array([v[1] for v in ef])
        ab = np.zeros((3, n + 1))
        rhs = np.zeros(n + 1)
        # apex: h'(0) = 0  ->  e0 M0 + f0 M1 = delta0
        ab[1, 0], ab[0, 1], rhs[0] = e[0], f[0], delta[0]
        for i in range(1, n):
            ab[2, i - 1] = f[i - 1]
            ab[1, i] = e[i - 1] + e[i]
            ab[0, i + 1] = f[i]
            rhs[i] = delta[i] - delta[i - 1]
        # last point: the curvature carries on (M_N = M_{N-1})
        ab[2, n - 1], ab[1, n], rhs[n] = -1.0, 1.0, 0.0
        return solve_banded((1, 1), ab, rhs)

    def _local(self, i, y):
        """h, h', h'' at y (arrays) on interval i: an index, or an array of indices broadcast with y.

        Every element takes the formula of its own interval (the cubic spline where ``p d < 1e-3``), so an
        array of indices gives, element by element, the numbers of the scalar ones (one call per eval
        instead of one per interval: the cost of the numpy general-face path is these calls).
        """
        i = np.asarray(i)
        y0, y1 = self._y[i], self._y[i + 1]
        d = y1 - y0
        h0, h1 = self._h[i], self._h[i + 1]
        M0, M1 = self._M[i], self._M[i + 1]
        p = self._p
        a, b = y1 - y, y - y0
        delta = (h1 - h0) / d
        if p == 0.0:  # a cubic spline everywhere (most faces)
            return self._local_formula(True, i, d, h0, h1, M0, M1, a, b, delta)
        cubic = p * d < 1e-3
        if not cubic.any() or cubic.all():  # one formula for all (a scalar index included)
            return self._local_formula(bool(cubic.flat[0]), i, d, h0, h1, M0, M1, a, b, delta)
        shape = np.broadcast(a, i).shape
        out = [np.empty(shape) for _ in range(3)]
        cubic = np.broadcast_to(cubic, shape)
        for which in (True, False):
            sel = cubic == which
            args = [np.broadcast_to(v, shape)[sel] for v in (i, d, h0, h1, M0, M1, a, b, delta)]
            for o, v in zip(out, self._local_formula(which, *args)):
                o[sel] = v
        return tuple(out)

    def _local_formula(self, cubic, i, d, h0, h1, M0, M1, a, b, delta):
        p = self._p
        if cubic:  # cubic spline
            hh = M0 * a ** 3 / (6 * d) + M1 * b ** 3 / (6 * d) + (h0 - M0 * d * d / 6) * a / d \
                + (h1 - M1 * d * d / 6) * b / d
            d1 = -M0 * a * a / (2 * d) + M1 * b * b / (2 * d) + delta - (M1 - M0) * d / 6
            d2 = (M0 * a + M1 * b) / d
            return hh, d1, d2
        z = p * d
        den = self._sinh_den[i]  # 1 - exp(-2 z) of the interval
        sa, sb = _sinh_ratio(p * a, z, den), _sinh_ratio(p * b, z, den)
        hh = (M0 * sa + M1 * sb) / (p * p) + (h0 - M0 / p ** 2) * a / d + (h1 - M1 / p ** 2) * b / d
        d1 = (-M0 * _cosh_ratio(p * a, z, den) + M1 * _cosh_ratio(p * b, z, den)) / p + delta - (M1 - M0) / (p * p * d)
        d2 = M0 * sa + M1 * sb
        return hh, d1, d2

    def _arc_in(self, i, ya, yb):
        """Arc length from ``ya`` to ``yb`` on interval ``i`` (an index or an array broadcast with them)."""
        x, w = _gauss(24)
        ya = np.asarray(ya, float)
        yb = np.asarray(yb, float)
        half = (yb - ya) / 2
        yy = (ya + yb)[..., None] / 2 + half[..., None] * x
        _, d1, _ = self._local(np.asarray(i)[..., None], yy)
        return np.sum(w * np.sqrt(1 + d1 * d1), axis=-1) * half

    @property
    def half_width(self):
        return float(self._y[-1])

    @property
    def apex_radius(self):
        return 1.0 / self._M[0] if self._M[0] > 0 else math.inf

    def _interval(self, y):
        return np.clip(np.searchsorted(self._y, y, side="right") - 1, 0, self._y.size - 2)

    def eval(self, y):
        y = np.asarray(y, float)
        idx = self._interval(y)
        out = (*self._local(idx, y), self._s[idx] + self._arc_in(idx, self._y[idx], y))
        return out if y.ndim else tuple(np.asarray(v, float) for v in out)

    def depth(self, y):
        """Depth ``h(|y|)`` (the edge's depth beyond the last point), without the arc lengths ``eval`` computes."""
        y = np.minimum(np.abs(np.asarray(y, float)), self.half_width)
        h = self._local(self._interval(y), y)[0]
        return h if y.ndim else np.asarray(h, float)

    def mapping(self):
        return {"points_mm": [[_mm(a), _mm(b)] for a, b in self.points]}

    def __eq__(self, other):
        return isinstance(other, Profile) and self.points == other.points

    def __hash__(self):
        return hash(self.points)


def face_from_mapping(t: dict, where: str) -> Face:
    """A face from its file table (``radius_mm``, ``ellipse_mm`` or ``points_mm``), in mm; errors name ``where``."""
    if not isinstance(t, dict):
        raise GeometryError(f"{where}: expected an inline table such as {{ radius_mm = 6.0 }}, got {t!r}")
    keys = set(t)
    known = {"radius_mm", "ellipse_mm", "points_mm"}
    if keys - known:
        raise GeometryError(f"{where}: unknown key(s) {sorted(keys - known)} (expected one of radius_mm, "
                            f"ellipse_mm, points_mm)")
    if len(keys) != 1:
        raise GeometryError(f"{where}: give exactly one of radius_mm, ellipse_mm, points_mm, got {sorted(keys)}")
    key = keys.pop()
    v = t[key]

    def num(x, what):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise GeometryError(f"{where}.{key}: {what} must be a finite number, got {x!r}")
        return float(x)

    try:
        if key == "radius_mm":
            return Circle(num(v, "the radius") * 1e-3)
        if key == "ellipse_mm":
            if not isinstance(v, list) or len(v) != 2:
                raise GeometryError(f"{where}.ellipse_mm: expected [a, b] (two numbers), got {v!r}")
            return Ellipse(num(v[0], "a") * 1e-3, num(v[1], "b") * 1e-3)
        if not isinstance(v, list) or not all(isinstance(p, list) and len(p) == 2 for p in v):
            raise GeometryError(f"{where}.points_mm: expected a list of [y, h] pairs, got {v!r}")
        return Profile(tuple((num(p[0], f"points[{i}] y") * 1e-3, num(p[1], f"points[{i}] h") * 1e-3)
                             for i, p in enumerate(v)))
    except GeometryError as e:
        msg = str(e)
        raise GeometryError(msg if msg.startswith(where) else f"{where}: {msg}") from None


def face_to_mapping(face: Face) -> dict:
    """The file table of a face (mm)."""
    return face.mapping()


# ---------------------------------------------------------------------------------------------- one joint
@dataclass(frozen=True, eq=False)
class JointShape:
    """The two faces of one joint and the rolling between them (vectorised over angles).

    ``lower`` is the top face of disk k-1, ``upper`` the bottom face of disk k.
    """

    lower: Face
    upper: Face

    @property
    def equal_circles(self) -> bool:
        return (isinstance(self.lower, Circle) and isinstance(self.upper, Circle)
                and self.lower.radius == self.upper.radius)

    @property
    def circles(self) -> bool:
        return isinstance(self.lower, Circle) and isinstance(self.upper, Circle)

    def contact(self, phi):
        """Contact point of the rolling at ``phi``: unsigned lateral offsets ``yL, yU`` on each face, the arc
        length ``s`` and ``dyL/d|phi|``, ``dyU/d|phi|``.  Arrays of ``phi``'s shape."""
        a = np.abs(np.asarray(phi, float))
        A, B = self.lower, self.upper
        if self.circles:
            RA, RB = A.radius, B.radius
            s = a * RA * RB / (RA + RB)
            yA, yB = RA * np.sin(s / RA), RB * np.sin(s / RB)
            k = RA * RB / (RA + RB)  # ds/d|phi|
            return yA, yB, s, np.cos(s / RA) * k, np.cos(s / RB) * k
        rA, rB = A.apex_radius, B.apex_radius
        s = a * rA * rB / (rA + rB) if math.isfinite(rA) and math.isfinite(rB) else a * min(rA, rB) / 2
        yA = np.minimum(A.arc_inverse(s), A.half_width * (1 - 1e-12))
        yB = np.minimum(B.arc_inverse(s), B.half_width * (1 - 1e-12))
        capA, capB = A.half_width * (1 - 1e-12), B.half_width * (1 - 1e-12)
        for _ in range(60):
            _, a1, a2, sA = A.eval(yA)
            _, b1, b2, sB = B.eval(yB)
            secA, secB = np.sqrt(1 + a1 * a1), np.sqrt(1 + b1 * b1)
            kA, kB = a2 / (1 + a1 * a1), b2 / (1 + b1 * b1)
            F1 = sA - sB
            F2 = np.arctan(a1) + np.arctan(b1) - a
            det = secA * kB + secB * kA
            dA = (kB * F1 + secB * F2) / det
            dB = (-kA * F1 + secA * F2) / det
            yA = np.clip(yA - dA, 0.0, capA)
            yB = np.clip(yB - dB, 0.0, capB)
            if np.all(np.abs(dA) + np.abs(dB) <= 1e-16 * (1e-3 + yA + yB)):
                break
        _, a1, a2, s = A.eval(yA)
        _, b1, b2, _ = B.eval(yB)
        kA = a2 / (1 + a1 * a1) ** 1.5  # curvatures d beta / d s
        kB = b2 / (1 + b1 * b1) ** 1.5
        ds = 1.0 / (kA + kB)
        return yA, yB, s, ds / np.sqrt(1 + a1 * a1), ds / np.sqrt(1 + b1 * b1)

    def plane(self, phi):
        """In the joint plane, lower apex frame: contact point ``c`` ``(..., 2)``, its rate ``dc/dphi``, the
        contact point in the upper apex frame ``p`` ``(..., 2)`` and the upper apex ``t = c - R(phi) p``."""
        phi = np.asarray(phi, float)
        sg = np.where(phi < 0, -1.0, 1.0)
        yA, yB, _, dyA, _ = self.contact(phi)
        hA, hA1, _, _ = self.lower.eval(yA) if not isinstance(self.lower, Circle) else (
            self.lower.depth(yA), *self.lower.eval(yA)[1:])
        hB = self.upper.depth(yB)
        c = np.stack([-sg * yA, -hA], axis=-1)
        dc = np.stack([-dyA, -sg * hA1 * dyA], axis=-1)
        p = np.stack([-sg * yB, hB], axis=-1)
        cp, sp = np.cos(phi), np.sin(phi)
        Rp = np.stack([cp * p[..., 0] - sp * p[..., 1], sp * p[..., 0] + cp * p[..., 1]], axis=-1)
        return c, dc, p, c - Rp

    def spans(self, y, phi):
        """Span length ``g``, ``dg/dphi`` and ``d2g/dphi2`` of tendons at lateral offsets ``y`` ``(m,)``;
        ``phi`` ``(...)``; results ``(..., m)``.  ``g(0) = h_L(y) + h_U(y)``."""
        phi = np.asarray(phi, float)[..., None]
        y = np.asarray(y, float)
        c, dc, p, _ = self.plane(phi[..., 0])
        c, dc, p = c[..., None, :], dc[..., None, :], p[..., None, :]
        hL = self.lower.depth(y)
        hU = self.upper.depth(y)
        cp, sp = np.cos(phi), np.sin(phi)
        q0, q1 = y - p[..., 0], hU - p[..., 1]  # upper hole relative to the contact, upper frame
        w0, w1 = cp * q0 - sp * q1, sp * q0 + cp * q1  # ... rotated into the lower frame
        v0, v1 = c[..., 0] + w0 - y, c[..., 1] + w1 + hL  # span vector: lower hole -> upper hole
        g = np.hypot(v0, v1)
        N = -v0 * w1 + v1 * w0  # v . J w, J(a, b) = (-b, a)
        Jc0, Jc1 = -dc[..., 1], dc[..., 0]
        N1 = w0 * w0 + w1 * w1 - (v0 * w0 + v1 * w1) - (v0 * Jc0 + v1 * Jc1)
        tiny = g <= 1e-14 * (1e-3 + np.abs(y))
        gs = np.where(tiny, 1.0, g)
        g1 = np.where(tiny, 0.0, N / gs)
        g2 = np.where(tiny, np.hypot(w0 + Jc0, w1 + Jc1), N1 / gs - N * N / gs ** 3)
        return g, g1, g2

    def span_vectors(self, y, h_lower, h_upper, phi):
        """Span vectors of tendons at lateral offsets ``y`` ``(m,)`` (face depths ``h_lower``, ``h_upper`` there) at
        angles ``phi`` ``(...)``, in the joint plane, lower apex frame: ``v = (v0, v1)`` from the lower hole to the
        upper one and ``w = (w0, w1)`` from the contact to the upper hole, each ``(..., m)``; and the contact
        ``c``, its rate ``dc`` and ``p`` of :meth:`plane`.  Where a span is shut (the holes meet at the contact)
        ``v`` is its limit direction ``-(w + J dc)``, the direction its tension pulls along."""
        phi = np.asarray(phi, float)
        c, dc, p, _ = self.plane(phi)
        cp, sp = np.cos(phi)[..., None], np.sin(phi)[..., None]
        q0, q1 = y - p[..., 0:1], h_upper - p[..., 1:2]
        w0, w1 = cp * q0 - sp * q1, sp * q0 + cp * q1
        v0, v1 = c[..., 0:1] + w0 - y, c[..., 1:2] + w1 + h_lower
        tiny = np.hypot(v0, v1) <= 1e-14 * (1e-3 + np.abs(y))
        v0 = np.where(tiny, -(w0 - dc[..., 1:2]), v0)
        v1 = np.where(tiny, -(w1 + dc[..., 0:1]), v1)
        return (v0, v1), (w0, w1), c, dc, p

    def range(self, c_lower, c_upper) -> float:
        """Largest ``|phi|`` that keeps the contact on both faces within disks of radii ``c_lower``, ``c_upper``."""
        A, B = self.lower, self.upper
        lA, lB = min(c_lower, A.half_width), min(c_upper, B.half_width)
        if self.circles:
            sA, sB = A.radius * math.asin(min(1.0, lA / A.radius)), B.radius * math.asin(min(1.0, lB / B.radius))
        else:
            sA = float(A.eval(np.array(lA * (1 - 1e-12)))[3])
            sB = float(B.eval(np.array(lB * (1 - 1e-12)))[3])
        s = min(sA, sB)
        yA, yB = float(A.arc_inverse(np.array(s))), float(B.arc_inverse(np.array(s)))
        if self.circles:
            return s / A.radius + s / B.radius
        return float(np.arctan(A.eval(np.array(yA))[1]) + np.arctan(B.eval(np.array(yB))[1]))


# ------------------------------------------------------------------------------ whole manipulator, batched
def _rot_axis(theta, phi):
    """Rotation by phi about u = (cos theta, sin theta, 0): ``(..., 3, 3)`` (Rodrigues)."""
    c, s = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(phi), np.sin(phi)
    one = 1.0 - cp
    R = np.empty(np.broadcast(theta, phi).shape + (3, 3))
    R[..., 0, 0] = cp + one * c * c
    R[..., 0, 1] = one * c * s
    R[..., 0, 2] = sp * s
    R[..., 1, 0] = one * c * s
    R[..., 1, 1] = cp + one * s * s
    R[..., 1, 2] = -sp * c
    R[..., 2, 0] = -sp * s
    R[..., 2, 1] = sp * c
    R[..., 2, 2] = cp
    return R


def _to3(theta, v2):
    """Joint-plane vectors ``(..., 2)`` -> lower-apex-frame vectors ``(..., 3)``; y along (-sin, cos, 0)."""
    return np.stack([-np.sin(theta) * v2[..., 0], np.cos(theta) * v2[..., 0], v2[..., 1]], axis=-1)


def rolling_transforms(manipulator, phi):
    """Rotation ``(..., n, 3, 3)`` and translation ``(..., n, 3)`` of every joint's rolling transform (general faces)."""
    th = manipulator.joint_orientations
    R = _rot_axis(th, phi)
    t = np.empty(phi.shape + (3,))
    for k, js in enumerate(manipulator.joint_shapes):
        _, _, _, t2 = js.plane(phi[..., k])
        t[..., k, :] = _to3(th[k], t2)
    return R, t


def contact_geometry(manipulator, phi):
    """Contact point ``c`` and ``dc/dphi`` of every joint in its lower apex frame, ``(..., n, 3)`` each."""
    th = manipulator.joint_orientations
    c = np.empty(phi.shape + (3,))
    dc = np.empty(phi.shape + (3,))
    for k, js in enumerate(manipulator.joint_shapes):
        c2, dc2, _, _ = js.plane(phi[..., k])
        c[..., k, :] = _to3(th[k], c2)
        dc[..., k, :] = _to3(th[k], dc2)
    return c, dc


def span_terms(manipulator, phi):
    """``g, dg/dphi, d2g/dphi2`` of every tendon's span at every joint, ``(..., n_tendons, n_joints)`` each (m).

    Zero where a tendon does not cross a joint.  ``dg/dphi`` is the tendon's
    moment arm (joint-k moment per newton), ``d2g/dphi2`` its stiffness per newton.
    """
    phi = np.asarray(phi, float)
    m = manipulator
    X = m.crossing
    shape = phi.shape[:-1] + (m.n_tendons, m.n_joints)
    g, g1, g2 = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    y = m.lateral_offsets
    for k, js in enumerate(m.joint_shapes):
        sel = np.flatnonzero(X[:, k])
        if js.equal_circles:
            r = js.lower.radius
            arg = np.arcsin(y[sel, k] / r) + phi[..., k, None] / 2
            g[..., sel, k] = 2 * r * (1 - np.cos(arg))
            g1[..., sel, k] = r * np.sin(arg)
            g2[..., sel, k] = r / 2 * np.cos(arg)
        else:
            a, b, c = js.spans(y[sel, k], phi[..., k])
            g[..., sel, k], g1[..., sel, k], g2[..., sel, k] = a, b, c
    return g, g1, g2


def pair_length_change(lower, upper, offset, joint_angles):
    r"""Total length change of an antagonistic pair across one joint, m.

    Two tendons at lateral offsets ``+offset`` and ``-offset`` (m) cross a joint
    with faces ``lower`` and ``upper``; as the joint bends by ``phi`` their spans
    change by ``dl(+y) + dl(-y)``.  With two equal circles of radius r this is

    .. math:: 4 r \cos\psi \,(1 - \cos(\phi/2)), \quad \sin\psi = y/r

    (Kim et al. 2014: the pair's length is not conserved), positive: pulling one
    tendon in by its partner's payout leaves the pair slack-prone or stretched.

    Parameters
    ----------
    lower, upper : Face
    offset : float
        m, ``0 <= offset`` less than both faces' half-widths.
    joint_angles : array_like
        rad.

    Returns
    -------
    ndarray
        m, the shape of ``joint_angles``.

    Examples
    --------
    >>> import numpy as np
    >>> dl = pair_length_change(Circle(0.006), Circle(0.006), 0.0035, np.radians(30.0))
    >>> round(float(dl) * 1e3, 6)   # 4 r cos(psi) (1 - cos 15 deg), mm
    0.664228
    """
    js = JointShape(lower, upper)
    y = np.array([offset, -offset], float)
    phi = np.asarray(joint_angles, float)
    g, _, _ = js.spans(y, phi)
    g0 = lower.depth(y) + upper.depth(y)
    return (g - g0).sum(axis=-1)
