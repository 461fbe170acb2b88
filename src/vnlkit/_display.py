"""Rich display in notebooks: HTML for a manipulator (its geometry and a side view) and for a result.

Jupyter calls ``_repr_html_`` on the last value of a cell; vnlkit's classes delegate to the functions
here.  Plain HTML and an inline SVG drawn from the geometry itself: no plotting library is needed.
"""

from __future__ import annotations

import html
import math

import numpy as np

__all__ = ["manipulator_html", "result_html"]

_STYLE = ("<style>.vnl table{border-collapse:collapse;font-size:12px;margin:2px 0}"
          ".vnl td,.vnl th{border:1px solid #ccc;padding:1px 6px;text-align:right}"
          ".vnl th{background:#f3f3f3}.vnl caption{text-align:left;font-weight:bold}</style>")


def _table(caption, header, rows) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in r) + "</tr>" for r in rows)
    return f"<table><caption>{html.escape(caption)}</caption><tr>{head}</tr>{body}</table>"


def _g(x, digits=4) -> str:
    """A number for display: no ``-0``."""
    v = float(x)
    if not math.isfinite(v):
        return str(v)
    s = f"{v:.{digits}g}"
    return "0" if s in ("-0", "-0.0") else s


def _side_view_svg(m, width=160) -> str:
    """The straight manipulator seen along the world y axis (x across, z up), faces drawn as they are."""
    L = m.disk_lengths
    c = m.disk_radii
    height = float(L.sum())
    scale = (width - 10) / max(2 * c.max(), 1e-9)
    scale = min(scale, 400 / height)
    w = 2 * c.max() * scale + 10
    h = height * scale + 10
    th = m.joint_orientations
    z0 = 0.0
    polys = []
    for i in range(m.n_disks):
        x = np.linspace(-c[i], c[i], 41)
        bottom = np.zeros_like(x)
        top = np.full_like(x, L[i])
        if i >= 1:  # bottom face: joint i's upper face, depth at lateral offset y = -sin(theta) x
            bottom = m.faces[i - 1][1].depth(-np.sin(th[i - 1]) * x)
        if i < m.n_joints:  # top face: joint i+1's lower face
            top = L[i] - m.faces[i][0].depth(-np.sin(th[i]) * x)
        pts = [(xx, z0 + zz) for xx, zz in zip(x, bottom)] + [(xx, z0 + zz) for xx, zz in zip(x[::-1], top[::-1])]
        path = " ".join(f"{(px + c.max()) * scale + 5:.1f},{h - 5 - pz * scale:.1f}" for px, pz in pts)
        fill = "#d9d9d9" if i else "#a6a6a6"
        polys.append(f'<polygon points="{path}" fill="{fill}" stroke="#555" stroke-width="0.6"/>')
        z0 += L[i]
    lines = []
    for j in range(m.n_tendons):
        x = m.tendon_offsets[j] * math.cos(m.tendon_angles[j])
        ztop = float(L[: m.tendon_end_disks[j] + 1].sum())
        X = (x + c.max()) * scale + 5
        lines.append(f'<line x1="{X:.1f}" y1="{h - 5:.1f}" x2="{X:.1f}" y2="{h - 5 - ztop * scale:.1f}" '
                     f'stroke="#1f77b4" stroke-width="0.8" stroke-dasharray="2,1"/>')
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0f}" height="{h:.0f}" '
            f'viewBox="0 0 {w:.0f} {h:.0f}">{"".join(polys)}{"".join(lines)}</svg>')


def manipulator_html(m) -> str:
    """HTML for a :class:`~vnlkit.Manipulator`: counts, disks, joints (faces), tendons, and a side view."""
    name = html.escape(m.name or "manipulator")
    head = (f"<b>{name}</b>: {m.n_disks} disks, {m.n_joints} joints, {m.n_tendons} tendons; straight length "
            f"{_g(m.straight_length * 1e3, 6)} mm; mass {_g(m.masses.sum() * 1e3)} g")
    disks = _table("disks", ["disk", "length (mm)", "radius (mm)", "mass (g)"],
                   [[i, _g(L * 1e3), _g(c * 1e3), _g(w * 1e3)]
                    for i, (L, c, w) in enumerate(zip(m.disk_lengths, m.disk_radii, m.masses))])

    def faces(k):
        js = m.joint_shapes[k]
        if js.equal_circles:
            return f"circles r {_g(js.lower.radius * 1e3)}"
        return f"{js.lower.describe()} / {js.upper.describe()}"

    joints = _table("joints", ["joint", "theta (deg)", "faces (mm): lower / upper", "range +/- (deg)"],
                    [[k + 1, _g(math.degrees(m.joint_orientations[k])), faces(k),
                      _g(math.degrees(m.contact_range[k]))] for k in range(m.n_joints)])
    tendons = _table("tendons (the order of tensions)", ["tendon", "angle (deg)", "offset (mm)", "knotted on disk"],
                     [[j, _g(math.degrees(m.tendon_angles[j])), _g(m.tendon_offsets[j] * 1e3),
                       int(m.tendon_end_disks[j])] for j in range(m.n_tendons)])
    return (f'<div class="vnl">{_STYLE}<div>{head}</div><div style="display:flex;gap:12px;align-items:flex-start">'
            f"<div>{_side_view_svg(m)}</div><div>{disks}</div><div>{joints}{tendons}</div></div></div>")


def result_html(res, max_rows: int = 5) -> str:
    """HTML for an :class:`~vnlkit.Equilibrium`: per row the status, joint angles (deg) and tip position (mm)."""
    from ._tensions import STATUS_MESSAGES

    m = res.manipulator
    status = np.atleast_1d(res.status)
    phi = np.degrees(np.reshape(res.joint_angles, (-1, m.n_joints)))
    tip = np.reshape(res.tip_pose, (-1, 4, 4))[:, :3, 3] * 1e3
    shape = np.shape(res.status)
    n_ok = int(np.count_nonzero(status == 0))
    head = (f"<b>{html.escape(m.name or 'manipulator')}</b>: {html.escape(res.method)} solve, "
            + (f"batch {shape}, {n_ok} of {status.size} rows valid" if shape else
               ("valid" if n_ok else f"invalid: {html.escape(STATUS_MESSAGES.get(int(status[0]), ''))}")))
    rows = []
    for b in range(min(max_rows, status.size)):
        rows.append([b if shape else "", STATUS_MESSAGES.get(int(status[b]), str(status[b])),
                     *(_g(v) for v in phi[b]), *(_g(v, 6) for v in tip[b])])
    header = ["row" if shape else "", "status", *(f"phi{k + 1} (deg)" for k in range(m.n_joints)),
              "tip x (mm)", "tip y (mm)", "tip z (mm)"]
    more = f"<div>... {status.size - max_rows} more rows</div>" if status.size > max_rows else ""
    return f'<div class="vnl">{_STYLE}<div>{head}</div>{_table("equilibrium", header, rows)}{more}</div>'
