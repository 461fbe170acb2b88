"""Antagonistic pairs: a pair's total length change against the bend, and rolling faces that keep it constant.

Two tendons at lateral offsets +y and -y cross one joint.  Bending the joint by phi changes their spans by
dl(+y) + dl(-y): with the paper's circles that sum grows with the bend (Kim et al. 2014:
4 r cos(psi) (1 - cos(phi/2)), sin psi = y / r), so a pair driven by equal and opposite displacements goes
slack or over-tensions.  This script

(a) prints the pair length change over -30..30 deg for circles (r = 6 mm, y = 3.5 mm), unequal circles and
    ellipses;
(b) finds, with scipy.optimize.least_squares, a convex face given by 7 points that keeps it under BOUND over
    +-30 deg (the same face as lower and upper), and a lower face that does the same against the paper's
    r = 6 mm upper face -- each on a disk of radius 5 mm, covering the rim, at most 3 mm deep there;
(c) prints the achieved maximum |change| of every face, the optimised points (mm) and a check of the design
    by an independent path (the tendon lengths of a one-joint manipulator built with the face);
(d) saves a figure (length change against bend; the faces themselves, in mm).

Run:  python examples/antagonistic_pair.py [FIGURE.png]   (default: pair-length.png in the current
directory; the README's figure is ``python examples/antagonistic_pair.py docs/pair-length.png``).
"""

import sys

import numpy as np
from scipy.optimize import least_squares

import vnlkit
from vnlkit import Circle, Ellipse, JointShape, Profile, pair_length_change
from vnlkit._atomic import atomic_path

Y = 3.5e-3  # m, lateral offset of the two tendons
DISK = 5e-3  # m, disk radius: the faces must cover it
RIM_MAX = 3e-3  # m, largest allowed depth of a face at the disk rim
PHI_MAX = np.radians(30.0)
BOUND = {"same": 1e-6, "lower": 2.5e-6}  # m, the stated bounds on max |pair length change| over +-30 deg
FINE = np.linspace(-PHI_MAX, PHI_MAX, 241)  # 0.25 deg steps: where every face is judged
FIT = np.linspace(PHI_MAX / 8, PHI_MAX, 8)  # where the optimiser looks (the change is even in phi)
KNOTS = {"same": np.array([0.0, 0.3, 0.6, 1.2, 2.2, 3.5, 5.0]) * 1e-3,  # y of the profile points, m
         "lower": np.array([0.0, 0.2, 0.4, 0.6, 1.5, 2.5, 3.5, 5.0]) * 1e-3}


def profile(u, knots):
    """A convex profile through ``knots``: secant slopes ``cumsum(exp(u))`` increase by construction."""
    slopes = np.cumsum(np.exp(u))
    depths = np.concatenate([[0.0], np.cumsum(slopes * np.diff(knots))])
    return Profile(tuple(zip(knots.tolist(), depths.tolist())))


def design(knots, upper=None):
    """Least squares on the pair length change at FIT (um), with a penalty holding the rim depth <= 2.95 mm."""

    def residuals(u):
        face = profile(u, knots)
        dl = pair_length_change(face, upper or face, Y, FIT) / 1e-6
        rim = float(face.depth(DISK))
        return np.append(dl, max(0.0, rim - (RIM_MAX - 0.05e-3)) / 1e-6)  # 1 per um over 2.95 mm

    # start: secant slopes 0.1, 0.2, 0.3, ... (a shallow convex face); increments kept in [0.02, 3]
    u0 = np.log(np.full(knots.size - 1, 0.1))
    fit = least_squares(residuals, u0, bounds=(np.log(0.02), np.log(3.0)), diff_step=1e-6)
    return profile(fit.x, knots)


def check_face(face, upper):
    """The design rules: convex (h'' >= 0), covers the disk rim, <= 3 mm deep there, rolls +-30 deg on the disk."""
    y = np.linspace(0.0, face.half_width, 2001)[:-1]
    _, _, h2, _ = face.eval(y)
    return {"convex": bool(h2.min() >= 0), "covers rim": face.points[-1][0] >= DISK,
            "rim depth (mm)": float(face.depth(DISK)) * 1e3,
            "joint range (deg)": float(np.degrees(JointShape(face, upper).range(DISK, DISK)))}


def by_tendon_lengths(lower, upper, phi):
    """The pair length change from vnlkit.tendon_lengths of a one-joint manipulator (an independent path)."""
    m = vnlkit.Manipulator(disk_lengths=[0.01, 0.01], disk_radii=[DISK, DISK], joint_orientations=[0.0],
                           curve_radii=None, faces=[(lower, upper)], tendon_angles=[np.pi / 2, -np.pi / 2],
                           tendon_offsets=[Y, Y], tendon_end_disks=[1, 1])
    lengths = vnlkit.tendon_lengths(m, np.asarray(phi)[:, None]).sum(axis=-1)
    return lengths - vnlkit.tendon_lengths(m, [0.0]).sum()


faces = {
    "circles r 6 / r 6 (paper, Kim et al. 2014)": (Circle(6e-3), Circle(6e-3)),
    "circles r 8 / r 4 (unequal)": (Circle(8e-3), Circle(4e-3)),
    "ellipses 6 x 4 / 6 x 4 (flat)": (Ellipse(6e-3, 4e-3), Ellipse(6e-3, 4e-3)),
    "ellipses 5.5 x 6 / 5.5 x 6 (tall)": (Ellipse(5.5e-3, 6e-3), Ellipse(5.5e-3, 6e-3)),
}
same = design(KNOTS["same"])
faces["optimised, same face both sides"] = (same, same)
lower = design(KNOTS["lower"], upper=Circle(6e-3))
faces["optimised lower / circle r 6 upper"] = (lower, Circle(6e-3))

