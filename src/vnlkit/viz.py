"""Figures (optional extra ``viz``): matplotlib is imported only in this module.

:func:`plot_shape` draws every disk with its curved faces, every tendon's path
and the tip frame in a 3D view beside its three orthographic projections
(x-z, y-z, x-y), all in mm with equal scaling and tight limits; several states
overlay. :func:`reproduce_plots` writes one figure per paper manipulator with
every Table I case and, where the paper printed them (Table II), its joint
angles as markers.

Style (shared by every vnlkit figure; :func:`style` applies it to other axes):
tendons take a qualitative palette (:data:`TENDON_COLOURS`), states a separate
muted one for their disks and their tip markers (:data:`STATE_COLOURS`), and
the tip frame is drawn in black/grey dashes (x solid black, y dashed dark grey,
z dotted grey) so it clashes with neither. Tendons are drawn over the disks;
disks that collide with a non-adjacent disk are drawn in :data:`WARNING_COLOUR`
with a note. Legends sit outside the data, below the panels.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import _mesh
from ._io import load
from ._feasibility import colliding_disks
from ._solve import solve

__all__ = ["plot_shape", "save_shape", "reproduce_plots", "plot_hysteresis", "save_hysteresis", "style",
           "TENDON_COLOURS", "STATE_COLOURS", "WARNING_COLOUR", "BRANCH_COLOURS"]

#: Tendon colours (ColorBrewer Dark2: saturated, no pure red/green/blue, distinct from the states' disks).
TENDON_COLOURS = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d", "#17becf"]
#: State colours (disk fills, tip markers and joint-angle bars of overlaid states): muted, light.
STATE_COLOURS = ["#8fb3d9", "#c9b38f", "#a8c8a0", "#c4a3c9", "#b0b0b0", "#d9c27a"]
#: Disks colliding with a non-adjacent disk.
WARNING_COLOUR = "#e41a1c"
#: Tip-frame axes x, y, z: (colour, line style).
FRAME_STYLE = [("#000000", "-"), ("#444444", "--"), ("#888888", ":")]
_STATE_LINES = ["-", "--", ":", "-."]
#: Hysteresis branches: loading (tension rising), unloading (falling), the frictionless reference.
BRANCH_COLOURS = {"loading": "#d95f02", "unloading": "#1f78b4", "frictionless": "#555555"}


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not _has_display():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has_display():
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def style(ax, *, xlabel=None, ylabel=None, title=None):
    """Give a 2D axes the look of vnlkit's figures: small type, light grid, no top/right spines."""
    ax.grid(True, color="#e0e0e0", lw=0.6)
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    ax.tick_params(labelsize=7)
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=8)
    if ylabel:
        ax.set_ylabel(ylabel, fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def _hull(points):
    """Convex hull of 2D points (their outline: a display disk is convex), ``(k, 2)``."""
    from scipy.spatial import ConvexHull

    return points[ConvexHull(points).vertices]


_PLANES = [("x-z", (0, 2)), ("y-z", (1, 2)), ("x-y", (0, 1))]


def _state_name(T, s, labels):
    return labels[s] if labels else "T = (" + ", ".join(f"{t:g}" for t in T[s]) + ") N"


def plot_shape(manipulator, tensions, loads=None, *, angles: bool = False, labels=None, title=None,
               reference=None):
    """Draw the equilibrium shape(s) of a manipulator; returns the matplotlib Figure.

    The figure has a 3D view and the x-z, y-z and x-y projections (mm, equal
    aspect), and with ``angles`` a fifth panel of joint angles.

    Parameters
    ----------
    manipulator : Manipulator or str
    tensions : array_like, shape (n_tendons,) or (k, n_tendons)
        N; each row is one state, overlaid: its disks in its own colour, its
        tendons in the tendons' colours with its own line style.
    loads : Loads, optional
    angles : bool
        Add a chart of the joint angles (deg) of every state.
    labels : list of str, optional
        Legend entries, one per state.
    title : str, optional
    reference : dict, optional
        ``{state index: (joint angles in deg, shape (n_joints,), label)}``: values
        to mark on the joint-angle chart beside that state's (e.g. the paper's).
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plt = _plt()
    m = load(manipulator)
    T = np.atleast_2d(np.asarray(tensions, float))
    res = solve(m, T, loads=loads)
    if not res.valid.all():
        bad = res.errors()[0]
        raise ValueError(f"state {bad[0][0]}: {bad[1]}")
    phi = res.joint_angles
    n_states = T.shape[0]
    fig = plt.figure(figsize=(13, 8.6) if angles else (13, 5.6), layout="constrained")
    grid = fig.add_gridspec(2 if angles else 1, 4, width_ratios=(1.25, 1, 1, 1),
                            height_ratios=(1.35, 1) if angles else None)
    ax = fig.add_subplot(grid[0, 0], projection="3d")
    ax.computed_zorder = False  # tendons (zorder 3) over disks (zorder 1), whatever the depth sort says
    proj = [fig.add_subplot(grid[0, 1 + q]) for q in range(3)]
    handles = []
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    pts, notes = [], []
    frame_size = 0.12 * m.straight_length * 1e3
    for s in range(n_states):
        colour = STATE_COLOURS[s % len(STATE_COLOURS)]
        dash = _STATE_LINES[s % len(_STATE_LINES)]
        hit = set(colliding_disks(res, (s,)))
        if hit:
            notes.append(f"{_state_name(T, s, labels) if n_states > 1 else 'this state'}: disks "
                         + ", ".join(map(str, sorted(hit))) + " collide")
        poses = _mesh.disk_apex_poses(m, phi[s])
        for i in range(m.n_disks):
            v, f = _mesh.disk_mesh(m, i, around=36, rings=3)
            w = (v @ poses[i, :3, :3].T + poses[i, :3, 3]) * 1e3
            pts.append(w)
            face = WARNING_COLOUR if i in hit else ("#d0d0d0" if i == 0 else colour)
            ax.add_collection3d(Poly3DCollection(w[f], facecolor=face, edgecolor="none",
                                                 alpha=0.25 if n_states > 1 else 0.35, zorder=1))
            for a, (_name, (p, q)) in zip(proj, _PLANES):
                h = _hull(w[:, [p, q]])
                a.fill(h[:, 0], h[:, 1], facecolor=face, alpha=0.3 if n_states > 1 else 0.45,
                       edgecolor=WARNING_COLOUR if i in hit else "#9a9a9a", lw=0.8 if i in hit else 0.4,
                       zorder=1)
        for j, path in enumerate(_mesh.tendon_paths(m, phi[s])):
            p = path * 1e3
            c = TENDON_COLOURS[j % len(TENDON_COLOURS)]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=c, lw=1.6, ls=dash, zorder=3)
            for a, (_name, (u, w2)) in zip(proj, _PLANES):
                a.plot(p[:, u], p[:, w2], color=c, lw=1.3, ls=dash, zorder=3, gid=f"tendon {j} state {s}")
        tip = res.tip_pose[s]
        o = tip[:3, 3] * 1e3
        for k, (c, ls) in enumerate(FRAME_STYLE):
            e = o + tip[:3, k] * frame_size
            pts.append(np.array([e]))
            ax.plot([o[0], e[0]], [o[1], e[1]], [o[2], e[2]], color=c, ls=ls, lw=1.5, zorder=4)
            for a, (_name, (u, w2)) in zip(proj, _PLANES):
                a.plot([o[u], e[u]], [o[w2], e[w2]], color=c, ls=ls, lw=1.2, zorder=4)
        ax.plot([o[0]], [o[1]], [o[2]], "o", color=colour, mec="k", mew=0.6, ms=5, zorder=5)
        for a, (_name, (u, w2)) in zip(proj, _PLANES):
            a.plot([o[u]], [o[w2]], "o", color=colour, mec="k", mew=0.6, ms=4, zorder=5)
        disk = Patch(facecolor=colour, edgecolor="#9a9a9a", alpha=0.8)
        handles.append(((disk, Line2D([], [], color="#333333", ls=dash, lw=1.2)) if n_states > 1 else disk,
                        _state_name(T, s, labels) + (" (disks; tendon style)" if n_states > 1 else "")))
    lines = [(Line2D([], [], color=TENDON_COLOURS[j % len(TENDON_COLOURS)], lw=1.6), f"tendon {j}")
             for j in range(m.n_tendons)]
    lines += [(Line2D([], [], color=c, ls=ls, lw=1.5), f"tip {x}") for (c, ls), x in zip(FRAME_STYLE, "xyz")]
    if notes:
        handles.append((Patch(facecolor=WARNING_COLOUR, alpha=0.6), "colliding disk"))
    allp = np.concatenate([p.reshape(-1, 3) for p in pts])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.03 * (hi - lo).max()
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])  # tight limits, equal scaling: the box takes the data's proportions
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo)
    ax.tick_params(labelsize=7)
    from matplotlib.ticker import MaxNLocator

    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    for lab, setter in zip("xyz", (ax.set_xlabel, ax.set_ylabel, ax.set_zlabel)):
        setter(f"{lab} (mm)", fontsize=8, labelpad=2)
    ax.set_title("3D view", fontsize=9)
    for a, (name, (u, w2)) in zip(proj, _PLANES):
        a.set_xlim(lo[u], hi[u])
        a.set_ylim(lo[w2], hi[w2])
        a.set_aspect("equal", adjustable="box")
        style(a, xlabel=f"{name[0]} (mm)", ylabel=f"{name[2]} (mm)", title=f"{name} projection")
    if angles:
        bx = fig.add_subplot(grid[1, :])
        k = np.arange(1, m.n_joints + 1)
        width = 0.8 / n_states
        for s in range(n_states):
            x = k + (s - (n_states - 1) / 2) * width
            bx.bar(x, np.degrees(phi[s]), width, color=STATE_COLOURS[s % len(STATE_COLOURS)], edgecolor="#777777",
                   lw=0.5, zorder=2)
            if reference and s in reference:
                ref, lab = np.asarray(reference[s][0], float), reference[s][1]
                bx.plot(x, ref, "D", color="k", mfc="white", mew=1.2, ms=5, zorder=4, gid=f"reference {s}")
                handles.append((Line2D([], [], color="k", marker="D", mfc="white", ls="none"), lab))
        bx.axhline(0, color="k", lw=0.6)
        bx.set_xticks(k)
        bx.set_xlim(0.5, m.n_joints + 0.5)
        style(bx, xlabel="joint", ylabel="joint angle (deg)", title="joint angles (bars: vnlkit)")
    from matplotlib.legend_handler import HandlerTuple

    head = title or f"{m.name or 'manipulator'}: equilibrium shape"
    if notes:
        head += "\nwarning: " + "; ".join(notes) + " (non-adjacent disks overlap)"
    # two compact keys outside the data: the title with tendons and frame above the panels, states below
    for group, ncol, where, name in ((lines, len(lines), "outside upper center", head),
                                     (handles, min(len(handles), 3), "outside lower center", None)):
        leg = fig.legend([h for h, _ in group], [t for _, t in group], loc=where, ncol=ncol, fontsize=7,
                         frameon=False, handlelength=2.4, columnspacing=1.2, title=name, title_fontsize=10,
                         handler_map={tuple: HandlerTuple(ndivide=None)})
        if name and notes:
            leg.get_title().set_color(WARNING_COLOUR)
    return fig


def save_shape(manipulator, tensions, path, loads=None, **options) -> Path:
    """:func:`plot_shape` written to ``path`` (PNG, SVG or PDF by suffix)."""
    path = Path(path)
    if path.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ValueError(f"{path}: the figure's suffix must be .png, .svg or .pdf")
    from ._atomic import atomic_path, check_parent

    check_parent(path)
    fig = plot_shape(manipulator, tensions, loads, **options)
    try:
        with atomic_path(path) as tmp:  # the temporary keeps the suffix, which picks the format
            fig.savefig(tmp, dpi=150)
    finally:
        _plt().close(fig)
    return path


def reproduce_plots(directory) -> list[Path]:
    """One figure per paper manipulator with every Table I case overlaid: ``DIR/paper-N.png``.

    The joint-angle chart shows vnlkit's angles for every case and, where the
    paper printed them (Table II: paper-1..3 under their last case), the
    paper's as markers; the other figures say the paper printed none.
    The figures are staged and land in ``DIR`` together when all are written
    (``DIR`` is created if missing; its parent must exist).
    """
    from ._atomic import staged_dir
    from ._io import builtin_names
    from ._paper import TABLE_II, paper_cases

    names = builtin_names()
    with staged_dir(directory) as stage:
        for name in names:
            cases = paper_cases(name)
            last = len(cases) - 1
            ref = {last: (TABLE_II[name], f"paper, Table II (case {cases[-1].case})")} if name in TABLE_II else None
            note = ("paper's joint angles (Table II) as markers" if ref else
                    "the paper printed no joint angles for this manipulator (Table II covers paper-1..3)")
            save_shape(name, [c.tensions for c in cases], stage / f"{name}.png", angles=True, reference=ref,
                       labels=[f"case {c.case}: T = ({', '.join(f'{t:g}' for t in c.tensions)}) N" for c in cases],
                       title=f"{name}: every Table I case; {note}")
    return [Path(directory) / f"{name}.png" for name in names]


# ------------------------------------------------------------------------------------------- hysteresis
def plot_hysteresis(cycle, *, title=None):
    """Draw a load-unload cycle (:func:`vnlkit.hysteresis_cycle`); returns the matplotlib Figure.

    Left, the tip position (mm; one panel per coordinate that moves) against
    the cycled tendon's actuator tension; right, every joint's angle (deg),
    one small panel per joint.  Every panel has the loading branch (tension
    rising, solid, arrows pointing up the tension), the unloading branch
    (falling, dashed, arrows pointing down), the band between them shaded and
    the frictionless curve at the same tensions (dotted) for reference.

    Parameters
    ----------
    cycle : HysteresisCycle
    title : str, optional
        Default: the manipulator, the tendon, the range, the friction and the dissipation.
    """
    plt = _plt()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    c = cycle
    m = c.manipulator
    n = int(np.count_nonzero(c.loading))
    x = c.tension
    up, down = slice(0, n), slice(n - 1, None)  # the top step belongs to both, so the branches meet
    tip = c.path.tip_pose[:, :3, 3] * 1e3
    tip0 = c.frictionless.tip_pose[:, :3, 3] * 1e3
    phi = np.degrees(c.path.joint_angles)
    phi0 = np.degrees(c.frictionless.joint_angles)
    scale = max(np.ptp(tip), 1e-9)
    moving = [q for q in range(3) if max(np.ptp(tip[:, q]), np.ptp(tip0[:, q])) > 1e-4 * scale] or [2]
    still = [q for q in range(3) if q not in moving]
    nj = m.n_joints
    ncol = int(math.ceil(math.sqrt(nj)))
    nrow = int(math.ceil(nj / ncol))
    fig = plt.figure(figsize=(max(10.0, 4.2 + 2.5 * ncol), max(5.4, 1.95 * max(nrow, len(moving)) + 1.4)), layout="constrained")
    outer = fig.add_gridspec(1, 2, width_ratios=(1.5, ncol * 1.05))
    left = outer[0].subgridspec(len(moving), 1)
    right = outer[1].subgridspec(nrow, ncol)
    col = BRANCH_COLOURS

    def draw(a, y, y0, floor=0.0):
        a.fill_between(x[up], y[up], y[down][::-1], color=col["loading"], alpha=0.12, lw=0, zorder=1)
        a.plot(x[up], y0[up], color=col["frictionless"], ls=":", lw=1.3, zorder=2)
        a.plot(x[up], y[up], color=col["loading"], lw=1.7, zorder=3, gid="loading")
        a.plot(x[down], y[down], color=col["unloading"], lw=1.7, ls="--", zorder=3, gid="unloading")
        for sl, colour in ((up, col["loading"]), (down, col["unloading"])):  # the direction of travel
            xs, ys = x[sl], y[sl]
            i = len(xs) // 2
            if len(xs) > 2 and np.ptp(y) > floor:  # (no arrows on a flat line: a joint that does not move)
                a.annotate("", xy=(xs[i + 1], ys[i + 1]), xytext=(xs[i], ys[i]), zorder=4,
                           arrowprops=dict(arrowstyle="-|>,head_length=0.6,head_width=0.3", color=colour, lw=0,
                                           shrinkA=0, shrinkB=0))
        a.margins(x=0.02)

    T_label = f"tendon {c.tendon} tension (N)"
    for row, q in enumerate(moving):
        a = fig.add_subplot(left[row])
        draw(a, tip[:, q], tip0[:, q])
        still_text = "" if not still else " (" + ", ".join(f"{'xyz'[q]} = {_f0(tip[0, q])} mm" for q in still) \
            + " throughout)"
        style(a, ylabel=f"tip {'xyz'[q]} (mm)", xlabel=T_label if row == len(moving) - 1 else None,
              title="tip position" + still_text if row == 0 else None)
    first = None
    for k in range(nj):
        a = fig.add_subplot(right[k // ncol, k % ncol], sharey=first)  # one angle scale: joints compare
        first = first or a
        draw(a, phi[:, k], phi0[:, k], floor=0.02 * max(np.abs(phi).max(), 1e-12))
        style(a, xlabel=T_label if k // ncol == nrow - 1 or k + ncol >= nj else None,
              ylabel="angle (deg)" if k % ncol == 0 else None, title=f"joint {k + 1}")
        a.title.set_fontsize(8)
    mu = np.unique(c.friction)
    mu_text = f"\u03bc = {mu[0]:g}" if mu.size == 1 else "\u03bc = " + ", ".join(f"{v:g}" for v in c.friction)
    others = np.delete(c.tensions[0], c.tendon)
    fixed = (f"others at {others[0]:g} N" if others.size and np.all(others == others[0]) else
             "others at " + ", ".join(f"{v:g}" for v in others) + " N") if others.size else ""
    band = c.tip_band() * 1e3
    head = title or (f"{m.name or 'manipulator'}: tendon {c.tendon} cycled {x[0]:g} \u2192 {x.max():g} \u2192 {x[-1]:g} N"
                     + (f" ({fixed})" if fixed else "") + f", {mu_text}\n"
                     f"dissipated per cycle {c.dissipation * 1e3:.4g} mJ (actuator net work "
                     f"{c.actuator_work * 1e3:.4g} mJ); widest tip band {band:.3g} mm")
    handles = [Line2D([], [], color=col["loading"], lw=1.7), Line2D([], [], color=col["unloading"], lw=1.7, ls="--"),
               Patch(facecolor=col["loading"], alpha=0.2), Line2D([], [], color=col["frictionless"], ls=":", lw=1.3)]
    labels = ["loading (tension rising)", "unloading (tension falling)", "friction band",
              "frictionless (same tensions)"]
    fig.legend(handles, labels, loc="outside upper center", ncol=4, fontsize=8, frameon=False, title=head,
               title_fontsize=10)
    return fig


def _f0(v):
    return f"{v:.3g}" if abs(v) >= 5e-4 else "0"


def save_hysteresis(cycle, path, **options) -> Path:
    """:func:`plot_hysteresis` written to ``path`` (PNG, SVG or PDF by suffix), atomically."""
    path = Path(path)
    if path.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ValueError(f"{path}: the figure's suffix must be .png, .svg or .pdf")
    from ._atomic import atomic_path, check_parent

    check_parent(path)
    fig = plot_hysteresis(cycle, **options)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=150)
    finally:
        _plt().close(fig)
    return path
