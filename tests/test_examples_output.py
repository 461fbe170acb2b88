"""Every script under examples/ runs, and the numbers it prints are checked against an independent path.

Each script runs once (a module-level cache); the generic test checks that it exits 0, and one test per
script parses what it printed.  A printed number is compared with the rounding it is printed to
(``np.round(x, 3)`` is within 5e-4 of x) plus a margin of 1e-9 for the reference's own round-off, and the
reference is computed another way than the script computes it (by hand from the geometry arrays, the
numpy path where the script uses the compiled one, the paper's recursion, an eigen-decomposition).
"""

from __future__ import annotations

import functools
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

import vnlkit

EXAMPLES = sorted((pathlib.Path(__file__).parent.parent / "examples").glob("*.py"))
NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?"


@functools.lru_cache(maxsize=None)
def _run(name: str):
    script = next(p for p in EXAMPLES if p.name == name)
    env = dict(os.environ, MPLBACKEND="Agg")
    src = str(pathlib.Path(__file__).parent.parent / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")  # this checkout's vnlkit
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, str(script)], cwd=tmp, env=env, capture_output=True, text=True,
                             timeout=300)
    return out.returncode, out.stdout, out.stderr


def _line(out: str, start: str) -> str:
    hits = [ln for ln in out.splitlines() if ln.strip().startswith(start)]
    assert len(hits) == 1, f"expected one line starting {start!r} in:\n{out}"
    return hits[0]


def _nums(text: str) -> np.ndarray:
    return np.array([float(x) for x in re.findall(NUM, text)])


def _after(out: str, start: str, sep: str = ":") -> np.ndarray:
    return _nums(_line(out, start).split(sep, 1)[1])


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script):
    code, out, err = _run(script.name)
    assert code == 0, err
    assert out.strip(), "an example prints what it computed"


def _closed_form_by_hand(m, T):
    """tan(phi_k/2) = -sum T y / sum T sqrt(r^2 - y^2) over the crossing tendons (docs/model.md section 2)."""
    T = np.asarray(T, float)
    y = np.where(m.crossing, m.tendon_offsets[:, None] * np.sin(m.tendon_angles[:, None] - m.joint_orientations),
                 0.0)
    h = np.where(m.crossing, np.sqrt(m.curve_radii**2 - y**2), 0.0)
    return -2 * np.arctan((T @ y) / (T @ h))


def test_quickstart_prints_the_model():
    code, out, _ = _run("quickstart.py")
    assert code == 0
    m = vnlkit.load("paper-4")
    T = [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]  # the script's tensions (paper-4, Table I case 2)
    assert _line(out, "Manipulator(") == "Manipulator('paper-4', 9 disks, 8 joints, 8 tendons, 108 mm)"
    np.testing.assert_allclose(_after(out, "joint angles (deg)"), np.degrees(_closed_form_by_hand(m, T)),
                               rtol=0, atol=5e-4 + 1e-9)
    ref = vnlkit.solve(m, T, method="recursion")  # the script uses the compiled closed form
    np.testing.assert_allclose(_after(out, "tip position (mm)"), ref.tip_pose[:3, 3] * 1e3, rtol=0, atol=5e-4 + 1e-9)
    np.testing.assert_allclose(_nums(_line(out, "contact force at joint 1").split("):", 1)[1]),
                               ref.contact_forces[0], rtol=0, atol=5e-5 + 1e-9)
    assert _line(out, "batch:") == "batch: (1000, 8) (1000, 4, 4) all valid: True"
    diff = _after(out, "closed form vs recursion")
    assert diff.size == 1 and 0 <= diff[0] < 1e-12  # test_statics.py's agreement bound
    loaded = _line(out, "loaded:")
    it, res = _nums(loaded)[:2]
    assert "converged True" in loaded and "stable True" in loaded
    assert 1 <= it <= 30 and res < 1e-12  # Newton's tolerance (solve_loaded tol=1e-12 N m)


