"""The numbers the CLI prints for ``stiffness``, ``inverse`` and ``estimate`` are the API's numbers.

Each command runs in-process (``vnlkit.cli.main``) with ``--json`` and in its readable form; both are
compared with a direct call of the function the command wraps.  Tolerances: JSON carries full doubles,
and the CLI calls the same functions, so the values agree to round-off (1e-12 relative); the readable
form prints a stated number of digits, so it is compared to that rounding.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import vnlkit
from vnlkit import Loads
from vnlkit.cli import main

T6 = [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]  # paper-6, Table I case 3
GRAV = (0.0, 0.0, -9.81)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


def _csv(values):
    return ",".join(repr(float(v)) for v in values)


def _numbers(line):
    return [float(x) for x in re.findall(r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?", line)]


# ---------------------------------------------------------------- stiffness
@pytest.mark.parametrize("loads", [None, Loads(gravity=GRAV, tip_force=(0.02, -0.01, 0.0))], ids=["free", "loaded"])
def test_stiffness_json_is_the_api(capsys, loads):
    argv = ["stiffness", "paper-6", "--tensions", _csv(T6), "--json"]
    if loads is not None:
        argv += ["--gravity", _csv(loads.gravity), "--tip-force", _csv(loads.tip_force)]
    d = json.loads(run(capsys, *argv))
    K = vnlkit.joint_stiffness("paper-6", T6, loads=loads)
    C = vnlkit.tip_compliance("paper-6", T6, loads=loads)
    dirs = vnlkit.compliance_directions(C)
    np.testing.assert_allclose(d["joint_stiffness_Nm_per_rad"], K, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d["tip_compliance"], C, rtol=1e-12, atol=1e-12 * np.abs(C).max())
    np.testing.assert_allclose(d["translational_compliances_m_per_N"], dirs.compliances, rtol=1e-10)
    # directions up to sign (an eigenvector's sign is arbitrary, but the CLI calls the same eigh)
    np.testing.assert_allclose(np.asarray(d["translational_directions"]).T, dirs.directions, atol=1e-10)
    np.testing.assert_allclose(d["softest_direction"], dirs.softest, atol=1e-10)
    np.testing.assert_allclose(d["stiffest_direction"], dirs.stiffest, atol=1e-10)
    assert np.asarray(d["rigid_directions"]).reshape(-1, 3).shape[0] == dirs.rigid.shape[1]
    if loads is None:  # without loads K is diagonal, 1/2 |sum T (y, sqrt(r^2 - y^2))| (docs/model.md section 4)
        m = vnlkit.load("paper-6")
        T = np.asarray(T6)  # crossing_offsets / crossing_heights: y and sqrt(r^2 - y^2), 0 where not crossed
        np.testing.assert_allclose(np.diag(d["joint_stiffness_Nm_per_rad"]),
                                   0.5 * np.hypot(T @ m.crossing_offsets, T @ m.crossing_heights), rtol=1e-13)


def test_stiffness_table_prints_the_api_values(capsys):
    out = run(capsys, "stiffness", "paper-6", "--tensions", _csv(T6))
    K = vnlkit.joint_stiffness("paper-6", T6)
    C = vnlkit.tip_compliance("paper-6", T6)
    diag_line = next(ln for ln in out.splitlines() if "diagonal (joints decouple" in ln)
    np.testing.assert_allclose(_numbers(diag_line.split(":", 1)[1]), np.diag(K), rtol=5e-6)  # %.6g
    rows = [ln for ln in out.splitlines() if ln.startswith("  [") and "e" in ln][:6]
    np.testing.assert_allclose([_numbers(r) for r in rows], C, rtol=5e-5, atol=5e-5 * np.abs(C).max())  # %.4e
    dirs = vnlkit.compliance_directions(C)
    soft = [ln for ln in out.splitlines() if "mm/N" in ln][-1]
    assert _numbers(soft.split("]")[1])[0] == pytest.approx(dirs.compliances[-1] * 1e3, rel=5e-6)  # mm/N, %.6g


# ---------------------------------------------------------------- inverse
def test_inverse_angles_json_and_table(capsys):
    m = vnlkit.load("paper-6")
    phi = vnlkit.solve(m, T6).joint_angles
    argv = ["inverse", "paper-6", "--angles-deg", _csv(np.degrees(phi)), "--min-tension", "0.2"]
    d = json.loads(run(capsys, *argv, "--json"))
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.2)
    np.testing.assert_allclose(d["tensions_N"], T, rtol=1e-9)
    np.testing.assert_allclose(d["joint_angles_deg"], np.degrees(phi), atol=1e-9)
    assert d["max_angle_error_rad"] < 1e-9  # the round trip of test_inverse.py, measured ~1e-15
    np.testing.assert_allclose(d["tip_position_mm"], vnlkit.solve(m, T).tip_pose[:3, 3] * 1e3, atol=1e-9)
    out = run(capsys, *argv)
    np.testing.assert_allclose(_numbers(out.splitlines()[0].split("(N)")[1]), T, rtol=5e-6)  # %.6g
    np.testing.assert_allclose(_numbers(out.splitlines()[1].split(":")[1]), np.degrees(phi), atol=5e-5)  # 4 dp


def test_inverse_angles_with_stiffness_and_loads(capsys):
    m = vnlkit.load("paper-4")
    loads = Loads(gravity=GRAV)
    T0 = np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    phi = vnlkit.solve(m, T0, loads=loads).joint_angles
    k = np.diag(vnlkit.joint_stiffness(m, T0, loads=loads))  # one per joint: a stiffness these angles admit
    d = json.loads(run(capsys, "inverse", "paper-4", "--angles-deg", _csv(np.degrees(phi)), "--stiffness", _csv(k),
                       "--gravity", _csv(GRAV), "--json"))
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.1, stiffness=k, loads=loads)
    np.testing.assert_allclose(d["tensions_N"], T, rtol=1e-9)
    np.testing.assert_allclose(np.diag(vnlkit.joint_stiffness(m, d["tensions_N"], loads=loads)), k, rtol=1e-8)


def test_inverse_tip_json_and_table(capsys):
    target = vnlkit.solve("paper-4", [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]).tip_pose[:3, 3]
    argv = ["inverse", "paper-4", "--tip-mm", _csv(target * 1e3)]
    d = json.loads(run(capsys, *argv, "--json"))
    sol = vnlkit.tensions_for_tip("paper-4", target, min_tension=0.1)
    np.testing.assert_allclose(d["tensions_N"], sol.tensions, rtol=1e-12)
    np.testing.assert_allclose(d["joint_angles_deg"], np.degrees(sol.joint_angles), atol=1e-12)
    np.testing.assert_allclose(d["tip_pose_m"], sol.tip_pose, atol=1e-15)
    assert d["forward_solves"] == sol.nfev and d["reachable"] is sol.reachable is True
    assert d["position_error_mm"] == pytest.approx(sol.position_error * 1e3, rel=1e-12, abs=1e-15)
    out = run(capsys, *argv)
    assert "reachable: True" in out and "warning" not in out
    np.testing.assert_allclose(_numbers(out.splitlines()[2].split(":")[1]), target * 1e3, atol=5e-5)


def test_inverse_unreachable_tip_is_an_error_like_unreachable_angles(capsys):
    """An unreachable tip exits as unreachable angles do: 2, one error line naming the nearest reachable pose."""
    code = main(["inverse", "paper-1", "--tip-mm", "50,50,50"])  # planar: x = 0 always
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("error: the tip target (50, 50, 50) mm is not reachable") and "nearest reachable tip" in err
    sol = vnlkit.tensions_for_tip("paper-1", np.array([0.05, 0.05, 0.05]))
    near = [float(v) for v in err.split("nearest reachable tip position (mm): [")[1].split("]")[0].split(",")]
    np.testing.assert_allclose(near, sol.tip_pose[:3, 3] * 1e3, atol=1e-4)  # printed to 4 decimals
    code = main(["inverse", "paper-1", "--angles-deg=90,90,90,90,90,90,90,90,90"])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and "nearest reachable joint angles" in err


# ---------------------------------------------------------------- estimate
@pytest.mark.parametrize("force_only", [True, False])
def test_estimate_json_is_the_api(capsys, force_only):
    m = vnlkit.load("paper-6")
    F, M = np.array([0.03, -0.02, 0.01]), np.array([0.0005, 0.001, -0.0003])
    applied = Loads(gravity=GRAV, tip_force=F, tip_moment=(0, 0, 0) if force_only else M)
    phi = vnlkit.solve(m, T6, loads=applied, tol=1e-13).joint_angles
    argv = ["estimate", "paper-6", "--tensions", _csv(T6), "--angles-deg", _csv(np.degrees(phi)),
            "--gravity", _csv(GRAV), "--json"] + (["--force-only"] if force_only else [])
    d = json.loads(run(capsys, *argv))
    est = vnlkit.estimate_tip_force(m, T6, phi, moment=not force_only, loads=Loads(gravity=GRAV))
    np.testing.assert_allclose(d["tip_force_N"], est.force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d["covariance"], est.covariance, rtol=1e-9, atol=1e-9 * np.abs(est.covariance).max())
    assert d["residual_Nm"] == pytest.approx(est.residual, rel=1e-6, abs=1e-15)
    # and the estimate is the applied load (paper-6 bends in 3D: the force is fully observable)
    np.testing.assert_allclose(d["tip_force_N"], F, atol=1e-7)
    if force_only:
        assert d["tip_moment_Nm"] is None
    else:
        P = est.observable @ est.observable.T
        np.testing.assert_allclose(P @ np.r_[d["tip_force_N"], d["tip_moment_Nm"]], P @ np.r_[F, M], atol=1e-7)


def test_estimate_table_prints_the_api_values(capsys):
    m = vnlkit.load("paper-6")
    F = np.array([0.03, -0.02, 0.01])
    phi = vnlkit.solve(m, T6, loads=Loads(tip_force=F), tol=1e-13).joint_angles
    out = run(capsys, "estimate", "paper-6", "--tensions", _csv(T6), "--angles-deg", _csv(np.degrees(phi)),
              "--force-only")
    est = vnlkit.estimate_tip_force(m, T6, phi, moment=False)
    np.testing.assert_allclose(_numbers(out.splitlines()[0].split(":")[1]), est.force, rtol=5e-6, atol=1e-12)
    assert "residual" in out.splitlines()[-1]


# ---------------------------------------------------------------- displacement actuation (motor space)
def _elastic_file(tmp_path):
    path = tmp_path / "e.toml"
    path.write_text("[[segments]]\njoints = 4\norientations_deg = [0.0, 90.0]\n[[segments.tendon_sets]]\n"
                    "count = 4\nstiffness_N_per_mm = 2.0\npretension_N = 1.0\n")
    return path


def test_inverse_displacements_json_and_table(tmp_path, capsys):
    path = _elastic_file(tmp_path)
    m = vnlkit.load(path)
    phi = vnlkit.solve_displacements(m, [0.5e-3, -0.2e-3, -0.3e-3, 0.1e-3]).joint_angles  # a shape it can hold
    argv = ["inverse", str(path), "--angles-deg", _csv(np.degrees(phi)), "--min-tension", "0.3", "--displacements"]
    d = json.loads(run(capsys, *argv, "--json"))
    sol = vnlkit.displacements_for_angles(m, phi, min_tension=0.3)
    np.testing.assert_allclose(d["displacements_mm"], sol.displacements * 1e3, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d["tensions_N"], sol.tensions, rtol=1e-12)
    np.testing.assert_allclose(d["tip_position_mm"], sol.tip_pose[:3, 3] * 1e3, rtol=1e-12, atol=1e-12)
    assert d["forward_max_angle_error_rad"] < 1e-9  # the round trip through solve_displacements
    assert d["tendon_stiffnesses_N_per_mm"] == [2.0] * 4 and d["pretensions_N"] == [1.0] * 4
    out = run(capsys, *argv)
    np.testing.assert_allclose(_numbers(out.splitlines()[0].split("(mm)")[1]), sol.displacements * 1e3,
                               rtol=5e-6, atol=1e-12)  # %.6g
    # a tip target (paper-1: planar, fast), with the stiffness and pretension from the command line
    k, T0 = [3.0, 2.0], [0.5, 1.5]
    target = (vnlkit.solve("paper-1", [1.0, 0.5]).tip_pose[:3, 3] * 1e3).tolist()  # reachable, tensions >= 0.2 N
    d = json.loads(run(capsys, "inverse", "paper-1", "--tip-mm", _csv(target), "--displacements", "--json",
                       "--stiffness-N-per-mm", _csv(k), "--pretension-N", _csv(T0), "--min-tension", "0.2"))
    sol = vnlkit.displacements_for_tip("paper-1", np.array(target) * 1e-3, min_tension=0.2,
                                       stiffnesses=np.array(k) * 1e3, pretensions=T0)
    np.testing.assert_allclose(d["displacements_mm"], sol.displacements * 1e3, rtol=1e-12, atol=1e-15)
    assert d["reachable"] and d["position_error_mm"] < 1e-3


@pytest.mark.parametrize("argv, message", [
    (["inverse", "paper-1", "--angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5", "--displacements"],
     "error: tendons[0] has no stiffness"),
    (["inverse", "paper-1", "--angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5", "--pretension-N", "1,1"],
     "error: --stiffness-N-per-mm and --pretension-N apply only with --displacements"),
    (["inverse", "paper-1", "--angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5", "--displacements", "--stiffness-N-per-mm",
      "2"], "error: --stiffness-N-per-mm: paper-1 has 2 tendons, got 1 stiffnesses ('2')"),
    (["inverse", "paper-1", "--angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5", "--displacements", "--stiffness-N-per-mm",
      "2,-1"], "error: --stiffness-N-per-mm: every stiffness must be positive"),
    (["inverse", "paper-1", "--angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5", "--displacements", "--stiffness-N-per-mm",
      "2,2", "--stiffness", "0.1"], "error: --stiffness (a wanted joint stiffness) does not apply"),
    (["sweep", "paper-1", "--random", "10", "--displacement-range", "-1,1", "-o", "x.parquet"],
     "error: tendons[0] has no stiffness"),
    (["sweep", "paper-1", "--random", "10", "--displacement-range", "1,-1", "-o", "x.parquet"],
     "error: --displacement-range: expected LO <= HI, got '1,-1'"),
    (["sweep", "paper-1", "--random", "10", "--displacement-range", "-1,nan", "-o", "x.parquet"],
     "error: --displacement-range: every value must be finite"),
    (["sweep", "paper-1", "--random", "10", "--displacement-range", "-1,1", "--tension-range", "0,1", "-o", "x.parquet"],
     "error: give --tension-range or --displacement-range, not both"),
    (["sweep", "paper-1", "--random", "10", "-o", "x.parquet"],
     "error: give --tension-range LO,HI (N) or --displacement-range LO,HI (mm)"),
    (["export-mjcf", "paper-1", "-o", "x.xml", "--actuation", "displacement"], "error: tendons[0] has no stiffness"),
    (["export-mjcf", "paper-1", "-o", "x.xml", "--pretension-N", "1,1"],
     "error: --stiffness-N-per-mm and --pretension-N apply only with --actuation displacement"),
    (["view", "paper-1", "--displacements-mm", "1,0"], "error: tendons[0] has no stiffness"),
    (["view", "paper-1", "--displacements-mm", "3,0", "--stiffness-N-per-mm", "2,2"],
     "error: --displacements-mm: every value must be within +/- --max-displacement-mm (2)"),
])
def test_bad_motor_space_input_one_error_line(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code = main(argv)
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith(message) and len(err.strip().splitlines()) == 1, err
    assert not list(tmp_path.iterdir())  # nothing written


def test_solve_displacements_with_friction_equals_the_api(capsys):
    # `solve --displacements-mm --friction` takes the coefficient (it was ignored before 2026-12-17)
    out = json.loads(run(capsys, "solve", "paper-1", "--displacements-mm", "0.5,-0.5", "--stiffness-N-per-mm", "2,2",
              "--pretension-N", "1,1", "--friction", "0.1", "--json"))
    m = vnlkit.load("paper-1").replace(tendon_stiffnesses=np.full(2, 2e3), tendon_pretensions=np.ones(2))
    ref = vnlkit.solve_displacements(m, [0.5e-3, -0.5e-3], friction=0.1)
    np.testing.assert_allclose(out["joint_angles_rad"], ref.joint_angles, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["tensions_N"], ref.tensions, rtol=1e-12, atol=0)
    free = vnlkit.solve_displacements(m, [0.5e-3, -0.5e-3])
    assert np.abs(ref.joint_angles - free.joint_angles).max() > 1e-3  # friction changes the shape
