"""A 1 kHz tip-space loop on paper-6: each cycle a tip target -> tensions (inverse statics) -> forward solve.

The target runs once around a circle of 8 mm radius in one second (1000 cycles at 1 kHz).  Each cycle
`vnlkit.tensions_for_tip` is warm-started from the last cycle's solution (``initial=``), and the forward
solve of its tensions says where the tip went.  The loop reports the worst tip error over the circle and
the time per cycle against the 1 ms budget (the time depends on the machine; the errors do not).
"""

import time

import numpy as np

import vnlkit

m = vnlkit.load("paper-6")
rate_hz, cycles, radius = 1000, 1000, 0.008
center = vnlkit.solve(m, [1.0, 2.0, 3.0, 1.0, 2.0, 1.0, 0.5, 1.0]).tip_pose[:3, 3]  # a bent, reachable pose
t = np.arange(cycles) / rate_hz
targets = center + radius * np.stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t), np.zeros(cycles)], axis=1)

sol = vnlkit.tensions_for_tip(m, targets[0])  # cold start, once, before the loop
vnlkit.solve(m, sol.tensions)  # (loads the compiled kernels before timing)
errors = np.empty(cycles)
cycle_s = np.empty(cycles)
evaluations = np.empty(cycles)
reached = 0
for i, target in enumerate(targets):
    start = time.perf_counter()
    sol = vnlkit.tensions_for_tip(m, target, initial=sol)  # target -> tensions, from the last cycle's
    tip = vnlkit.solve(m, sol.tensions).tip_pose[:3, 3]  # tensions -> forward: where the tip is
    cycle_s[i] = time.perf_counter() - start
    errors[i] = np.linalg.norm(tip - target)
    evaluations[i] = sol.nfev
    reached += sol.reachable

cold = [vnlkit.tensions_for_tip(m, target).nfev for target in targets[::100]]
print(f"circle: {cycles} targets at {rate_hz} Hz, radius {radius * 1e3:g} mm about "
      f"{np.round(center * 1e3, 6).tolist()} mm (in the x-y plane)")
print(f"reached: {reached} of {cycles}; worst tip error (m): {errors.max():.3e}")
print("last tensions (N):", np.round(sol.tensions, 9).tolist())
print("last target (mm):", np.round(targets[-1] * 1e3, 9).tolist())
print(f"model evaluations per inverse: warm {evaluations.mean():.1f} on average, cold {np.mean(cold):.1f}")
print(f"time per cycle (us): median {np.median(cycle_s) * 1e6:.0f}, p99 {np.percentile(cycle_s, 99) * 1e6:.0f}, "
      f"worst {cycle_s.max() * 1e6:.0f}; over the 1 kHz budget (1000 us): {int((cycle_s > 1e-3).sum())} of {cycles} "
      f"cycles (on a shared machine, mostly the process waiting for a core)")
