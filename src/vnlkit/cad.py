"""Printable disks (optional extra ``cad``): one watertight STL per distinct disk, built by CSG.

Each disk is the constructive solid ``cylinder(c, L)`` intersected with the
solids under its top face and above its bottom face, less a vertical hole of
the given diameter for every tendon that passes through it -- all with
manifold3d, which guarantees a manifold (watertight) result.  The faces are
the manipulator's own (``manipulator.faces``: circles of any radii, ellipses,
profiles): each is its depth curve ``h(y)`` in the joint plane, sampled densely
(``y = w sin(s)``, uniform in ``s``, so the steep ends of a circle or an
ellipse get the most points; beyond the half-width ``w`` the face's shoulder,
a constant depth), closed into a polygon and extruded along the rolling axis.  STL files are in millimetres, in the disk's own frame:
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
    for k, side in ((i, 1), (i + 1, 0)):  # bottom face (joint i's upper) and top face (joint i+1's lower)
        if 1 <= k <= m.n_joints:
            rel = math.fmod(m.joint_orientations[k - 1] - ref, math.pi) % math.pi  # faces are symmetric: mod pi
            faces.append((m.faces[k - 1][side], round(rel, 9)))
        else:
            faces.append(None)
    holes = tuple((round(a, 9), round(d, 12)) for a, d in _holes(m, i))
    return (round(float(m.disk_lengths[i]), 12), round(float(m.disk_radii[i]), 12), tuple(faces), holes)


def _face_outline(face, reach, points):
    """Points ``(y, h(y))`` of a face across ``-reach <= y <= reach`` (m), ``(P, 2)``, increasing ``y``.

    ``y = w sin(s)`` with ``s`` uniform on ``[-pi/2, pi/2]`` (``w`` the half-width, or ``reach`` if smaller),
    then, where the face ends inside ``reach``, its shoulder out to ``+-reach`` at the edge depth.
    """
    w = min(float(face.half_width), reach)
    y = w * np.sin(np.linspace(-np.pi / 2, np.pi / 2, points))
    if w < reach:
        y = np.concatenate([[-reach], y, [reach]])
    return np.stack([y, face.depth(y)], axis=-1)


def _face_cut(face, theta, top, L, reach, big, points):
    """The solid on the disk's side of one face (a ``Manifold``, m, in the disk's own frame).

    ``top``: everything below the top face ``z = L - h(y)``; else everything above the bottom face
    ``z = h(y)``; ``y`` is the lateral offset along ``(-sin theta, cos theta, 0)``, the face extruded along
    the rolling axis ``(cos theta, sin theta, 0)`` over ``[-big, big]``.
    """
    from manifold3d import CrossSection, Manifold

    yh = _face_outline(face, reach, points)
    if top:  # counter-clockwise in (y, z): along z = -big left to right, back along z = L - h right to left
        pts = np.concatenate([[[-reach, -big], [reach, -big]], np.stack([yh[:, 0], L - yh[:, 1]], -1)[::-1]])
    else:  # boundary at z = h from left to right, then up to L + big
        pts = np.concatenate([np.stack([yh[:, 0], yh[:, 1]], -1), [[reach, L + big], [-reach, L + big]]])
    section = CrossSection([pts.tolist()])
    prism = Manifold.extrude(section, 2 * big).translate((0.0, 0.0, -big))
    c, s = math.cos(theta), math.sin(theta)
    # (Y, Z, X) of the prism -> lateral v = (-s, c, 0), the disk axis e_z, the rolling axis u = (c, s, 0)
    return prism.transform([[-s, 0.0, c, 0.0], [c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0]])


def _cylinder(height, radius, segments):
    """``Manifold.cylinder`` with ``segments`` around: manifold3d >= 4 names the count ``quality``, earlier
    versions ``circular_segments``."""
    from manifold3d import Manifold

    try:
        return Manifold.cylinder(height, radius, quality=segments)
    except TypeError:
        return Manifold.cylinder(height, radius, circular_segments=segments)


def distinct_disks(manipulator) -> list[list[int]]:
    """Groups of disk indices that are the same part (same shape in their own frames)."""
    m = load(manipulator)
    groups: dict = {}
    for i in range(m.n_disks):
        groups.setdefault(_signature(m, i), []).append(i)
    return list(groups.values())


def disk_solid(manipulator, i: int, hole_diameter: float, segments: int = 128):
    """Disk ``i`` as a ``manifold3d.Manifold`` in metres, in its own frame (see the module notes)."""
    m = load(manipulator)
    L, c = float(m.disk_lengths[i]), float(m.disk_radii[i])
    t, where = m.rim_clearance(i)
    if t <= 0:
        raise GeometryError(f"disks[{i}]: its curved faces cross {where} (length {L * 1e3:g} mm, "
                            f"{-t * 1e3:.3g} mm too short): it cannot be made as a solid disk")
    ref = _reference_angle(m, i)
    reach = 1.25 * c
    deepest = max([float(m.faces[k - 1][side].depth(reach)) for k, side in ((i, 1), (i + 1, 0))
                   if 1 <= k <= m.n_joints] + [0.0])
    big = 4 * (c + L + deepest)
    body = _cylinder(L, c, segments)
    for k, side in ((i + 1, 0), (i, 1)):  # top face: joint i+1's lower face; bottom face: joint i's upper
        if not 1 <= k <= m.n_joints:
            continue
        body = body ^ _face_cut(m.faces[k - 1][side], m.joint_orientations[k - 1] - ref, side == 0, L, reach,
                                big, 4 * segments + 1)
    hr = hole_diameter / 2
    for a, d in _holes(m, i):
        if d + hr >= c:
            raise GeometryError(f"disks[{i}]: a {hole_diameter * 1e3:g} mm hole at offset {d * 1e3:g} mm breaks "
                                f"through the rim (radius {c * 1e3:g} mm)")
        hole = _cylinder(L + 2 * big, hr, 48).translate(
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
