"""Printable disks (optional extra ``cad``): one watertight STL per distinct disk, built by CSG.

Each disk is the constructive solid ``cylinder(c, L)`` intersected with the
solids under its curved top face and above its curved bottom face (a cylinder
of the joint's radius about the rolling axis, united with the half-space
beyond its centre), less a vertical hole of the given diameter for every tendon
that passes through it -- all with manifold3d, which guarantees a manifold
(watertight) result.  STL files are in millimetres, in the disk's own frame:
origin at the apex of its bottom face, x along its bottom rolling axis.
"""

from __future__ import annotations

import json
import math

import numpy as np

from ._atomic import check_parent, staged_dir
from ._errors import GeometryError
from ._io import load

__all__ = ["disk_solid", "write_disks", "distinct_disks"]


def _reference_angle(m, i):
    """The angle that becomes the disk's own x axis: its bottom rolling axis (the base: its top one)."""
    return float(m.joint_orientations[i - 1] if i >= 1 else m.joint_orientations[0])


def _holes(m, i):
    ref = _reference_angle(m, i)
    out = []
    for j in range(m.n_tendons):
        if i <= m.tendon_end_disks[j]:
            a = math.fmod(m.tendon_angles[j] - ref, 2 * math.pi) % (2 * math.pi)
            out.append((a, float(m.tendon_offsets[j])))
    return sorted(out)


def _signature(m, i):
    ref = _reference_angle(m, i)
    faces = []
    for k in (i, i + 1):  # bottom face (joint i) and top face (joint i+1)
        if 1 <= k <= m.n_joints:
            rel = math.fmod(m.joint_orientations[k - 1] - ref, math.pi) % math.pi
            faces.append((round(float(m.curve_radii[k - 1]), 12), round(rel, 9)))
        else:
            faces.append(None)
    holes = tuple((round(a, 9), round(d, 12)) for a, d in _holes(m, i))
    return (round(float(m.disk_lengths[i]), 12), round(float(m.disk_radii[i]), 12), tuple(faces), holes)


def distinct_disks(manipulator) -> list[list[int]]:
    """Groups of disk indices that are the same part (same shape in their own frames)."""
    m = load(manipulator)
    groups: dict = {}
    for i in range(m.n_disks):
        groups.setdefault(_signature(m, i), []).append(i)
    return list(groups.values())


def disk_solid(manipulator, i: int, hole_diameter: float, segments: int = 128):
    """Disk ``i`` as a ``manifold3d.Manifold`` in metres, in its own frame (see the module notes)."""
    from manifold3d import Manifold

    m = load(manipulator)
    L, c = float(m.disk_lengths[i]), float(m.disk_radii[i])
    t, where = m.rim_clearance(i)
    if t <= 0:
        raise GeometryError(f"disks[{i}]: its curved faces cross {where} (length {L * 1e3:g} mm, "
                            f"{-t * 1e3:.3g} mm too short): it cannot be made as a solid disk")
    ref = _reference_angle(m, i)
    big = 4 * (c + L + float(m.curve_radii.max()))
    body = Manifold.cylinder(L, c, circular_segments=segments)
    for k, top in ((i + 1, True), (i, False)):
        if not 1 <= k <= m.n_joints:
            continue
        r = float(m.curve_radii[k - 1])
        th = math.degrees(m.joint_orientations[k - 1] - ref)
        centre = L - r if top else r
        # a cylinder of radius r about the rolling axis (x rotated by th), through (0, 0, centre)
        cyl = (Manifold.cylinder(big, r, circular_segments=4 * segments, center=True)
               .rotate((0.0, 90.0, 0.0)).rotate((0.0, 0.0, th)).translate((0.0, 0.0, centre)))
        beyond = Manifold.cube((big, big, big), center=True).translate((0.0, 0.0, centre - big / 2 if top
                                                                       else centre + big / 2))
        body = body ^ (cyl + beyond)
    hr = hole_diameter / 2
    for a, d in _holes(m, i):
        if d + hr >= c:
            raise GeometryError(f"disks[{i}]: a {hole_diameter * 1e3:g} mm hole at offset {d * 1e3:g} mm breaks "
                                f"through the rim (radius {c * 1e3:g} mm)")
        hole = Manifold.cylinder(L + 2 * big, hr, circular_segments=48).translate(
            (d * math.cos(a), d * math.sin(a), -big))
        body = body - hole
    holes = _holes(m, i)
    for q in range(len(holes)):
        for p in range(q):
            (a1, d1), (a2, d2) = holes[q], holes[p]
            gap = math.hypot(d1 * math.cos(a1) - d2 * math.cos(a2), d1 * math.sin(a1) - d2 * math.sin(a2))
            if gap <= hole_diameter:
                raise GeometryError(f"disks[{i}]: holes of {hole_diameter * 1e3:g} mm overlap ({gap * 1e3:.3g} mm "
                                    f"apart centre to centre)")
    return body


def _trimesh(solid, scale=1e3):
    import trimesh

    mesh = solid.to_mesh()
    verts = np.asarray(mesh.vert_properties)[:, :3] * scale
    return trimesh.Trimesh(verts, np.asarray(mesh.tri_verts), process=True)


def write_disks(manipulator, directory, hole_diameter: float = 0.8e-3) -> list[dict]:
    """Write ``disk-{q}.stl`` per distinct disk (mm) and ``disks.json`` (which disks use which file).

    The files are staged and land in ``directory`` together when every one is
    complete (``directory`` is created if missing; its parent must exist).

    Parameters
    ----------
    hole_diameter : float
        m, diameter of the tendon holes.

    Returns
    -------
    list of dict
        Per file: ``file``, ``disks``, ``watertight``, ``volume_mm3``, ``extents_mm``.
    """
    m = load(manipulator)
    if not (math.isfinite(hole_diameter) and hole_diameter > 0):
        raise GeometryError(f"hole diameter must be positive, got {hole_diameter * 1e3:g} mm")
    check_parent(directory)
    solids = [(group, disk_solid(m, group[0], hole_diameter)) for group in distinct_disks(m)]  # errors first
    report = []
    # staged: the files land in DIR together when all are written; earlier disk-N.stl not rewritten are removed
    with staged_dir(directory, stale="disk-*.stl") as stage:
        for q, (group, solid) in enumerate(solids):
            mesh = _trimesh(solid)
            name = f"disk-{q}.stl"
            mesh.export(stage / name)
            report.append({"file": name, "disks": group, "watertight": bool(mesh.is_watertight),
                           "volume_mm3": float(mesh.volume), "extents_mm": [float(x) for x in mesh.extents],
                           "frame": "origin at the bottom apex, x along the bottom rolling axis, mm"})
        (stage / "disks.json").write_text(json.dumps({"manipulator": m.name, "hole_diameter_mm": hole_diameter * 1e3,
                                                      "parts": report}, indent=2))
    return report
