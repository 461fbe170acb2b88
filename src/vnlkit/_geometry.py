"""The manipulator: disks, rolling joints and tendons, validated once, in SI units.

Indexing (used everywhere in vnlkit):

* disks ``0 .. n`` from the base; disk 0 is the fixed base disk;
* joints ``1 .. n``; joint ``k`` is the rolling contact between disk ``k-1``
  and disk ``k``.  In arrays, joint ``k`` sits at index ``k - 1``;
* tendon ``j`` is knotted on the top of disk ``end_disk[j] >= 1`` and crosses
  joints ``1 .. end_disk[j]``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from ._errors import GeometryError, ShapeError, as_real_array
from ._faces import Circle, Ellipse, Face, JointShape, Profile

__all__ = ["Manipulator", "contact_range_bound", "disk_volumes", "DEFAULT_DENSITY", "GeometryWarning",
           "LENGTH_RANGE", "ANGLE_LIMIT", "MASS_LIMIT", "COUNT_LIMIT"]


class GeometryWarning(UserWarning):
    """A geometry that solves but is physically odd (see :meth:`Manipulator.geometry_notes`)."""

#: Lengths vnlkit accepts (disk lengths and radii, curve radii, face sizes, tendon offsets), m: beyond
#: these the geometry is not a manipulator and double precision starts to fail (squares overflow).
LENGTH_RANGE = (1e-9, 10.0)
#: The largest joint or tendon angle, rad (1e4 rad: beyond, an angle's sine is defined only to ~1e-12).
ANGLE_LIMIT = 1e4
#: The largest disk mass, kg.
MASS_LIMIT = 1e3
#: The most joints and the most tendons a manipulator may have (a compact file's counts are checked first).
COUNT_LIMIT = 10_000

#: Density (kg/m^3) used for a disk's mass when a file gives neither ``mass_g`` nor ``density_kg_m3``:
#: PLA, the usual material of 3D-printed prototype disks.
DEFAULT_DENSITY = 1240.0


def _frozen(values, dtype=float) -> np.ndarray:
    arr = np.array(values, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


def _real(value, name: str) -> np.ndarray:
    """A geometry array as floats; anything not real numbers is a :class:`GeometryError` naming the field."""
    try:
        return as_real_array(value, name)
    except ShapeError as e:
        raise GeometryError(str(e)) from None


def _mm(x: float) -> str:
    return f"{x * 1e3:.6g} mm"


@lru_cache(maxsize=4)
def _gauss(order):
    return np.polynomial.legendre.leggauss(order)


def _gauss_pieces(f, edges, order):
    """Gauss-Legendre of ``f`` over consecutive ``edges`` (one rule per piece)."""
    x, w = _gauss(order)
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        if b > a:
            total += float(np.sum(w * f((a + b) / 2 + (b - a) / 2 * x))) * (b - a) / 2
    return total


def _face_sag_area(face, c, order=64):
    """``integral of h(y) dA`` over a disk of radius c, for a face (a :class:`~vnlkit.Face`) of depth ``h``.

    The chord weight is ``2 sqrt(c^2 - y^2) dy``; ``h`` is even, so only ``y >= 0`` is integrated (and
    doubled).  Where the face covers the disk (half-width ``w >= c``), ``y = c sin(t)`` makes the weight
    ``2 c^2 cos^2(t) dt`` smooth and Gauss-Legendre converges fast.  Where the face ends inside the disk
    (``w < c``: a circle of radius smaller than the disk, an ellipse's semi-axis, a profile's last point)
    its depth is constant beyond ``w`` (a shoulder): the integral splits at the kink, ``t* = asin(w / c)``;
    the shoulder part is ``h(w)`` times the chord area in ``t* <= t <= pi/2``, and the face part uses
    ``y = w sin(s)``, which also smooths the square-root end of a circle or an ellipse at ``y = w``.  A
    profile's spline is split at its knots too (its third derivative jumps there).
    """
    hw = float(face.half_width)
    knots = np.asarray(face.points)[1:-1, 0] if isinstance(face, Profile) else np.empty(0)
    if hw >= c:
        edges = [0.0, *np.arcsin(knots[knots < c] / c), np.pi / 2]
        return 2.0 * _gauss_pieces(lambda t: 2 * (c * np.cos(t)) ** 2 * face.depth(c * np.sin(t)), edges, order)

    def inner(s):  # y = w sin(s), 0 <= s <= pi/2
        y = hw * np.sin(s)
        return 2 * np.sqrt(c * c - y * y) * hw * np.cos(s) * face.depth(y)

    area = _gauss_pieces(inner, [0.0, *np.arcsin(knots / hw), np.pi / 2], order)
    ts = math.asin(hw / c)  # the shoulder: h(w) times the integral of 2 c^2 cos^2 t from t* to pi/2
    chord = c * c * ((np.pi / 2 - ts) - math.sin(2 * ts) / 2)
    return 2.0 * (area + float(face.depth(hw)) * chord)


def disk_volumes(lengths, radii, curve_radii=None, faces=None) -> np.ndarray:
    """Volume of every disk, ``(n_disks,)``, m^3: a cylinder of length L and radius c less its curved faces.

    The base has a flat bottom and the distal disk a flat top; every other face
    is its joint's face (``faces``: per joint ``(lower, upper)``), or a circular
    cylinder of the joint's curve radius, apex on the axis.
    """
    L = np.asarray(lengths, float)
    c = np.asarray(radii, float)
    if faces is None:
        faces = [(Circle(float(r)), Circle(float(r))) for r in np.asarray(curve_radii, float)]
    V = np.pi * c * c * L
    for k in range(1, L.size):  # joint k: top face of disk k-1, bottom face of disk k
        lower, upper = faces[k - 1]
        V[k - 1] -= _face_sag_area(lower, c[k - 1])
        V[k] -= _face_sag_area(upper, c[k])
    return V


def contact_range_bound(curve_radius, disk_radius):
    r"""Largest joint angle magnitude at which the contact line stays on both curved faces.

    The two faces of a joint are cylinders of radius ``r`` that roll without
    slip.  At joint angle :math:`\phi` the contact line lies at the angle
    :math:`\phi/2` around each cylinder from its apex, i.e. at the lateral
    distance :math:`r \sin(\phi/2)` from the disk axis.  It leaves a disk of
    cylinder radius ``c`` when that distance reaches ``c``:

    .. math:: |\phi| \le 2 \arcsin\left(\min(1, c / r)\right)

    (The paper's Section II-H states :math:`\arctan(c/r)` without derivation;
    the bound above follows from the rolling geometry.)

    Parameters
    ----------
    curve_radius : array_like
        ``r``, radius of the joint's curved faces, m.
    disk_radius : array_like
        ``c``, the smaller cylinder radius of the two disks at the joint, m.

    Returns
    -------
    ndarray
        The bound, rad, broadcast shape of the inputs.

    Examples
    --------
    >>> round(float(np.degrees(contact_range_bound(0.006, 0.005))), 3)
    112.885
    """
    r = np.asarray(curve_radius, dtype=float)
    c = np.asarray(disk_radius, dtype=float)
    return 2.0 * np.arcsin(np.minimum(1.0, c / r))


@dataclass(frozen=True, eq=False)
class Manipulator:
    """A tendon-driven rolling-joint (variable neutral-line) manipulator, in SI units.

    Build it with a factory -- :meth:`from_segments` for the usual stacks of
    identical disks, or :func:`vnlkit.load` for a file or built-in name --
    or directly from per-item arrays.  Every array is copied and made
    read-only; the geometry is validated on construction and a
    :class:`~vnlkit.GeometryError` names the first bad item.

    Parameters
    ----------
    disk_lengths : array_like, shape (n_disks,)
        ``L`` of every disk from the base (disk 0), m: the distance along the
        axis between the apexes of its two end faces.
    disk_radii : array_like, shape (n_disks,)
        ``c``, cylinder radius of every disk, m.
    joint_orientations : array_like, shape (n_joints,)
        ``theta`` of joints 1..n, rad: angle about z, from the world x axis,
        of the joint's rolling axis (when the manipulator is straight).
    curve_radii : array_like, shape (n_joints,)
        ``r`` of joints 1..n, m: radius of both curved faces meeting there.
    tendon_angles : array_like, shape (n_tendons,)
        ``tau``, rad: angle of the tendon's holes about z from the world x axis.
    tendon_offsets : array_like, shape (n_tendons,)
        ``d``, m: distance of the tendon's holes from the disk axis.
    tendon_end_disks : array_like of int, shape (n_tendons,)
        Disk (1..n) on whose top the tendon is knotted.
    disk_masses : array_like, shape (n_disks,), optional
        kg, acting at mid-length on the axis; used only by external loads.
    name : str, optional
        A label.
    mass_source : str, optional
        Where the masses came from (shown by ``vnlkit show``).
    loads : Loads, optional
        Default external loads for :func:`vnlkit.solve` (a file's ``[loads]``).
    faces : tuple of (Face, Face), optional
        Per joint, its ``(lower, upper)`` faces (instead of ``curve_radii``).
    tendon_stiffnesses : array_like, shape (n_tendons,), optional
        ``k_j``, N/m: axial stiffness of each whole tendon, from its actuator to
        its knot (``E A / length``); NaN where not given.  Needed only by
        displacement actuation (:func:`vnlkit.solve_displacements`).
    tendon_pretensions : array_like, shape (n_tendons,), optional
        ``T0_j``, N, >= 0: each tendon's tension with the manipulator straight and
        zero displacement (0 where not given).
    tendon_friction : array_like, shape (n_tendons,), optional
        The capstan coefficient ``mu`` of each tendon at its hole edges (>= 0;
        ``None``: frictionless).  Used by :func:`vnlkit.solve` and
        :func:`vnlkit.solve_path` (docs/model.md, section 8).

    Examples
    --------
    >>> m = Manipulator.from_segments([dict(joints=9, tendon_sets=[dict(count=2, first_angle=np.pi / 2)])])
    >>> m.n_disks, m.n_joints, m.n_tendons
    (10, 9, 2)
    >>> round(m.straight_length, 6)
    0.12
    """

    disk_lengths: np.ndarray
    disk_radii: np.ndarray
    joint_orientations: np.ndarray
    curve_radii: np.ndarray
    tendon_angles: np.ndarray
    tendon_offsets: np.ndarray
    tendon_end_disks: np.ndarray
    disk_masses: np.ndarray | None = None
    name: str = ""
    mass_source: str = field(default="", compare=False)
    loads: object = None
    faces: tuple | None = None
    tendon_stiffnesses: np.ndarray | None = None
    tendon_pretensions: np.ndarray | None = None
    tendon_friction: np.ndarray | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        self._init_faces()
        for attr in ("disk_lengths", "disk_radii", "joint_orientations", "curve_radii",
                     "tendon_angles", "tendon_offsets"):
            arr = _real(getattr(self, attr), attr)
            if arr.ndim != 1:
                raise GeometryError(f"Expected `{attr}` to be one-dimensional, got shape {arr.shape}")
            set_(self, attr, _frozen(arr))
        ends = _real(self.tendon_end_disks, "tendon_end_disks")
        if ends.ndim != 1:
            raise GeometryError(f"Expected `tendon_end_disks` to be one-dimensional, got shape {ends.shape}")
        endsf = ends.astype(float)
        if np.any(~np.isfinite(endsf)) or np.any(endsf != np.round(endsf)):
            raise GeometryError(f"`tendon_end_disks` must be whole disk numbers, got {ends.tolist()}")
        set_(self, "tendon_end_disks", _frozen(ends, dtype=np.int64))
        if self.disk_masses is not None:
            masses = _real(self.disk_masses, "disk_masses")
            if masses.shape != self.disk_lengths.shape:
                raise GeometryError(
                    f"Expected `disk_masses` to have shape {self.disk_lengths.shape} (one per disk), got {masses.shape}")
            set_(self, "disk_masses", _frozen(masses))
        for attr in ("tendon_stiffnesses", "tendon_pretensions"):
            if getattr(self, attr) is not None:
                arr = np.asarray(getattr(self, attr), dtype=float)
                if attr == "tendon_stiffnesses" and arr.size and np.isnan(arr).all():
                    set_(self, attr, None)  # none given
                    continue
                if arr.shape != self.tendon_angles.shape:
                    raise GeometryError(f"Expected `{attr}` to have shape {self.tendon_angles.shape} "
                                        f"(one per tendon), got {arr.shape}")
                set_(self, attr, _frozen(arr))
        set_(self, "name", str(self.name))
        self._validate()
        self._init_friction()

    def _init_friction(self) -> None:
        """``tendon_friction``: None, or one capstan coefficient >= 0 per tendon (read-only)."""
        if self.tendon_friction is None:
            return
        mu = np.asarray(self.tendon_friction, dtype=float)
        if mu.ndim == 0:
            mu = np.full(self.n_tendons, float(mu))
        if mu.shape != (self.n_tendons,):
            raise GeometryError(f"Expected `tendon_friction` to have shape ({self.n_tendons},) (one per tendon), "
                                f"got {mu.shape}")
        for j, v in enumerate(mu):
            if not (math.isfinite(v) and v >= 0):
                raise GeometryError(f"tendons[{j}]: friction must be non-negative and finite, got {v}")
        object.__setattr__(self, "tendon_friction", _frozen(mu))

    def _init_faces(self) -> None:
        """``faces`` (per joint ``(lower, upper)``) and ``curve_radii`` made consistent: either determines the other."""
        set_ = object.__setattr__
        if self.faces is None:
            if self.curve_radii is None:
                raise GeometryError("give `curve_radii` (circular faces) or `faces` (per joint, (lower, upper))")
            r = _real(self.curve_radii, "curve_radii")
            if r.ndim != 1:
                raise GeometryError(f"Expected `curve_radii` to be one-dimensional, got shape {r.shape}")
            for i, v in enumerate(r):
                if not (math.isfinite(v) and v > 0):
                    raise GeometryError(f"joints[{i}]: must be positive and finite, got "
                                        f"{'curve radius ' + _mm(v) if math.isfinite(v) else v}")
                if not LENGTH_RANGE[0] <= v <= LENGTH_RANGE[1]:
                    raise GeometryError(f"joints[{i}]: curve radius {_mm(v)} is outside vnlkit's range "
                                        f"{_mm(LENGTH_RANGE[0])} .. {_mm(LENGTH_RANGE[1])}")
            set_(self, "faces", tuple((Circle(float(v)), Circle(float(v))) for v in r))
            return
        faces = []
        for k, pair in enumerate(self.faces, start=1):
            if (not isinstance(pair, (tuple, list)) or len(pair) != 2
                    or not all(isinstance(f, Face) for f in pair)):
                raise GeometryError(f"joints[{k}]: faces must be a pair (lower, upper) of vnlkit faces, got {pair!r}")
            faces.append(tuple(pair))
        faces = tuple(faces)
        derived = np.array([p[0].radius if (isinstance(p[0], Circle) and isinstance(p[1], Circle)
                                            and p[0].radius == p[1].radius) else np.nan for p in faces])
        if self.curve_radii is not None:
            given = np.asarray(self.curve_radii, dtype=float)
            if given.shape != derived.shape or not np.array_equal(given, derived, equal_nan=True):
                raise GeometryError("give either `curve_radii` or `faces`, not both (they disagree)")
        set_(self, "faces", faces)
        set_(self, "curve_radii", derived)

    # ------------------------------------------------------------------ validation
    def _validate(self) -> None:
        n_disks = self.disk_lengths.size
        if n_disks < 2:
            raise GeometryError(f"a manipulator needs at least 2 disks (the base and one more), got {n_disks}")
        n = n_disks - 1
        if n > COUNT_LIMIT or self.tendon_angles.size > COUNT_LIMIT:
            raise GeometryError(f"a manipulator may have at most {COUNT_LIMIT} joints and {COUNT_LIMIT} tendons, got "
                                f"{n} and {self.tendon_angles.size}")
        if self.disk_radii.size != n_disks:
            raise GeometryError(f"got {n_disks} disk lengths but {self.disk_radii.size} disk radii")
        if self.joint_orientations.size != n:
            raise GeometryError(
                f"{n_disks} disks need {n} joints, got {self.joint_orientations.size} joint orientations")
        if len(self.faces) != n:
            raise GeometryError(f"{n_disks} disks need {n} joints, got {len(self.faces)} curve radii / face pairs")
        m = self.tendon_angles.size
        if m == 0:
            raise GeometryError("a manipulator needs at least one tendon")
        if self.tendon_offsets.size != m or self.tendon_end_disks.size != m:
            raise GeometryError(
                f"got {m} tendon angles, {self.tendon_offsets.size} offsets and "
                f"{self.tendon_end_disks.size} end disks; they must match")

        lo, hi = LENGTH_RANGE

        def positive(arr, what, unit=_mm):
            for i, v in enumerate(arr):
                if not (math.isfinite(v) and v > 0):
                    raise GeometryError(f"{what}[{i}]: must be positive and finite, got {unit(v) if math.isfinite(v) else v}")
                if not lo <= v <= hi:
                    raise GeometryError(f"{what}[{i}]: {unit(v)} is outside vnlkit's range {_mm(lo)} .. {_mm(hi)}")

        positive(self.disk_lengths, "disks", lambda v: f"length {_mm(v)}")
        positive(self.disk_radii, "disks", lambda v: f"radius {_mm(v)}")
        positive(self.tendon_offsets, "tendons", lambda v: f"offset {_mm(v)}")
        for k, v in enumerate(self.joint_orientations, start=1):
            if not math.isfinite(v):
                raise GeometryError(f"joints[{k}]: orientation must be finite, got {v}")
            if abs(v) > ANGLE_LIMIT:
                raise GeometryError(f"joints[{k}]: orientation {math.degrees(v):.6g} deg is beyond vnlkit's limit of "
                                    f"+-{math.degrees(ANGLE_LIMIT):.6g} deg (its sine is no longer defined in floats)")
        for j, v in enumerate(self.tendon_angles):
            if not math.isfinite(v):
                raise GeometryError(f"tendons[{j}]: angle must be finite, got {v}")
            if abs(v) > ANGLE_LIMIT:
                raise GeometryError(f"tendons[{j}]: angle {math.degrees(v):.6g} deg is beyond vnlkit's limit of "
                                    f"+-{math.degrees(ANGLE_LIMIT):.6g} deg (its sine is no longer defined in floats)")
        if self.disk_masses is not None:
            for i, v in enumerate(self.disk_masses):
                if not (math.isfinite(v) and v >= 0):
                    raise GeometryError(f"disks[{i}]: mass must be non-negative and finite, got {v * 1e3:.6g} g")
                if v > MASS_LIMIT:
                    raise GeometryError(f"disks[{i}]: mass {v * 1e3:.6g} g is beyond vnlkit's limit of "
                                        f"{MASS_LIMIT * 1e3:g} g")
        if self.tendon_stiffnesses is not None:
            for j, v in enumerate(self.tendon_stiffnesses):
                if not (math.isnan(v) or (math.isfinite(v) and v > 0)):
                    got = f"{v * 1e-3:.6g} N/mm" if math.isfinite(v) else v
                    raise GeometryError(f"tendons[{j}]: stiffness must be positive and finite, got {got}")
        if self.tendon_pretensions is not None:
            for j, v in enumerate(self.tendon_pretensions):
                if not (math.isfinite(v) and v >= 0):
                    raise GeometryError(f"tendons[{j}]: pretension must be non-negative and finite, got {v:.6g} N")
        for j, (e, d) in enumerate(zip(self.tendon_end_disks, self.tendon_offsets)):
            if not 1 <= e <= n:
                raise GeometryError(f"tendons[{j}]: end disk must be in 1..{n}, got {int(e)}")
            for i in range(int(e) + 1):
                if d >= self.disk_radii[i]:
                    raise GeometryError(
                        f"tendons[{j}]: offset {_mm(d)} puts the hole outside disks[{i}] (radius {_mm(self.disk_radii[i])})")
            # the joints it crosses (its knot may sit beyond the curved part of the end disk's top face)
            for k in range(1, int(e) + 1):
                for side, face in zip(("lower", "upper"), self.faces[k - 1]):
                    if isinstance(face, Circle):
                        if d >= face.radius:
                            what = ("curve radius" if self.joint_shapes[k - 1].equal_circles
                                    else f"{side} face radius")
                            raise GeometryError(
                                f"tendons[{j}]: offset {_mm(d)} puts the hole off the curved face of joints[{k}] "
                                f"({what} {_mm(face.radius)})")
                    elif abs(self.lateral_offsets[j, k - 1]) >= face.half_width:
                        raise GeometryError(
                            f"tendons[{j}]: its hole (lateral offset {_mm(abs(self.lateral_offsets[j, k - 1]))}) "
                            f"lies outside the {side} face of joints[{k}] (half-width {_mm(face.half_width)})")
        for k, (lower, upper) in enumerate(self.faces, start=1):
            for side, face, i in (("lower", lower, k - 1), ("upper", upper, k)):
                if isinstance(face, Circle):
                    continue
                c = self.disk_radii[i]
                if c > face.half_width or (isinstance(face, Ellipse) and c >= face.half_width):
                    raise GeometryError(
                        f"joints[{k}]: the rim of disks[{i}] (radius {_mm(c)}) lies outside its {side} face "
                        f"(half-width {_mm(face.half_width)}{'; an ellipse needs a > c' if isinstance(face, Ellipse) else ''})")
        for note in self.geometry_notes(holes_only=True):
            warnings.warn(note, GeometryWarning, stacklevel=4)  # _validate, __post_init__, __init__, the caller
        crossed = self.crossing.any(axis=0)
        for k in range(1, n + 1):
            if not crossed[k - 1]:
                raise GeometryError(f"joints[{k}]: no tendon crosses it (every tendon ends below disk {k})")

    def geometry_notes(self, holes_only: bool = False) -> list[str]:
        """What is physically odd about this geometry without changing its statics, one line each.

        * a disk thinner than its two faces' drop at one of its tendon holes (the
          hole would enter above its exit: the tendon lengths inside it are
          formal; :class:`GeometryWarning` on construction);
        * a disk whose curved faces cross before its rim (it cannot be made as
          a solid disk; ``vnlkit cad`` refuses it).

        The joint angles, contact loads and poses do not depend on either.
        """
        n = self.n_joints
        notes = []
        for j, (e, d) in enumerate(zip(self.tendon_end_disks, self.tendon_offsets)):
            for i in range(int(e) + 1):
                drop = 0.0
                for k, side in ((i, 1), (i + 1, 0)):  # bottom face (joint i), top face (joint i+1)
                    if 1 <= k <= n:
                        y = d * math.sin(self.tendon_angles[j] - self.joint_orientations[k - 1])
                        drop += float(self.faces[k - 1][side].depth(y))
                if self.disk_lengths[i] <= drop:
                    notes.append(f"disks[{i}]: length {_mm(self.disk_lengths[i])} is shorter than its faces' drop "
                                 f"{_mm(drop)} at the hole of tendons[{j}]: the hole would enter above its exit")
        if not holes_only:
            for i in range(self.n_disks):
                t, where = self.rim_clearance(i)
                if t <= 0:
                    notes.append(f"disks[{i}]: its curved faces cross {where} ({_mm(-t)} too short for a solid "
                                 f"disk); the statics do not depend on it, but it cannot be printed")
        return notes

    def rim_clearance(self, i: int):
        """Smallest axial thickness of disk i between its two faces (m), and where it occurs.

        Negative when the curved faces would cross before the rim: the statics
        and kinematics do not depend on it (only the faces near the contact
        line and the holes matter), but such a disk cannot be made as a solid
        cylinder; ``vnlkit show`` says so and ``vnlkit cad`` refuses it.

        Each curved face drops ``h(y)`` at lateral offset y from its rolling axis
        (``r - sqrt(r^2 - y^2)`` for a circle); the drops grow with |y|, so the
        thinnest place is on the rim of the curved region (radius ``min(c, half-width)``).
        """
        n = self.n_disks - 1
        c = self.disk_radii[i]
        a = np.linspace(0.0, 2 * np.pi, 1441)
        drop = np.zeros_like(a)
        for k, side in ((i, 1), (i + 1, 0)):  # bottom face (joint i) and top face (joint i+1)
            if 1 <= k <= n:
                face = self.faces[k - 1][side]
                rho = min(c, face.half_width)
                y = rho * np.sin(a - self.joint_orientations[k - 1])
                drop += face.depth(y)
        q = int(np.argmax(drop))
        return float(self.disk_lengths[i] - drop[q]), f"at the rim, {np.degrees(a[q]):.1f} deg from the x axis"

    # ------------------------------------------------------------------ factories
    @classmethod
    def from_segments(cls, segments, *, base_length=0.012, base_radius=0.005, base_mass=None,
                      name: str = "") -> "Manipulator":
        """Build a manipulator from segments of identical disks, each with its tendon sets.

        Parameters
        ----------
        segments : sequence of dict
            Each with ``joints`` (int, required) and optional ``disk_length``
            (m, default 0.012), ``disk_radius`` (m, 0.005), ``curve_radius``
            (m, 0.006) or ``lower_face`` and ``upper_face`` (:class:`~vnlkit.Face`
            objects, the same for every joint of the segment), ``orientations`` (rad, default ``(0,)``: the joints'
            theta, cycled through the segment -- ``(0,)`` is planar,
            ``(0, pi/2)`` alternates 0, 90, 0, 90 deg, ...), ``disk_mass`` (kg, optional)
            and ``tendon_sets``: a list of dicts with either ``count`` and
            ``first_angle`` (rad, default 0) for evenly spaced holes, or
            ``angles`` (rad), and ``offset`` (m, default 0.0035), and optionally
            ``stiffness`` (N/m), ``pretension`` (N) and ``friction`` (the capstan
            coefficient) for every tendon of the set (see :class:`Manipulator`).  A
            set is knotted on the top of the segment's last disk.
        base_length, base_radius : float
            The base disk's ``L`` and ``c``, m.
        base_mass : float, optional
            The base disk's mass, kg.
        name : str
            A label.

        Notes
        -----
        Tendons are ordered by hole angle counter-clockwise from 0 (ties: the
        more proximal set first) -- the order of the paper's Table I.
        """
        lengths, radii, masses = [base_length], [base_radius], [base_mass]
        thetas, rs, faces = [], [], []
        tendons = []  # (angle mod 2pi, end disk, angle, offset, stiffness, pretension)
        disk = 0
        for s, seg in enumerate(segments):
            unknown = set(seg) - {"joints", "disk_length", "disk_radius", "curve_radius", "orientations",
                                  "disk_mass", "tendon_sets", "lower_face", "upper_face"}
            if unknown:
                raise GeometryError(f"segments[{s}]: unknown field(s) {sorted(unknown)}")
            nj = seg.get("joints")
            if not isinstance(nj, (int, np.integer)) or isinstance(nj, bool) or nj < 1:
                raise GeometryError(f"segments[{s}]: `joints` must be a whole number >= 1, got {nj!r}")
            if disk + nj > COUNT_LIMIT:
                raise GeometryError(f"segments[{s}]: `joints` {nj} makes more than vnlkit's limit of "
                                    f"{COUNT_LIMIT} joints")
            pattern = [float(a) for a in seg.get("orientations", (0.0,))]
            has_faces = "lower_face" in seg or "upper_face" in seg
            if has_faces and ("lower_face" not in seg or "upper_face" not in seg or "curve_radius" in seg):
                raise GeometryError(f"segments[{s}]: give `curve_radius` or both `lower_face` and `upper_face`")
            if has_faces:
                pair = (seg["lower_face"], seg["upper_face"])
            else:
                rr = float(seg.get("curve_radius", 0.006))
                pair = (Circle(rr), Circle(rr)) if math.isfinite(rr) and rr > 0 else None
            if not pattern:
                raise GeometryError(f"segments[{s}]: `orientations` must not be empty")
            for q in range(nj):
                lengths.append(float(seg.get("disk_length", 0.012)))
                radii.append(float(seg.get("disk_radius", 0.005)))
                masses.append(seg.get("disk_mass"))
                thetas.append(pattern[q % len(pattern)])
                if has_faces:
                    eq = isinstance(pair[0], Circle) and isinstance(pair[1], Circle) and pair[0].radius == pair[1].radius
                    rs.append(pair[0].radius if eq else math.nan)
                else:
                    rs.append(float(seg.get("curve_radius", 0.006)))
                faces.append(pair)
            disk += nj
            for t, ts in enumerate(seg.get("tendon_sets", [])):
                unknown = set(ts) - {"count", "first_angle", "angles", "offset", "stiffness", "pretension",
                                     "friction"}
                if unknown:
                    raise GeometryError(f"segments[{s}].tendon_sets[{t}]: unknown field(s) {sorted(unknown)}")
                if "angles" in ts:
                    if "count" in ts or "first_angle" in ts:
                        raise GeometryError(
                            f"segments[{s}].tendon_sets[{t}]: give either `angles` or `count`/`first_angle`, not both")
                    angles = [float(a) for a in ts["angles"]]
                else:
                    count = ts.get("count")
                    if not isinstance(count, (int, np.integer)) or isinstance(count, bool) or count < 1:
                        raise GeometryError(
                            f"segments[{s}].tendon_sets[{t}]: `count` must be a whole number >= 1, got {count!r}")
                    if len(tendons) + count > COUNT_LIMIT:
                        raise GeometryError(f"segments[{s}].tendon_sets[{t}]: `count` {count} makes more than "
                                            f"vnlkit's limit of {COUNT_LIMIT} tendons")
                    a0 = float(ts.get("first_angle", 0.0))
                    angles = [a0 + 2 * math.pi * q / count for q in range(count)]
                for a in angles:
                    tendons.append((round(math.fmod(math.fmod(a, 2 * math.pi) + 2 * math.pi, 2 * math.pi), 12),
                                    disk, a, float(ts.get("offset", 0.0035)), ts.get("stiffness"),
                                    ts.get("pretension"), ts.get("friction")))
        tendons.sort(key=lambda x: (x[0], x[1]))
        has_mass = [mm is not None for mm in masses]
        if any(has_mass) and not all(has_mass):
            raise GeometryError("give a mass for every disk (base and every segment) or for none")
        general = not all(math.isfinite(v) for v in rs) and all(p is not None for p in faces)
        stiff = ([math.nan if t[4] is None else float(t[4]) for t in tendons]
                 if any(t[4] is not None for t in tendons) else None)
        pre = ([0.0 if t[5] is None else float(t[5]) for t in tendons]
               if any(t[5] is not None for t in tendons) else None)
        has_mu = any(t[6] is not None for t in tendons)
        friction = [float(t[6]) if t[6] is not None else 0.0 for t in tendons] if has_mu else None
        return cls(
            disk_lengths=lengths, disk_radii=radii, joint_orientations=thetas,
            curve_radii=None if general else rs, faces=faces if general else None,
            tendon_angles=[t[2] for t in tendons], tendon_offsets=[t[3] for t in tendons],
            tendon_end_disks=[t[1] for t in tendons],
            disk_masses=[float(x) for x in masses] if all(has_mass) else None, name=name,
            tendon_stiffnesses=stiff, tendon_pretensions=pre, tendon_friction=friction)

    def replace(self, **changes) -> "Manipulator":
        """A copy with some fields changed (validated again)."""
        fields = dict(disk_lengths=self.disk_lengths, disk_radii=self.disk_radii,
                      joint_orientations=self.joint_orientations, curve_radii=self.curve_radii,
                      tendon_angles=self.tendon_angles, tendon_offsets=self.tendon_offsets,
                      tendon_end_disks=self.tendon_end_disks, disk_masses=self.disk_masses, name=self.name,
                      mass_source=self.mass_source, loads=self.loads, faces=self.faces,
                      tendon_stiffnesses=self.tendon_stiffnesses, tendon_pretensions=self.tendon_pretensions,
                      tendon_friction=self.tendon_friction)
        if "curve_radii" in changes and "faces" not in changes:
            fields["faces"] = None
        if "faces" in changes and "curve_radii" not in changes:
            fields["curve_radii"] = None
        fields.update(changes)
        return type(self)(**fields)

    # ------------------------------------------------------------------ derived
    @property
    def n_disks(self) -> int:
        """Number of disks, base included."""
        return int(self.disk_lengths.size)

    @property
    def n_joints(self) -> int:
        """Number of rolling joints (``n_disks - 1``)."""
        return int(self.joint_orientations.size)

    @property
    def n_tendons(self) -> int:
        """Number of tendons; the order of tensions everywhere."""
        return int(self.tendon_angles.size)

    @property
    def straight_length(self) -> float:
        """Total length along the axis when straight, m (sum of disk lengths)."""
        return float(self.disk_lengths.sum())

    @cached_property
    def crossing(self) -> np.ndarray:
        """``(n_tendons, n_joints)`` bool: tendon j crosses joint k (column ``k - 1``)."""
        k = np.arange(1, self.n_joints + 1)
        out = k[None, :] <= self.tendon_end_disks[:, None]
        out.setflags(write=False)
        return out

    @cached_property
    def lateral_offsets(self) -> np.ndarray:
        r"""``(n_tendons, n_joints)`` m: hole offset perpendicular to each joint's rolling axis.

        .. math:: y_{jk} = d_j \sin(\tau_j - \theta_k)

        Positive on the side toward which the joint's y axis points; a tendon
        with ``y > 0`` pulls its joint to a negative angle.
        """
        y = self.tendon_offsets[:, None] * np.sin(self.tendon_angles[:, None] - self.joint_orientations[None, :])
        y.setflags(write=False)
        return y

    @cached_property
    def crossing_offsets(self) -> np.ndarray:
        """``(n_tendons, n_joints)`` m: :attr:`lateral_offsets` where the tendon crosses the joint, else 0."""
        out = np.where(self.crossing, self.lateral_offsets, 0.0)
        out.setflags(write=False)
        return out

    @cached_property
    def crossing_heights(self) -> np.ndarray:
        """``(n_tendons, n_joints)`` m: ``sqrt(r_k^2 - y_jk^2)`` where the tendon crosses the joint, else 0.

        The height of the hole's exit above the centre of the face's cylinder.
        """
        y = np.where(self.crossing, self.lateral_offsets, 0.0)
        out = np.where(self.crossing, np.sqrt(self.curve_radii ** 2 - y * y), 0.0)
        out.setflags(write=False)
        return out

    @cached_property
    def span_angles(self) -> np.ndarray:
        """``(n_tendons, n_joints)`` rad: ``psi_jk = asin(y_jk / r_k)`` where the tendon crosses, else 0.

        The span of tendon j at joint k is ``2 r_k (1 - cos(psi_jk + phi_k / 2))``.
        """
        out = np.arcsin(self.crossing_offsets / self.curve_radii)
        out.setflags(write=False)
        return out

    @cached_property
    def contact_range(self) -> np.ndarray:
        """``(n_joints,)`` rad: the largest ``|phi|`` that keeps each joint's contact on its curved faces."""
        if self.equal_circles:
            c = np.minimum(self.disk_radii[:-1], self.disk_radii[1:])
            out = contact_range_bound(self.curve_radii, c)
        else:
            c = self.disk_radii
            out = np.array([js.range(c[k], c[k + 1]) for k, js in enumerate(self.joint_shapes)])
        out.setflags(write=False)
        return out

    @cached_property
    def joint_shapes(self) -> tuple:
        """Per joint, its :class:`~vnlkit.JointShape` (the two faces and the rolling between them)."""
        return tuple(JointShape(lo, up) for lo, up in self.faces)

    @cached_property
    def equal_circles(self) -> bool:
        """Every joint has two circular faces of one radius (the paper's case: the closed forms and kernels apply)."""
        return all(js.equal_circles for js in self.joint_shapes)

    @cached_property
    def face_depths(self) -> np.ndarray:
        """``(n_tendons, n_joints, 2)`` m: depth of joint k's lower and upper face at tendon j's lateral offset."""
        y = self.lateral_offsets
        out = np.empty(y.shape + (2,))
        for k, (lo, up) in enumerate(self.faces):
            out[:, k, 0] = lo.depth(y[:, k])
            out[:, k, 1] = up.depth(y[:, k])
        out.setflags(write=False)
        return out

    @cached_property
    def masses(self) -> np.ndarray:
        """``(n_disks,)`` kg: ``disk_masses`` if given, else :data:`DEFAULT_DENSITY` x each disk's volume."""
        if self.disk_masses is not None:
            return self.disk_masses
        out = DEFAULT_DENSITY * disk_volumes(self.disk_lengths, self.disk_radii, faces=self.faces)
        out.setflags(write=False)
        return out

    @property
    def mass_note(self) -> str:
        """Where :attr:`masses` came from (``vnlkit show`` prints it)."""
        if self.disk_masses is not None:
            return self.mass_source or "given per disk"
        return f"not given: default density {DEFAULT_DENSITY:g} kg/m^3 (PLA) x disk volume"

    def __eq__(self, other):
        if not isinstance(other, Manipulator):
            return NotImplemented
        same = all(np.array_equal(getattr(self, a), getattr(other, a)) for a in (
            "disk_lengths", "disk_radii", "joint_orientations", "tendon_angles",
            "tendon_offsets", "tendon_end_disks"))  # curve_radii follow from the faces
        same = same and self.faces == other.faces
        if (self.disk_masses is None) != (other.disk_masses is None):
            return False
        if self.disk_masses is not None and not np.array_equal(self.disk_masses, other.disk_masses):
            return False
        for a in ("tendon_stiffnesses", "tendon_pretensions"):
            mine, theirs = getattr(self, a), getattr(other, a)
            if (mine is None) != (theirs is None) or (
                    mine is not None and not np.array_equal(mine, theirs, equal_nan=True)):
                return False
        if (self.tendon_friction is None) != (other.tendon_friction is None):
            return False
        if self.tendon_friction is not None and not np.array_equal(self.tendon_friction, other.tendon_friction):
            return False
        return same and self.name == other.name and self.loads == other.loads

    __hash__ = None  # mutable-looking arrays; compare with ==

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return (f"Manipulator({label}{self.n_disks} disks, {self.n_joints} joints, {self.n_tendons} tendons, "
                f"{self.straight_length * 1e3:.6g} mm)")

    def _repr_html_(self) -> str:
        """Notebook display: the geometry tables and a side view (see :mod:`vnlkit._display`)."""
        from ._display import manipulator_html

        return manipulator_html(self)
