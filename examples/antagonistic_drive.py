"""Antagonistic drive: a tendon pair pulled in and paid out by the same displacement, on circular faces.

paper-1 (9 equal joints, circles r = 6 mm, two tendons at y = +-3.5 mm across every joint) with elastic
tendons (docs/model.md, section 7) driven the way a single pulley drives a pair: tendon a pulled in by d,
tendon b paid out by d (delta_a = -delta_b = d).  With a conserved pair length the two tensions would stay at
their sum 2 T0; on circular faces the pair's length grows with the bend (Kim et al. 2014:
4 r cos(psi) (1 - cos(phi/2)) per joint), so the pair is stretched and both tensions rise -- by k times the
pair length change, which for a steel cable is tens of newtons.  This script

(a) drives the pair from straight to a 180 deg tip bend (`vnlkit.solve_displacements`) for three tendon
    stiffnesses (a spring tensioner, 0.2 N/mm; a polymer line, 2 N/mm; a 0.3 mm steel cable 1.4 m long from
    remote actuators, E A / L = 10 N/mm) at a pretension of 1 N, and prints the displacement that bends it
    180 deg, the tensions there and how far their sum exceeds 2 T0;
(b) finds, for each stiffness, the smallest pretension that keeps the paid-out tendon at >= 0.2 N at every
    bend from 0 to 180 deg (both tendons taut, with a margin), and the pulling tendon's tension at 180 deg
    with that pretension;
(c) saves a figure (tensions against the bend; the antagonist's lowest tension against the pretension).

Run:  python examples/antagonistic_drive.py [FIGURE.png]   (default: antagonistic-drive.png in the current
directory; the README's figure is ``python examples/antagonistic_drive.py docs/antagonistic-drive.png``).
"""

import sys

import numpy as np
from scipy.optimize import brentq, minimize_scalar, newton

import vnlkit
from vnlkit._atomic import atomic_path

BASE = vnlkit.load("paper-1")
STIFFNESS = {"spring tensioner": 0.2e3, "polymer line": 2e3, "steel cable": 10e3}  # N/m (0.2, 2, 10 N/mm)
T0_SHOW = 1.0  # N, the pretension of part (a)
T_MIN = 0.2  # N, the least tension either tendon may carry anywhere in the range
RANGE = np.radians(180.0)  # rad, the tip bend the design must reach (20 deg per joint)


def design(k, T0):
    return BASE.replace(tendon_stiffnesses=[k, k], tendon_pretensions=[T0, T0])


def drive(m, d):
    """The equilibrium with tendon 0 pulled in by d and tendon 1 paid out by d (m, any shape)."""
    d = np.asarray(d, float)
    return vnlkit.solve_displacements(m, np.stack([d, -d], axis=-1))


def bend(res):
    """The tip bend, rad (positive: towards tendon 0; pulling it in makes every joint angle negative)."""
    return -np.sum(res.joint_angles, axis=-1)


def d_for_bend(m, target, xtol=1e-12):
    """The displacement that bends the tip by ``target`` (rad): bracketed on a batch, then a root of the bend."""
    hi = 4e-3
    while bend(drive(m, hi)) < target:
        hi *= 2
    d = np.linspace(0.0, hi, 17)
    i = int(np.searchsorted(bend(drive(m, d)), target))  # the bend grows with d
    return brentq(lambda x: bend(drive(m, x)) - target, d[i - 1], d[i], xtol=xtol, rtol=1e-12)


def lowest_antagonist(m, grid=121):
    """The paid-out tendon's lowest tension over bends 0..RANGE, N: a grid, then refined around its minimum."""
    d_end = d_for_bend(m, RANGE, xtol=1e-9)  # the end of the range to 1 nm (its minimum lies inside)
    d = np.linspace(0.0, d_end, grid)
    Tb = drive(m, d).tensions[:, 1]
    i = int(np.argmin(Tb))  # at a grid end too: the dip of a stiff pair can lie inside the first step
    lo, hi = d[max(i - 1, 0)], d[min(i + 1, grid - 1)]
    fit = minimize_scalar(lambda x: drive(m, x).tensions[1], bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-8})
    return float(min(fit.fun, Tb[i]))


# ---------------------------------------------------------------------------------------------- (a)
m = design(1e3, T0_SHOW)
end = drive(m, d_for_bend(m, RANGE))
pair = float(end.tendon_length_changes.sum())
print(f"paper-1, tendons at +-{BASE.tendon_offsets[0] * 1e3:g} mm, joints r {BASE.curve_radii[0] * 1e3:g} mm; "
      f"tip bend range 0..{np.degrees(RANGE):g} deg")