print(f"pair length change over -30..30 deg, tendons at y = +-{Y * 1e3:g} mm, disk radius {DISK * 1e3:g} mm")
dl = {name: pair_length_change(lo, up, Y, FINE) for name, (lo, up) in faces.items()}
width = max(map(len, faces)) + 1
for name, d in dl.items():
    print(f"{name + ':':{width}} max |dL| {np.abs(d).max() * 1e6:.6f} um, at +30 deg {d[-1] * 1e6:+.6f} um")
r, psi = 6e-3, np.arcsin(Y / 6e-3)
print(f"Kim et al. closed form at 30 deg, 4 r cos(psi) (1 - cos 15 deg): {4 * r * np.cos(psi) * (1 - np.cos(PHI_MAX / 2)) * 1e6:.6f} um")

for name, key, bound in [("optimised same face", "optimised, same face both sides", BOUND["same"]),
                         ("optimised lower face", "optimised lower / circle r 6 upper", BOUND["lower"])]:
    lo, up = faces[key]
    worst = np.abs(dl[key]).max()
    print(f"{name}: max |dL| {worst * 1e6:.6f} um over +-30 deg (bound {bound * 1e6:g} um: "
          f"{'met' if worst <= bound else 'not met'})")
    print(f"{name} points (mm): {[[float(f'{a * 1e3:.12g}'), float(f'{b * 1e3:.12g}')] for a, b in lo.points]}")
    rules = check_face(lo, up)
    print(f"{name} rules: " + ", ".join(f"{k} {v:.4f}" if isinstance(v, float) else f"{k} {v}"
                                          for k, v in rules.items()))
    gap = np.abs(by_tendon_lengths(lo, up, FINE) - pair_length_change(lo, up, Y, FINE)).max()
    print(f"{name} vs tendon_lengths of a one-joint manipulator, max difference (m): {gap:.3g}")
print(f"same face: apex radius of curvature {same.apex_radius * 1e3:.4f} mm, depth at the holes "
      f"{float(same.depth(Y)) * 1e3:.4f} mm (equal: the holes sit level with the apex's centre of curvature)")

# ---------------------------------------------------------------------------------------------- figure
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "pair-length.png"
colors = dict(zip(faces, ["C0", "C1", "C2", "C3", "C4", "C5"]))
deg = np.degrees(FINE)
fig, (ax, bx) = plt.subplots(1, 2, figsize=(12.5, 5.4), gridspec_kw=dict(width_ratios=[1.1, 1]))
for name, d in dl.items():
    ax.plot(deg, np.abs(d) * 1e6, color=colors[name], lw=2, label=f"{name}: max {np.abs(d).max() * 1e6:.4g} \u00b5m")
for key, color in (("same", "C4"), ("lower", "C5")):
    ax.axhline(BOUND[key] * 1e6, color=color, ls=":", lw=1.2)
ax.text(-29, BOUND["lower"] * 1e6 * 1.25, "bounds of the optimised faces (dotted)", fontsize=8, va="bottom")
ax.set_yscale("log")
ax.set_ylim(1e-3, 3e3)
ax.set_xlabel("joint angle phi (deg)")
ax.set_ylabel("pair length change, |dl(+y) + dl(-y)| (\u00b5m)")
ax.set_title(f"Antagonistic pair at y = +-{Y * 1e3:g} mm across one joint")
ax.set_xlim(-30, 30)
ax.grid(alpha=0.3, which="both")

yy = np.linspace(-DISK, DISK, 801)
for name, (lo, up) in faces.items():
    bx.plot(yy * 1e3, -lo.depth(yy) * 1e3, color=colors[name], lw=2)
    if up is not lo and up != lo:
        bx.plot(yy * 1e3, -up.depth(yy) * 1e3, color=colors[name], lw=1.5, ls="--")
for s in (-1, 1):
    bx.axvline(s * Y * 1e3, color="0.4", ls=":", lw=1)
bx.axhline(-RIM_MAX * 1e3, color="0.6", ls="-.", lw=1)
bx.text(0, -RIM_MAX * 1e3 - 0.15, "3 mm: deepest allowed at the rim", ha="center", va="top", fontsize=8)
bx.text(Y * 1e3, 0.25, "tendon", ha="center", fontsize=8)
bx.text(-Y * 1e3, 0.25, "tendon", ha="center", fontsize=8)
bx.set_aspect("equal")
bx.set_xlim(-DISK * 1e3, DISK * 1e3)
bx.set_ylim(-4.4, 0.6)
bx.set_xlabel("lateral offset y (mm), disk radius 5 mm")
bx.set_ylabel("face depth below its apex, -h(y) (mm)")
bx.set_title("The faces (solid: lower or both, dashed: upper)")
bx.grid(alpha=0.3)
fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=9, frameon=False)
fig.tight_layout(rect=(0, 0.1, 1, 1))
with atomic_path(out) as tmp:
    fig.savefig(tmp, dpi=110)
print(f"wrote {out}")
