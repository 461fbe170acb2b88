"""Cross-check one loaded state against MuJoCo, export the model, and write a small dataset."""

import tempfile
from pathlib import Path

import numpy as np

import vnlkit
from vnlkit import sim, sweep

m = vnlkit.load("paper-6")
T = [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]
loads = vnlkit.Loads(gravity=(0, 0, -9.81), tip_force=(0.02, -0.01, 0.0))

dphi, dtip, ours, theirs = sim.validate_against_mujoco(m, T, loads)
print(f"vnlkit vs MuJoCo (static): {np.degrees(dphi):.2e} deg, {dtip * 1e3:.2e} mm; stable: {bool(ours.stable)}")

out = Path(tempfile.mkdtemp())
sim.export_mjcf(m, out / "paper6.xml", loads)
sim.export_urdf(m, out / "paper6.urdf")
print("wrote", sorted(p.name for p in out.iterdir()))

spec = sweep.random_spec(20_000, 0.2, 3.0, chunk=5_000, seed=1)
info = sweep.sweep(m, spec, out / "data.parquet", progress=False)
print(f"dataset: {info['rows']} rows in {info['chunks']} chunks, {info['invalid_rows']} flagged invalid")
