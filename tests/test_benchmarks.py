"""The benchmark script runs (quick sizes); timings are reported by it, never asserted in tests."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

BENCH = pathlib.Path(__file__).parent.parent / "benchmarks" / "run.py"


def test_benchmark_script_quick_run():
    out = subprocess.run([sys.executable, str(BENCH), "--quick", "--json"], capture_output=True, text=True,
                         timeout=600, check=True)
    data = json.loads(out.stdout)
    for key in ("batch_per_s", "single_call_s", "scipy_peer_s", "loaded_single_s", "memory_solve_bytes",
                "ratio_vs_scipy_per_config", "faces_batch_per_s", "faces_numpy_per_s", "friction_single_s",
                "friction_batch_per_s", "path_step_s", "displacement_single_s", "displacement_batch_per_s"):
        assert data[key] > 0
    assert data["scipy_peer_max_angle_diff_rad"] < 1e-10  # the peer solves the same equations
    assert data["faces_max_angle_diff_rad"] < 1e-10  # general faces: the kernel against the numpy reference
    assert data["friction_max_angle_diff_rad"] < 1e-12  # the friction branch: kernel against the numpy path
    for key in ("ratio_tip_cold", "ratio_tip_warm", "forward_per_core_cpu_per_s", "numpy_batch_cpu_per_s",
                "numpy_batch_memory_bytes", "stream_peak_bytes"):  # issue 14's rows
        assert data[key] > 0
    assert data["stream_same_results"] is True
