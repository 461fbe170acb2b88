"""Figures (optional extra ``viz``): matplotlib is imported only in this module.

:func:`plot_shape` draws every disk with its curved faces, every tendon's path
and the tip frame, with equal axis scaling, in mm; several states overlay.
:func:`reproduce_plots` writes one figure per paper manipulator under its last
Table I case (like the paper's Fig. 6).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _mesh
from ._io import load
from ._statics import solve

__all__ = ["plot_shape", "save_shape", "reproduce_plots"]

_STATE_COLOURS = ["#4C72B0", "#DD8452", "#55A868", "#C44E52", "#8172B3", "#937860"]
_TENDON_COLOURS = ["#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#e377c2", "#7f7f7f"]


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not _has_display():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has_display():
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def plot_shape(manipulator, tensions, loads=None, *, angles: bool = False, labels=None, title=None):
    """Draw the equilibrium shape(s) of a manipulator; returns the matplotlib Figure.

    Parameters
    ----------
    manipulator : Manipulator or str
    tensions : array_like, shape (n_tendons,) or (k, n_tendons)
        N; each row is one state, overlaid in its own colour.
    loads : Loads, optional
    angles : bool
        Add a bar chart of the joint angles (deg) of every state.
    labels : list of str, optional
        Legend entries, one per state.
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
    fig = plt.figure(figsize=(11, 6.5) if angles else (7.5, 7.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d") if angles else fig.add_subplot(projection="3d")
    pts = []
    for s in range(T.shape[0]):
        colour = _STATE_COLOURS[s % len(_STATE_COLOURS)]
        poses = _mesh.disk_apex_poses(m, phi[s])
        for i in range(m.n_disks):
            v, f = _mesh.disk_mesh(m, i, around=36, rings=3)
            w = (v @ poses[i, :3, :3].T + poses[i, :3, 3]) * 1e3
            pts.append(w)
            poly = Poly3DCollection(w[f], facecolor=colour if i else "#999999", edgecolor="none",
                                    alpha=0.35 if T.shape[0] > 1 else 0.55)
            ax.add_collection3d(poly)
        for j, path in enumerate(_mesh.tendon_paths(m, phi[s])):
            p = path * 1e3
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=_TENDON_COLOURS[j % len(_TENDON_COLOURS)], lw=1.2,
                    label=f"tendon {j}" if s == 0 else None)
        tip = res.tip_pose[s]
        o = tip[:3, 3] * 1e3
        size = 0.12 * m.straight_length * 1e3
        for a, c in zip(range(3), ("r", "g", "b")):
            d = tip[:3, a] * size
            ax.quiver(o[0], o[1], o[2], d[0], d[1], d[2], color=c, lw=2, arrow_length_ratio=0.15)
        name = labels[s] if labels else "T = (" + ", ".join(f"{t:g}" for t in T[s]) + ") N"
        ax.plot([o[0]], [o[1]], [o[2]], "o", color=colour, ms=4, label=name)
    allp = np.concatenate([p.reshape(-1, 3) for p in pts])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title(title or f"{m.name or 'manipulator'}: equilibrium shape (tip frame: x red, y green, z blue)",
                 fontsize=9)
    if angles:
        bx = fig.add_subplot(1, 2, 2)
        k = np.arange(1, m.n_joints + 1)
        width = 0.8 / T.shape[0]
        for s in range(T.shape[0]):
            bx.bar(k + (s - (T.shape[0] - 1) / 2) * width, np.degrees(phi[s]), width,
                   color=_STATE_COLOURS[s % len(_STATE_COLOURS)],
                   label=labels[s] if labels else "T = (" + ", ".join(f"{t:g}" for t in T[s]) + ") N")
        bx.axhline(0, color="k", lw=0.6)
        bx.set_xticks(k)
        bx.set_xlabel("joint")
        bx.set_ylabel("joint angle (deg)")
        bx.set_title("joint angles", fontsize=9)
        bx.legend(fontsize=7)
    fig.tight_layout()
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
    """One figure per paper manipulator under its last Table I case: ``DIR/paper-N.png``.

    The figures are staged and land in ``DIR`` together when all are written
    (``DIR`` is created if missing; its parent must exist).
    """
    from ._atomic import staged_dir
    from ._io import builtin_names
    from ._paper import paper_cases

    names = builtin_names()
    with staged_dir(directory) as stage:
        for name in names:
            case = paper_cases(name)[-1]
            save_shape(name, case.tensions, stage / f"{name}.png", angles=True,
                       title=f"{name}, Table I case {case.case}: T = {case.tensions} N")
    return [Path(directory) / f"{name}.png" for name in names]