def test_stiffness_and_inverse_prints_the_model():
    code, out, _ = _run("stiffness_and_inverse.py")
    assert code == 0
    m = vnlkit.load("paper-6")
    T = np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])  # the script's tensions (paper-6, Table I case 3)
    # K_kk = 1/2 |sum T (y, sqrt(r^2 - y^2))| at equilibrium (docs/model.md section 4), printed to 5 dp
    K = 0.5 * np.hypot(T @ m.crossing_offsets, T @ m.crossing_heights)
    np.testing.assert_allclose(_after(out, "joint stiffness"), K, rtol=0, atol=5e-6 + 1e-12)
    ratio = _after(out, "compliance of 2T")
    assert abs(ratio[0] - 0.5) < 1e-12  # C is 1/T-homogeneous: exactly a half up to round-off
    # softest direction: the top eigenvector of C's force block, C = J K^-1 J^T from the numpy parts
    phi = _closed_form_by_hand(m, T)
    J = vnlkit.tip_jacobian(m, phi)[:3]
    C = J @ np.diag(1 / K) @ J.T
    w, V = np.linalg.eigh(C)
    soft = _line(out, "softest tip direction")
    v = _nums(soft.split(":", 1)[1])
    np.testing.assert_allclose(np.abs(v[:3]), np.abs(V[:, -1]), rtol=0, atol=5e-4 + 1e-9)
    assert v[3] == pytest.approx(w[-1] * 1e3, abs=0.05 + 1e-9)  # mm/N, one decimal
    # least-norm tensions: >= 0.2 N, and (rounded to 4 dp) they still hold the shape
    T_min = _after(out, "least-norm tensions")
    np.testing.assert_allclose(T_min, vnlkit.tensions_for_angles(m, phi, min_tension=0.2), rtol=0, atol=5e-5 + 1e-9)
    assert T_min.min() == pytest.approx(0.2, abs=5e-5)
    np.testing.assert_allclose(_closed_form_by_hand(m, T_min), phi, rtol=0, atol=1e-3)  # 4-dp rounding of T
    assert 0 <= _after(out, "forward check")[0] < 1e-9  # test_inverse.py's round-trip bound
    tip = _line(out, "tensions for tip")
    T_tip = _nums(tip.split("mm:", 1)[1].split("error")[0])
    err = _nums(tip.split("error (m):", 1)[1])[0]
    assert err < 1e-7  # tensions_for_tip's position_tol
    reached = vnlkit.solve(m, T_tip, kernel="numpy").tip_pose[:3, 3]
    np.testing.assert_allclose(reached, [0.03, -0.03, 0.10], atol=2e-4)  # the 4-dp rounding of T moves it < 0.2 mm
    F = _nums(_line(out, "applied tip force").split("estimated:")[1])
    np.testing.assert_allclose(F, [0.03, -0.02, 0.01], rtol=0, atol=5e-10 + 1e-12)


def test_mujoco_and_dataset_prints_the_model():
    code, out, _ = _run("mujoco_and_dataset.py")
    assert code == 0
    dphi, dtip = _nums(_line(out, "vnlkit vs MuJoCo").split(":", 1)[1])[:2]
    assert dphi < 1e-3 and dtip < 1e-3  # the targets of `vnlkit validate` (deg, mm)
    assert "stable: True" in out
    assert _line(out, "wrote") == "wrote ['paper6.urdf', 'paper6.xml']"
    # 20000 rows in chunks of 5000; tensions in [0.2, 3] N are never slack, negative or non-finite
    assert _line(out, "dataset:") == "dataset: 20000 rows in 4 chunks, 0 flagged invalid"