print(f"pair length change at {np.degrees(RANGE):g} deg ({np.degrees(RANGE) / BASE.n_joints:g} deg per joint) (mm): "
      f"{pair * 1e3:.6f}")
curves = {}
for name, k in STIFFNESS.items():
    m = design(k, T0_SHOW)
    d_end = d_for_bend(m, RANGE)
    res = drive(m, d_end)
    Ta, Tb = res.tensions
    print(f"{name} (k {k * 1e-3:g} N/mm), T0 {T0_SHOW:g} N: {np.degrees(RANGE):g} deg at d (mm) {d_end * 1e3:.6f}; "
          f"tensions (N) {Ta:.6f}, {Tb:.6f}; sum - 2 T0 (N) {Ta + Tb - 2 * T0_SHOW:.6f}")
    d = np.linspace(0.0, d_end, 121)
    r = drive(m, d)
    curves[name] = (np.degrees(bend(r)), r.tensions)
assert all(np.all(r[1] > 0) for r in curves.values())

# ---------------------------------------------------------------------------------------------- (b)
needed = {}
for name, k in STIFFNESS.items():
    # the lowest tension is at most T0 (it is T0 when straight) and grows with T0 at a slope near 1: secant steps
    T0 = newton(lambda T0: lowest_antagonist(design(k, T0)) - T_MIN, T_MIN, x1=1.02 * T_MIN, tol=1e-9)
    m = design(k, T0)
    Ta = float(drive(m, d_for_bend(m, RANGE)).tensions[0])
    needed[name] = T0
    print(f"pretension for >= {T_MIN:g} N over 0..{np.degrees(RANGE):g} deg, {name} (k {k * 1e-3:g} N/mm) (N): "
          f"{T0:.6f}; pulling tendon at {np.degrees(RANGE):g} deg (N): {Ta:.6f}")

# ---------------------------------------------------------------------------------------------- figure
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "antagonistic-drive.png"
fig, (ax, bx) = plt.subplots(1, 2, figsize=(12.5, 5.2))
colors = dict(zip(STIFFNESS, ["C0", "C1", "C3"]))
for name, (deg, T) in curves.items():
    ax.plot(deg, T[:, 0], color=colors[name], lw=2, label=f"{name}, k {STIFFNESS[name] * 1e-3:g} N/mm: pulled in")
    ax.plot(deg, T[:, 1], color=colors[name], lw=2, ls="--", label="... paid out")
ax.axhline(T0_SHOW, color="0.3", ls=":", lw=1.2)
ax.text(178, T0_SHOW * 0.9, f"pretension {T0_SHOW:g} N (a conserved pair length: the sum stays 2 T0)",
        fontsize=8, va="top", ha="right")
ax.set_yscale("log")
ax.set_xlim(0, np.degrees(RANGE))
ax.set_xlabel("tip bend (deg), delta_a = -delta_b = d")
ax.set_ylabel("tendon tension (N)")
ax.set_title(f"paper-1, pretension {T0_SHOW:g} N: the pair is stretched as it bends")
ax.grid(alpha=0.3, which="both")
ax.legend(fontsize=8, loc="upper left")

for name, k in STIFFNESS.items():
    m = design(k, needed[name])
    r = drive(m, np.linspace(0.0, d_for_bend(m, RANGE), 121))
    bx.plot(np.degrees(bend(r)), r.tensions[:, 1], color=colors[name], lw=2,
            label=f"{name}: T0 = {needed[name]:.4f} N")
bx.axhline(T_MIN, color="0.3", ls=":", lw=1.2)
bx.text(178, T_MIN * 0.97, f"{T_MIN:g} N: the least tension allowed", fontsize=8, va="top", ha="right")
bx.set_xlabel("tip bend (deg)")
bx.set_ylabel("paid-out tendon's tension (N)")
bx.set_title(f"At the least pretension that keeps it >= {T_MIN:g} N over the range")
bx.set_xlim(0, np.degrees(RANGE))
bx.set_yscale("log")
bx.set_ylim(0.8 * T_MIN, None)
bx.grid(alpha=0.3)
bx.legend(fontsize=8, loc="upper left")
fig.tight_layout()
with atomic_path(out) as tmp:
    fig.savefig(tmp, dpi=110)
print(f"wrote {out}")
