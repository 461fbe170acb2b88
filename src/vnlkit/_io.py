"""Manipulator files (TOML): reading the explicit and compact forms, writing the explicit form.

Files use millimetres, degrees and grams, and say so in every key
(``length_mm``, ``angle_deg``, ``mass_g``); the Python API is SI.  Unknown keys
are errors, and every error names the file, the field and the index.
"""

from __future__ import annotations

import json
import math
import tomllib
from importlib import resources
from pathlib import Path


from ._errors import FileFormatError, GeometryError
from ._faces import Circle, Ellipse, face_from_mapping
from ._geometry import COUNT_LIMIT, Manipulator

__all__ = ["load", "loads_toml", "save", "dumps_toml", "builtin_names"]

_BUILTINS = tuple(f"paper-{i}" for i in range(1, 7))


def builtin_names() -> tuple[str, ...]:
    """Names usable wherever a file path is accepted: ``paper-1`` .. ``paper-6``."""
    return _BUILTINS


class _Reader:
    """Typed access to a TOML table with paths like ``disks[3].length_mm`` in errors."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, what: str):
        raise FileFormatError(f"{self.source}: {where}: {what}")

    def keys(self, table: dict, where: str, allowed: set, required: set = frozenset()):
        if not isinstance(table, dict):
            self.fail(where, f"expected a table, got {type(table).__name__}")
        unknown = sorted(set(table) - allowed)
        if unknown:
            self.fail(f"{where}.{unknown[0]}" if where else unknown[0],
                      f"unknown key (allowed: {', '.join(sorted(allowed))})")
        missing = sorted(required - set(table))
        if missing:
            self.fail(where or "top level", f"missing key `{missing[0]}`")

    def number(self, table: dict, key: str, where: str, default=None, positive=False, nonneg=False):
        if key not in table:
            if default is None:
                self.fail(where, f"missing key `{key}`")
            return default
        v = table[key]
        path = f"{where}.{key}" if where else key
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(path, f"expected a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            self.fail(path, f"must be finite, got {v}")
        if positive and v <= 0:
            self.fail(path, f"must be positive, got {v:g}")
        if nonneg and v < 0:
            self.fail(path, f"must be >= 0, got {v:g}")
        return v

    def integer(self, table: dict, key: str, where: str, minimum: int, maximum: int | None = None):
        path = f"{where}.{key}"
        if key not in table:
            self.fail(where, f"missing key `{key}`")
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(path, f"expected a whole number, got {v!r}")
        if v < minimum:
            self.fail(path, f"must be >= {minimum}, got {v}")
        if maximum is not None and v > maximum:
            self.fail(path, f"must be <= {maximum} (vnlkit's limit), got {v}")
        return v

    def vector(self, table: dict, key: str, where: str):
        path = f"{where}.{key}"
        out = self.numbers(table, key, where, None)
        if len(out) != 3:
            self.fail(path, f"expected a list of 3 numbers, got {table[key]!r}")
        return out

    def numbers(self, table: dict, key: str, where: str, default):
        path = f"{where}.{key}"
        if key not in table:
            if default is None:
                self.fail(where, f"missing key `{key}`")
            return default
        v = table[key]
        if not isinstance(v, list) or not v:
            self.fail(path, f"expected a non-empty list of numbers, got {v!r}")
        out = []
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                self.fail(f"{path}[{i}]", f"expected a finite number, got {x!r}")
            out.append(float(x))
        return out

    def faces(self, table: dict, where: str):
        """``(lower, upper)`` faces of a joint or segment table, or None for ``curve_radius_mm``."""
        has = [k in table for k in ("lower_face", "upper_face")]
        if not any(has):
            return None
        if not all(has):
            self.fail(where, "give both `lower_face` and `upper_face` (or `curve_radius_mm` for two equal circles)")
        if "curve_radius_mm" in table:
            self.fail(where, "give `curve_radius_mm` or `lower_face`/`upper_face`, not both")
        try:
            return tuple(face_from_mapping(table[k], f"{where}.{k}") for k in ("lower_face", "upper_face"))
        except GeometryError as e:
            raise FileFormatError(f"{self.source}: {e}") from None

    def array_of_tables(self, doc: dict, key: str):
        v = doc.get(key)
        if not isinstance(v, list) or not v or not all(isinstance(t, dict) for t in v):
            self.fail(key, "expected at least one [[" + key + "]] table")
        return v


_DISK_KEYS = {"length_mm", "radius_mm", "mass_g"}
_JOINT_KEYS = {"orientation_deg", "curve_radius_mm", "lower_face", "upper_face"}
_TENDON_KEYS = {"angle_deg", "offset_mm", "end_disk", "stiffness_N_per_mm", "pretension_N", "friction"}
_TENDON_REQUIRED = {"angle_deg", "offset_mm", "end_disk"}
_TOP_KEYS = {"name", "disks", "joints", "tendons", "base", "segments", "density_kg_m3", "loads"}
_SEGMENT_KEYS = {"joints", "disk_length_mm", "disk_radius_mm", "curve_radius_mm", "orientations_deg",
                 "disk_mass_g", "tendon_sets", "lower_face", "upper_face"}
_SET_KEYS = {"count", "first_angle_deg", "angles_deg", "offset_mm", "stiffness_N_per_mm", "pretension_N",
             "friction"}
_LOAD_KEYS = {"gravity_m_s2", "tip_force_N", "tip_moment_Nm", "point_forces"}
_POINT_KEYS = {"disk", "force_N", "point_mm"}


def _explicit(doc: dict, rd: _Reader) -> dict:
    disks = rd.array_of_tables(doc, "disks")
    joints = rd.array_of_tables(doc, "joints")
    tendons = rd.array_of_tables(doc, "tendons")
    if len(joints) != len(disks) - 1:
        rd.fail("joints", f"{len(disks)} [[disks]] need {len(disks) - 1} [[joints]], got {len(joints)}")
    L, c, mass = [], [], []
    for i, t in enumerate(disks):
        w = f"disks[{i}]"
        rd.keys(t, w, _DISK_KEYS, {"length_mm", "radius_mm"})
        L.append(rd.number(t, "length_mm", w, positive=True) * 1e-3)
        c.append(rd.number(t, "radius_mm", w, positive=True) * 1e-3)
        mass.append(rd.number(t, "mass_g", w, nonneg=True) * 1e-3 if "mass_g" in t else None)
    if any(x is not None for x in mass) and not all(x is not None for x in mass):
        i = next(i for i, x in enumerate(mass) if x is None)
        rd.fail(f"disks[{i}]", "missing key `mass_g` (give it for every disk or for none)")
    th, r, faces = [], [], []
    for k, t in enumerate(joints):
        w = f"joints[{k}]"
        rd.keys(t, w, _JOINT_KEYS)
        pair = rd.faces(t, w)
        if pair is None and "curve_radius_mm" not in t:
            rd.fail(w, "missing key `curve_radius_mm` (or `lower_face` and `upper_face`)")
        th.append(math.radians(rd.number(t, "orientation_deg", w)))
        if pair is None:
            r.append(rd.number(t, "curve_radius_mm", w, positive=True) * 1e-3)
            pair = (Circle(r[-1]), Circle(r[-1]))
        elif isinstance(pair[0], Circle) and isinstance(pair[1], Circle) and pair[0].radius == pair[1].radius:
            r.append(pair[0].radius)  # two equal circles: the same as curve_radius_mm
        faces.append(pair)
    general = any(not (isinstance(a, Circle) and isinstance(b, Circle) and a.radius == b.radius) for a, b in faces)
    tau, d, ends, stiff, pre, mu = [], [], [], [], [], []
    for j, t in enumerate(tendons):
        w = f"tendons[{j}]"
        rd.keys(t, w, _TENDON_KEYS, _TENDON_REQUIRED)
        k, t0 = _elastic(t, w, rd)
        stiff.append(k)
        pre.append(t0)
        mu.append(rd.number(t, "friction", w, nonneg=True) if "friction" in t else None)
        tau.append(math.radians(rd.number(t, "angle_deg", w)))
        d.append(rd.number(t, "offset_mm", w, positive=True) * 1e-3)
        ends.append(rd.integer(t, "end_disk", w, 1))
        if ends[-1] > len(disks) - 1:
            rd.fail(f"{w}.end_disk", f"must be a disk in 1..{len(disks) - 1}, got {ends[-1]}")
    return dict(disk_lengths=L, disk_radii=c, joint_orientations=th, curve_radii=None if general else r,
                faces=tuple(faces) if general else None, tendon_angles=tau, tendon_offsets=d, tendon_end_disks=ends,
                disk_masses=mass if all(x is not None for x in mass) else None,
                tendon_stiffnesses=([math.nan if x is None else x for x in stiff]
                                    if any(x is not None for x in stiff) else None),
                tendon_pretensions=([0.0 if x is None else x for x in pre]
                                    if any(x is not None for x in pre) else None),
                tendon_friction=[x or 0.0 for x in mu] if any(x is not None for x in mu) else None)


def _elastic(t: dict, where: str, rd: _Reader):
    """A tendon's (or tendon set's) optional stiffness (N/m, from ``stiffness_N_per_mm``) and pretension (N)."""
    k = rd.number(t, "stiffness_N_per_mm", where, positive=True) * 1e3 if "stiffness_N_per_mm" in t else None
    t0 = rd.number(t, "pretension_N", where, nonneg=True) if "pretension_N" in t else None
    return k, t0


def _compact(doc: dict, rd: _Reader) -> dict:
    base = doc.get("base", {})
    rd.keys(base, "base", _DISK_KEYS, set())
    segs = rd.array_of_tables(doc, "segments")
    segments = []
    for s, seg in enumerate(segs):
        w = f"segments[{s}]"
        rd.keys(seg, w, _SEGMENT_KEYS, {"joints", "tendon_sets"} if s == len(segs) - 1 else {"joints"})
        out = dict(joints=rd.integer(seg, "joints", w, 1, COUNT_LIMIT),
                   disk_length=rd.number(seg, "disk_length_mm", w, 12.0, positive=True) * 1e-3,
                   disk_radius=rd.number(seg, "disk_radius_mm", w, 5.0, positive=True) * 1e-3,
                   orientations=[math.radians(a) for a in rd.numbers(seg, "orientations_deg", w, [0.0])])
        pair = rd.faces(seg, w)
        if pair is None:
            out["curve_radius"] = rd.number(seg, "curve_radius_mm", w, 6.0, positive=True) * 1e-3
        else:
            out["lower_face"], out["upper_face"] = pair
        if "disk_mass_g" in seg:
            out["disk_mass"] = rd.number(seg, "disk_mass_g", w, nonneg=True) * 1e-3
        sets = seg.get("tendon_sets", [])
        if not isinstance(sets, list):
            rd.fail(f"{w}.tendon_sets", "expected [[segments.tendon_sets]] tables")
        out["tendon_sets"] = []
        for t, ts in enumerate(sets):
            wt = f"{w}.tendon_sets[{t}]"
            rd.keys(ts, wt, _SET_KEYS, set())
            item = dict(offset=rd.number(ts, "offset_mm", wt, 3.5, positive=True) * 1e-3)
            k, t0 = _elastic(ts, wt, rd)
            if k is not None:
                item["stiffness"] = k
            if t0 is not None:
                item["pretension"] = t0
            if "friction" in ts:
                item["friction"] = rd.number(ts, "friction", wt, nonneg=True)
            if "angles_deg" in ts:
                if "count" in ts or "first_angle_deg" in ts:
                    rd.fail(wt, "give either `angles_deg` or `count` and `first_angle_deg`, not both")
                item["angles"] = [math.radians(a) for a in rd.numbers(ts, "angles_deg", wt, None)]
            else:
                item["count"] = rd.integer(ts, "count", wt, 1, COUNT_LIMIT)
                item["first_angle"] = math.radians(rd.number(ts, "first_angle_deg", wt, 0.0))
            out["tendon_sets"].append(item)
        segments.append(out)
    base_mass = rd.number(base, "mass_g", "base", nonneg=True) * 1e-3 if "mass_g" in base else None
    try:
        m = Manipulator.from_segments(
            segments, base_length=rd.number(base, "length_mm", "base", 12.0, positive=True) * 1e-3,
            base_radius=rd.number(base, "radius_mm", "base", 5.0, positive=True) * 1e-3, base_mass=base_mass)
    except GeometryError as e:
        rd.fail("segments", str(e))
    return dict(disk_lengths=m.disk_lengths, disk_radii=m.disk_radii, joint_orientations=m.joint_orientations,
                curve_radii=m.curve_radii if m.equal_circles else None, faces=None if m.equal_circles else m.faces,
                tendon_angles=m.tendon_angles, tendon_offsets=m.tendon_offsets,
                tendon_end_disks=m.tendon_end_disks, disk_masses=m.disk_masses,
                tendon_stiffnesses=m.tendon_stiffnesses, tendon_pretensions=m.tendon_pretensions,
                tendon_friction=m.tendon_friction)


def _loads_table(doc: dict, rd: _Reader):
    from ._loads import Loads, PointForce

    t = doc["loads"]
    rd.keys(t, "loads", _LOAD_KEYS, set())
    kw = {}
    if "gravity_m_s2" in t:
        kw["gravity"] = rd.vector(t, "gravity_m_s2", "loads")
    if "tip_force_N" in t:
        kw["tip_force"] = rd.vector(t, "tip_force_N", "loads")
    if "tip_moment_Nm" in t:
        kw["tip_moment"] = rd.vector(t, "tip_moment_Nm", "loads")
    points = []
    raw_points = t.get("point_forces", [])
    if not isinstance(raw_points, list):
        rd.fail("loads.point_forces", "expected [[loads.point_forces]] tables")
    for q, pf in enumerate(raw_points):
        w = f"loads.point_forces[{q}]"
        rd.keys(pf, w, _POINT_KEYS, _POINT_KEYS)
        disk = rd.integer(pf, "disk", w, 0)
        points.append(PointForce(disk=disk, force=rd.vector(pf, "force_N", w),
                                 point=[x * 1e-3 for x in rd.vector(pf, "point_mm", w)]))
    if points:
        kw["point_forces"] = tuple(points)
    return Loads(**kw)


def loads_toml(text: str, source: str = "<string>") -> Manipulator:
    """Parse a manipulator from TOML text (explicit or compact form); see :func:`load`."""
    rd = _Reader(source)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise FileFormatError(f"{source}: not valid TOML: {e}") from None
    rd.keys(doc, "", _TOP_KEYS)
    explicit = any(k in doc for k in ("disks", "joints", "tendons"))
    compact = any(k in doc for k in ("base", "segments"))
    if explicit and compact:
        rd.fail("top level", "mixes the explicit form ([[disks]], [[joints]], [[tendons]]) with the compact "
                             "form ([base], [[segments]]); use one")
    if not explicit and not compact:
        rd.fail("top level", "no manipulator: expected [[disks]], [[joints]] and [[tendons]], or [[segments]]")
    name = doc.get("name", "")
    if not isinstance(name, str):
        rd.fail("name", f"expected a string, got {name!r}")
    fields = _explicit(doc, rd) if explicit else _compact(doc, rd)
    mass_source = "file (mass_g)" if fields["disk_masses"] is not None else ""
    if "density_kg_m3" in doc:
        rho = rd.number(doc, "density_kg_m3", "", positive=True)
        if fields["disk_masses"] is not None:
            rd.fail("density_kg_m3", "give disk masses (mass_g) or a density, not both")
        from ._geometry import disk_volumes

        fields["disk_masses"] = rho * disk_volumes(fields["disk_lengths"], fields["disk_radii"],
                                                   fields["curve_radii"], faces=fields["faces"])
        mass_source = f"density {rho:g} kg/m^3 times each disk's volume"
    try:
        m = Manipulator(**fields, name=name, mass_source=mass_source)
    except GeometryError as e:
        raise FileFormatError(f"{source}: {e}") from None
    if "loads" in doc:
        m = m.replace(loads=_loads_table(doc, rd))
    return m


def load(source) -> Manipulator:
    """Load a manipulator from a TOML file, a built-in name, or pass one through.

    Parameters
    ----------
    source : str, path or Manipulator
        ``"paper-1"`` .. ``"paper-6"`` (the paper's manipulators, see
        :func:`vnlkit.paper_cases`), the path of a TOML file in the explicit
        or compact form (see the README), or a :class:`Manipulator`.

    Returns
    -------
    Manipulator

    Raises
    ------
    FileFormatError
        Missing or unreadable file, bad TOML, unknown or missing keys, bad
        values -- the message names the file, the field and the index.

    Examples
    --------
    >>> m = load("paper-4")
    >>> m.n_joints, m.n_tendons, m.tendon_end_disks.tolist()
    (8, 8, [4, 8, 4, 8, 4, 8, 4, 8])
    """
    if isinstance(source, Manipulator):
        return source
    if isinstance(source, str) and source in _BUILTINS:
        text = resources.files("vnlkit").joinpath("data", f"{source}.toml").read_text()
        return loads_toml(text, source)
    if not isinstance(source, (str, Path)):
        raise FileFormatError(f"Expected a manipulator, a file path or a built-in name, got {type(source).__name__}")
    path = Path(source)
    if path.exists() and not path.is_file():
        raise FileFormatError(f"{source}: not a file")
    if not path.is_file():
        hint = f" (built-in names: {', '.join(_BUILTINS)})" if path.suffix == "" else ""
        raise FileFormatError(f"{source}: no such file{hint}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise FileFormatError(f"{source}: cannot read: {e}") from None
    return loads_toml(text, str(source))


def _num(x: float) -> str:
    """A TOML float that reads back to the same double."""
    x = float(x)
    s = repr(x)
    return s if ("." in s or "e" in s or "n" in s) else s + ".0"


def _file_value(x: float, to_file, from_file) -> float:
    """The file value ``v`` nearest ``to_file(x)`` that reads back exactly: ``from_file(v) == x``.

    A short decimal is preferred; otherwise the neighbouring doubles are
    tried, so that a value that came from a file goes back to it unchanged.
    """
    x = float(x)
    v = to_file(x)
    short = float(f"{v:.12g}")
    if from_file(short) == x:
        return short
    cand_up = cand_down = v
    for _ in range(16):
        for c in (cand_up, cand_down):
            if from_file(c) == x:
                return c
        cand_up, cand_down = math.nextafter(cand_up, math.inf), math.nextafter(cand_down, -math.inf)
    return v


def _mm(x: float) -> float:
    return _file_value(x, lambda v: v * 1e3, lambda v: v * 1e-3)


def _deg(x: float) -> float:
    return _file_value(x, math.degrees, math.radians)


def _face_toml(face) -> str:
    """A face as an inline TOML table, exact (mm)."""
    if isinstance(face, Circle):
        return f"{{ radius_mm = {_num(_mm(face.radius))} }}"
    if isinstance(face, Ellipse):
        return f"{{ ellipse_mm = [{_num(_mm(face.a))}, {_num(_mm(face.b))}] }}"
    pts = ", ".join(f"[{_num(_mm(y))}, {_num(_mm(h))}]" for y, h in face.points)
    return f"{{ points_mm = [{pts}] }}"


def dumps_toml(manipulator: Manipulator) -> str:
    """The explicit TOML form of a manipulator, exact: ``loads_toml(dumps_toml(m)) == m``.

    Examples
    --------
    >>> m = load("paper-1")
    >>> loads_toml(dumps_toml(m)) == m
    True
    """
    m = manipulator
    lines = []
    if m.name:
        lines.append(f"name = {json.dumps(m.name)}")
        lines.append("")
    for i in range(m.n_disks):
        lines.append("[[disks]]" + ("  # base, fixed" if i == 0 else ""))
        lines.append(f"length_mm = {_num(_mm(m.disk_lengths[i]))}")
        lines.append(f"radius_mm = {_num(_mm(m.disk_radii[i]))}")
        if m.disk_masses is not None:
            lines.append(f"mass_g = {_num(_mm(m.disk_masses[i]))}")
        lines.append("")
    for k in range(m.n_joints):
        lines.append(f"[[joints]]  # joint {k + 1}: disk {k} / disk {k + 1}")
        lines.append(f"orientation_deg = {_num(_deg(m.joint_orientations[k]))}")
        if m.joint_shapes[k].equal_circles:
            lines.append(f"curve_radius_mm = {_num(_mm(m.curve_radii[k]))}")
        else:
            for key, face in zip(("lower_face", "upper_face"), m.faces[k]):
                lines.append(f"{key} = {_face_toml(face)}")
        lines.append("")
    for j in range(m.n_tendons):
        lines.append(f"[[tendons]]  # tension {j}")
        lines.append(f"angle_deg = {_num(_deg(m.tendon_angles[j]))}")
        lines.append(f"offset_mm = {_num(_mm(m.tendon_offsets[j]))}")
        lines.append(f"end_disk = {int(m.tendon_end_disks[j])}")
        if m.tendon_stiffnesses is not None and not math.isnan(m.tendon_stiffnesses[j]):
            k = _file_value(m.tendon_stiffnesses[j], lambda v: v * 1e-3, lambda v: v * 1e3)
            lines.append(f"stiffness_N_per_mm = {_num(k)}")
        if m.tendon_pretensions is not None:
            lines.append(f"pretension_N = {_num(m.tendon_pretensions[j])}")
        if m.tendon_friction is not None:
            lines.append(f"friction = {_num(m.tendon_friction[j])}")
        lines.append("")
    if m.loads is not None:
        lines.extend(m.loads.toml_lines())
    return "\n".join(lines).rstrip() + "\n"


def save(manipulator: Manipulator, path) -> None:
    """Write a manipulator to ``path`` in the explicit TOML form (round-trips exactly).

    Written atomically (a temporary file, renamed when complete); the parent
    directory must exist.
    """
    from ._atomic import write_text

    write_text(path, dumps_toml(load(manipulator)))