def test_tip_control_1khz_prints_the_model():
    """The circle's centre from the closed form by hand and numpy kinematics, its last target from the circle's
    formula, and the last tensions' tip (the same independent path) on that target; timing is not checked."""
    code, out, err = _run("tip_control_1khz.py")
    assert code == 0, err
    m = vnlkit.load("paper-6")
    head = _line(out, "circle:")
    cycles, rate, radius_mm = _nums(head.split("about")[0])
    assert (cycles, rate, radius_mm) == (1000, 1000, 8)
    centre = vnlkit.tip_pose(m, _closed_form_by_hand(m, [1.0, 2.0, 3.0, 1.0, 2.0, 1.0, 0.5, 1.0]))[:3, 3]
    np.testing.assert_allclose(_nums(head.split("about")[1].split("mm")[0]), centre * 1e3, rtol=0, atol=5e-7 + 1e-9)
    reached = _nums(_line(out, "reached:"))
    assert reached[:2].tolist() == [1000, 1000] and reached[2] < 1e-7  # tensions_for_tip's position_tol
    t = (cycles - 1) / rate
    last = centre + radius_mm * 1e-3 * np.array([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t), 0.0])
    np.testing.assert_allclose(_after(out, "last target (mm)"), last * 1e3, rtol=0, atol=5e-10 + 1e-9)
    T = _after(out, "last tensions (N)")
    assert T.min() >= 0.1 - 5e-10
    tip = vnlkit.tip_pose(m, _closed_form_by_hand(m, T))[:3, 3]
    np.testing.assert_allclose(tip, last, rtol=0, atol=1e-8)  # 9-dp rounding of T moves the tip < 1e-9 m
    warm, cold = _nums(_line(out, "model evaluations"))
    assert warm < cold  # the warm start's claim: fewer model evaluations than from a cold start


def test_antagonistic_drive_prints_the_model():
    """The symmetric drive by hand: every joint of paper-1 bends by beta = bend / 9; the pair's length change is
    Kim et al.'s 9 x 4 r cos(psi) (1 - cos(beta/2)); the tensions' sum is 2 T0 + k P (the law) and their
    difference is fixed by the balance, (Ta - Tb) / (Ta + Tb) = (h / y) tan(beta/2); the displacement follows
    from the law with the tendon's length change from the kinematics.  The least pretension keeping the paid-out
    tendon >= T_MIN is max over the range of T_MIN / (1 - t) - k P / 2 (Tb = (2 T0 + k P)(1 - t) / 2)."""
    code, out, _ = _run("antagonistic_drive.py")
    assert code == 0
    m = vnlkit.load("paper-1")
    r, y, n = m.curve_radii[0], m.tendon_offsets[0], m.n_joints
    h = np.sqrt(r * r - y * y)
    cos_psi = h / r

    def state(beta):  # per-joint bend (rad) -> pair length change P (m), tension split t
        return n * 4 * r * cos_psi * (1 - np.cos(beta / 2)), (h / y) * np.tan(beta / 2)

    beta = np.radians(180.0) / n
    P, t = state(beta)
    np.testing.assert_allclose(_after(out, "pair length change at 180 deg"), P * 1e3, rtol=0, atol=5e-7 + 1e-9)
    dla = vnlkit.tendon_length_changes(m, np.full(n, -beta))[0]
    stiff = {"spring tensioner": 0.2e3, "polymer line": 2e3, "steel cable": 10e3}
    for name, k in stiff.items():
        T0 = 1.0
        line = _line(out, f"{name} (k")
        d, Ta, Tb, extra = _nums(line.split("d (mm)", 1)[1])[[0, 1, 2, -1]]
        S = 2 * T0 + k * P
        np.testing.assert_allclose([Ta, Tb, extra], [S * (1 + t) / 2, S * (1 - t) / 2, k * P], rtol=0,
                                   atol=5e-7 + 1e-9)
        assert d == pytest.approx(((S * (1 + t) / 2 - T0) / k - dla) * 1e3, abs=5e-7 + 1e-9)
        grid = np.linspace(0.0, beta, 200_001)
        Pg, tg = state(grid)
        need = float(np.max(0.2 / (1 - tg) - k * Pg / 2))
        got, peak = _nums(_line(out, f"pretension for >= 0.2 N over 0..180 deg, {name}").split("(N):", 1)[1])[[0, -1]]
        assert got == pytest.approx(need, abs=5e-7 + 1e-8)
        assert peak == pytest.approx((2 * need + k * P) * (1 + t) / 2, abs=5e-7 + 1e-8)
