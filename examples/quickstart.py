"""Quickstart: load a paper manipulator, solve one state and a batch, read the results (SI units)."""

import numpy as np

import vnlkit

m = vnlkit.load("paper-4")  # or a TOML file path
print(m)

# one state: tensions in N, in the file's tendon order
res = vnlkit.solve(m, [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
print("joint angles (deg):", np.round(np.degrees(res.joint_angles), 3))
print("tip position (mm):", np.round(res.tip_pose[:3, 3] * 1e3, 3))
print("contact force at joint 1 (N, disk 1's paper frame):", np.round(res.contact_forces[0], 4))

# a batch: tensions (..., n_tendons) -> angles (..., n_joints), poses (..., 4, 4)
rng = np.random.default_rng(0)
T = rng.uniform(0.5, 3.0, (1000, m.n_tendons))
batch = vnlkit.solve(m, T)
print("batch:", batch.joint_angles.shape, batch.tip_pose.shape, "all valid:", bool(batch.valid.all()))

# the same answer from the paper's tip-to-base recursion
rec = vnlkit.solve(m, T, method="recursion")
print("closed form vs recursion, max |diff| (rad):", float(np.abs(rec.joint_angles - batch.joint_angles).max()))

# gravity and a tip force couple the joints: Newton with continuation
loaded = vnlkit.solve(m, [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5],
                      loads=vnlkit.Loads(gravity=(0, 0, -9.81), tip_force=(0.0, 0.05, 0.0)))
print("loaded: converged", bool(loaded.converged), "after", int(loaded.iterations), "iterations, residual",
      f"{float(loaded.residual):.1e} N m, stable", bool(loaded.stable))
