"""Stiffness set by tension, inverse statics, and tip-force estimation on paper-6."""

import numpy as np

import vnlkit

m = vnlkit.load("paper-6")
T = np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])

# stiffness: the Hessian of the potential; scaling every tension by s keeps the shape, divides compliance by s
K = vnlkit.joint_stiffness(m, T)
C = vnlkit.tip_compliance(m, T)
C2 = vnlkit.tip_compliance(m, 2 * T)
print("joint stiffness (N m/rad):", np.round(np.diag(K), 5))
print("compliance of 2T / compliance of T:", float(np.abs(C2).max() / np.abs(C).max()))
d = vnlkit.compliance_directions(C)
print("softest tip direction:", np.round(d.softest, 3), f"{d.compliances[-1] * 1e3:.1f} mm/N")

# inverse statics: tensions (each >= 0.2 N, least norm) that hold a wanted shape
phi = vnlkit.solve(m, T).joint_angles
T_min = vnlkit.tensions_for_angles(m, phi, min_tension=0.2)
print("least-norm tensions for the same shape:", np.round(T_min, 4))
print("  forward check, max |angle error| (rad):", float(np.abs(vnlkit.solve(m, T_min).joint_angles - phi).max()))

# ... or a tip position
sol = vnlkit.tensions_for_tip(m, [0.03, -0.03, 0.10], min_tension=0.1)
print("tensions for tip (30, -30, 100) mm:", np.round(sol.tensions, 4), "error (m):", sol.position_error)

# tip-force estimation: the shape under a known tip force, then the force back from the shape
F = np.array([0.03, -0.02, 0.01])
shape = vnlkit.solve(m, T, loads=vnlkit.Loads(tip_force=F)).joint_angles
est = vnlkit.estimate_tip_force(m, T, shape, moment=False)
print("applied tip force (N):", F, "estimated:", np.round(est.force, 9))
