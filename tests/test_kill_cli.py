"""Small in-process tests of ``vnlkit.cli`` written to kill mutation-testing survivors (scripts/mutation cli).

Every command runs through ``vnlkit.cli.main([...])`` in this process (a subprocess would run unmutated code).
Commands that drive a heavy backend (MuJoCo, Parquet sweeps, the browser viewer, meshes, figures) are run
against a recording fake of that backend: what is tested is the CLI's own job -- the flags' checks, the mm/deg
to SI conversion of what it passes on, and what it prints.  Expected numbers come from the Python API called in
the test (in SI; the CLI's mm is 1e3 x the API's m); messages are compared with the wording the code means.
"""

from __future__ import annotations

import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

import vnlkit
from vnlkit.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def ok(capsys, *argv):
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    return out


def bad(capsys, *argv):
    """The one ``error: ...`` line of a command that must exit 2."""
    code, out, err = run(capsys, *argv)
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, (code, err)
    return err[len("error: "):].rstrip("\n")


def _csv(values):
    return ",".join(repr(float(v)) for v in values)


def _elastic_file(tmp_path, name="e"):
    # 4 joints, 4 tendons crossing all of them, k = 2 N/mm, T0 = 1 N (as test_cli_values.py's)
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\n[[segments]]\njoints = 4\norientations_deg = [0.0, 90.0]\n'
                    "[[segments.tendon_sets]]\ncount = 4\nstiffness_N_per_mm = 2.0\npretension_N = 1.0\n")
    return path


# ---------------------------------------------------------------------------------------------- validate
def _fake_validate(monkeypatch, dphi=0.0, dtip=0.0, settled=True, residual=1e-12, dT=0.0, slack_mj=None):
    """Replace MuJoCo: vnlkit's own solve is "ours", MuJoCo's answer differs by the given amounts."""
    import vnlkit.sim

    calls = []

    def fake(m, T, loads, method="static", sim_time=10.0, displacements=None, stiffnesses=None, pretensions=None):
        calls.append(dict(m=m, T=T, loads=loads, method=method, sim_time=sim_time, D=displacements, k=stiffnesses,
                          T0=pretensions))
        if displacements is None:
            ours = vnlkit.solve(m, T, loads=loads, kernel="numpy")
            tensions = None
            d = dphi
        else:
            ours = vnlkit.solve_displacements(m, displacements, loads=loads, stiffnesses=stiffnesses,
                                              pretensions=pretensions, kernel="numpy")
            tensions = np.where(ours.slack, 0.0, np.nan_to_num(ours.tensions) + dT)
            if slack_mj is not None:
                tensions = np.where(slack_mj, 0.0, np.maximum(tensions, 0.5))
            defined = np.isfinite(ours.joint_angles)
            d = dphi if defined.any() else math.nan
        theirs = SimpleNamespace(settled=settled, residual=residual, joint_angles=ours.joint_angles + dphi,
                                 tensions=tensions)
        return d, dtip, ours, theirs

    monkeypatch.setattr(vnlkit.sim, "validate_against_mujoco", fake)
    return calls


def test_validate_source_json_passes_the_tensions_and_reports_the_deviations(capsys, monkeypatch):
    calls = _fake_validate(monkeypatch, dphi=math.radians(0.0005), dtip=0.4e-6, residual=3e-11)
    d = json.loads(ok(capsys, "validate", "paper-1", "--tensions", "2,1", "--json"))
    (c,) = calls
    np.testing.assert_array_equal(c["T"], [2.0, 1.0])
    assert c["method"] == "static" and c["sim_time"] == 10.0 and vnlkit.Loads() == c["loads"]
    assert d["method"] == "static" and d["pass"] is True and d["settled"] is True
    assert d["settled_criterion"] == "MuJoCo's generalised-force residual <= 1e-9 N m"
    (case,) = d["cases"]
    assert case["manipulator"] == "paper-1" and case["case"] == 1 and case["tensions_N"] == [2.0, 1.0]
    assert case["max_joint_angle_deviation_deg"] == pytest.approx(0.0005, rel=1e-12)
    assert case["tip_deviation_mm"] == pytest.approx(0.4e-3, rel=1e-12)  # m -> mm
    assert case["mujoco_residual"] == 3e-11 and case["settled"] is True
    assert case["adams_angle_error_deg"] is None and case["adams_tip_error_mm"] is None
    assert d["max_angle_deviation_deg"] == pytest.approx(0.0005, rel=1e-12)
    assert d["max_tip_deviation_mm"] == pytest.approx(0.4e-3, rel=1e-12)


def test_validate_table_pass_and_fail_at_the_targets(capsys, monkeypatch):
    # no loads: <= 0.001 deg and <= 0.001 mm
    _fake_validate(monkeypatch, dphi=math.radians(0.0009), dtip=0.9e-6, residual=2e-12)
    out = ok(capsys, "validate", "paper-1", "--tensions", "2,1")
    lines = out.splitlines()
    assert lines[0] == "vnlkit vs MuJoCo (static solve on generalised forces)"
    assert lines[1].split() == ["manipulator", "case", "tensions", "(N)", "max", "angle", "dev.", "(deg)", "tip",
                                "dev.", "(mm)", "MuJoCo", "residual", "paper's", "Adams", "dev.", "(deg", "/", "mm)"]
    assert lines[3].split() == ["paper-1", "1", "2,1", "9.00e-04", "9.00e-04", "2.0e-12"]
    assert lines[-1] == "worst: 9.00e-04 deg, 9.00e-04 mm; target <= 0.001 deg and <= 0.001 mm: PASS"
    _fake_validate(monkeypatch, dphi=math.radians(0.0011))
    code, out, _ = run(capsys, "validate", "paper-1", "--tensions", "2,1")
    assert code == 1 and out.splitlines()[-1].endswith(": FAIL")
    _fake_validate(monkeypatch, dtip=1.1e-6)  # the tip alone fails it
    code, out, _ = run(capsys, "validate", "paper-1", "--tensions", "2,1", "--json")
    assert code == 1 and json.loads(out)["pass"] is False
    # with loads: <= 0.01 deg, the tip not compared
    calls = _fake_validate(monkeypatch, dphi=math.radians(0.009), dtip=1e-3)
    code, out, _ = run(capsys, "validate", "paper-1", "--tensions", "2,1", "--gravity", "0,0,-9.81")
    assert code == 0 and calls[0]["loads"] == vnlkit.Loads(gravity=(0.0, 0.0, -9.81))
    assert out.splitlines()[0] == "vnlkit vs MuJoCo (static solve on generalised forces) with loads"
    assert out.splitlines()[-1] == "worst: 9.00e-03 deg, 1.00e+00 mm; target <= 0.01 deg: PASS"
    _fake_validate(monkeypatch, dphi=math.radians(0.011))
    code, out, _ = run(capsys, "validate", "paper-1", "--tensions", "2,1", "--gravity", "0,0,-9.81")
    assert code == 1 and out.splitlines()[-1].endswith(": FAIL")


def test_validate_simulate_that_does_not_settle_fails_and_says_why(capsys, monkeypatch):
    import vnlkit.sim

    calls = _fake_validate(monkeypatch, settled=False, residual=0.5)
    code, out, _ = run(capsys, "validate", "paper-1", "--tensions", "2,1", "--method", "simulate", "--sim-time", "0.5")
    assert code == 1 and calls[0]["method"] == "simulate" and calls[0]["sim_time"] == 0.5
    rest = f"max |qvel| <= {vnlkit.sim.SETTLE_SPEED:g} rad/s over the last 0.5 s of 0.5 s"  # min(window 1 s, 0.5 s)
    lines = out.splitlines()
    assert lines[0] == "vnlkit vs MuJoCo (damped simulation to rest)"
    assert lines[3].split()[-3:] == ["5.0e-01", "(not", "settled)"]
    assert lines[-1] == f"FAIL: MuJoCo did not settle ({rest}) in 1 case(s): paper-1 case 1"
    code, out, _ = run(capsys, "validate", "paper-1", "--tensions", "2,1", "--method", "simulate", "--sim-time", "3",
                       "--json")
    d = json.loads(out)
    assert code == 1 and d["settled"] is False and d["pass"] is False and d["cases"][0]["settled"] is False
    assert d["settled_criterion"] == f"max |qvel| <= {vnlkit.sim.SETTLE_SPEED:g} rad/s over the last 1 s of 3 s"


def test_validate_without_source_runs_every_table_i_case(capsys, monkeypatch):
    calls = _fake_validate(monkeypatch)
    d = json.loads(ok(capsys, "validate", "--json"))
    cases = [(n, c) for n in vnlkit.builtin_names() for c in vnlkit.paper_cases(n)]
    assert len(d["cases"]) == len(calls) == len(cases) == 17  # the paper's Table I
    for rec, call, (name, c) in zip(d["cases"], calls, cases):
        assert rec["manipulator"] == call["m"].name == name and rec["case"] == c.case
        np.testing.assert_array_equal(call["T"], c.tensions)
        assert rec["adams_angle_error_deg"] == c.adams_angle_error_deg
        assert rec["adams_tip_error_mm"] == c.adams_tip_error_mm
    out = ok(capsys, "validate")
    c = vnlkit.paper_cases("paper-1")[0]
    assert out.splitlines()[3].rstrip().endswith(f"{c.adams_angle_error_deg} / {c.adams_tip_error_mm}")


def test_validate_bad_input(capsys, monkeypatch, tmp_path):
    _fake_validate(monkeypatch)
    assert bad(capsys, "validate", "paper-1") == "with SOURCE, give --tensions"
    assert bad(capsys, "validate", "paper-1", "--tensions", "2,1", "--sim-time", "0") == \
        "--sim-time must be > 0 s, got 0"
    e = _elastic_file(tmp_path)
    assert bad(capsys, "validate", "--displacements-mm", "1,1,1,1") == \
        "--displacements-mm needs SOURCE (a manipulator with tendon stiffnesses)"
    assert bad(capsys, "validate", str(e), "--pretension-N", "1,1,1,1") == \
        "--stiffness-N-per-mm and --pretension-N apply only with --displacements-mm"
    assert bad(capsys, "validate", str(e), "--stiffness-N-per-mm", "1,1,1,1") == \
        "--stiffness-N-per-mm and --pretension-N apply only with --displacements-mm"
    assert bad(capsys, "validate", str(e), "--displacements-mm", "1,1,1,1", "--tensions", "1,1,1,1") == \
        "give --tensions or --displacements-mm, not both"
    assert bad(capsys, "validate", str(e), "--displacements-mm", "1,1,1,1", "--sim-time", "-1") == \
        "--sim-time must be > 0 s, got -1"
    assert bad(capsys, "validate", str(e), "--displacements-mm", "1,1,1,1", "--sim-time", "0") == \
        "--sim-time must be > 0 s, got 0"
    ok(capsys, "validate", str(e), "--displacements-mm", "1,1,1,1", "--sim-time", "0.5")
    assert bad(capsys, "validate", str(e), "--displacements-mm", "1,1,1") == \
        "--displacements-mm: e has 4 tendons, got 3 displacements ('1,1,1')"


def test_validate_displacements_json(capsys, monkeypatch, tmp_path):
    e = _elastic_file(tmp_path)
    calls = _fake_validate(monkeypatch, dphi=math.radians(0.0005), dtip=0.5e-6, residual=1e-12)
    d = json.loads(ok(capsys, "validate", str(e), "--displacements-mm", "1,-1,-0.8,-1", "--json"))
    (c,) = calls
    np.testing.assert_allclose(c["D"], [1e-3, -1e-3, -0.8e-3, -1e-3], rtol=1e-15)  # mm -> m
    assert c["T"] is None and c["k"] is None and c["T0"] is None and c["method"] == "static"
    ref = vnlkit.solve_displacements(e, [1e-3, -1e-3, -0.8e-3, -1e-3], kernel="numpy")
    assert d["method"] == "static" and d["manipulator"] == "e" and d["pass"] is True
    assert d["displacements_mm"] == pytest.approx([1, -1, -0.8, -1], rel=1e-15)
    assert d["tendon_stiffnesses_N_per_mm"] == pytest.approx([2.0] * 4, rel=1e-15)  # N/m -> N/mm
    assert d["pretensions_N"] == [1.0] * 4 and d["status"] == int(ref.status)
    assert d["defined_joints"] == [True] * 4 and d["slack"] == ref.slack.tolist() == d["mujoco_slack"]
    np.testing.assert_allclose(d["tensions_N"], ref.tensions, rtol=1e-12)
    np.testing.assert_allclose(d["joint_angles_deg"], np.degrees(ref.joint_angles), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(d["mujoco_joint_angles_deg"], np.degrees(ref.joint_angles + math.radians(0.0005)),
                               rtol=1e-12, atol=1e-12)
    assert d["max_angle_deviation_deg"] == pytest.approx(0.0005, rel=1e-12)
    assert d["tip_deviation_mm"] == pytest.approx(0.5e-3, rel=1e-12)
    assert d["max_tension_deviation_N"] == 0.0 and d["mujoco_residual"] == 1e-12 and d["settled"] is True
    np.testing.assert_allclose(d["mujoco_tensions_N"], np.where(ref.slack, 0.0, ref.tensions), rtol=1e-12)
    assert d["settled_criterion"] == "MuJoCo's generalised-force residual <= 1e-9 N m"
    # the command line's stiffness (N/mm) and pretension reach the comparison in N/m and N
    calls = _fake_validate(monkeypatch)
    ok(capsys, "validate", str(e), "--displacements-mm", "1,-1,-0.8,-1", "--stiffness-N-per-mm", "3,3,3,3",
       "--pretension-N", "0.5,0.5,0.5,0.5", "--gravity", "0,0,-9.81", "--method", "simulate", "--sim-time", "2",
       "--json")
    np.testing.assert_allclose(calls[0]["k"], [3e3] * 4, rtol=1e-15)
    np.testing.assert_allclose(calls[0]["T0"], [0.5] * 4, rtol=1e-15)
    assert calls[0]["loads"] == vnlkit.Loads(gravity=(0, 0, -9.81)) and calls[0]["method"] == "simulate"
    assert calls[0]["sim_time"] == 2.0
    d = json.loads(ok(
        capsys, "validate", str(e), "--displacements-mm", "1,-1,-0.8,-1", "--method", "simulate", "--sim-time", "2",
        "--json"))
    assert d["method"] == "simulate"
    from vnlkit.sim import SETTLE_SPEED

    assert d["settled_criterion"] == f"max |qvel| <= {SETTLE_SPEED:g} rad/s over the last 1 s of 2 s"


@pytest.mark.parametrize("fault, passes", [
    (dict(), True),
    (dict(dphi=math.radians(0.0011)), False),  # angles: <= 0.001 deg without loads
    (dict(dtip=1.1e-6), False),  # the tip: <= 0.001 mm without loads
    (dict(dT=1.1e-6 * 2.0), False),  # tensions: to 1e-6 relative (the largest MuJoCo tension, ~2 N)
    (dict(dT=0.9e-6), True),
    (dict(dT=1.6e-6), False),  # 1e-6 of the largest tension (1.38 N here), not of 2 N
    (dict(dphi=math.radians(0.001)), True),  # the targets are inclusive
    (dict(dtip=1e-6), True),
    (dict(dtip=0.9995e-6), True),
    (dict(settled=False), False),
    (dict(slack_mj=[True, True, True, True]), False),  # MuJoCo's slack tendons must be vnlkit's
])
def test_validate_displacements_pass_criteria(capsys, monkeypatch, tmp_path, fault, passes):
    e = _elastic_file(tmp_path)
    _fake_validate(monkeypatch, **fault)
    code, out, _ = run(capsys, "validate", str(e), "--displacements-mm", "1,-1,-0.8,-1", "--json")
    assert json.loads(out)["pass"] is passes and code == (0 if passes else 1)


def test_validate_displacements_table(capsys, monkeypatch, tmp_path):
    e = _elastic_file(tmp_path)
    _fake_validate(monkeypatch, dphi=math.radians(0.0005), dtip=0.5e-6, residual=1e-12)
    out = ok(capsys, "validate", str(e), "--displacements-mm", "1,-1,-0.8,-1")
    ref = vnlkit.solve_displacements(e, [1e-3, -1e-3, -0.8e-3, -1e-3], kernel="numpy")
    lines = out.splitlines()
    assert lines[0] == ("vnlkit.solve_displacements vs MuJoCo (elastic tension-only actuators; static solve on "
                        "generalised forces)")
    assert lines[1] == "e: displacements (mm) 1, -1, -0.8, -1; stiffness (N/mm) 2, 2, 2, 2; pretension (N) 1, 1, 1, 1"
    assert lines[2].split() == ["tendon", "vnlkit", "tension", "(N)", "MuJoCo", "tension", "(N)", "vnlkit", "slack",
                                "MuJoCo", "slack"]
    for j in range(4):
        yes = "yes" if ref.slack[j] else "no"
        assert lines[4 + j].split() == [str(j), format(ref.tensions[j], ".9g"), format(ref.tensions[j], ".9g"), yes, yes]
    assert lines[-2] == "max angle dev. 5.00e-04 deg, tip dev. 5.00e-04 mm, max tension dev. 0.00e+00 N, MuJoCo residual 1.0e-12"
    assert lines[-1] == "target <= 0.001 deg and <= 0.001 mm, tensions to 1e-6 relative, the same slack tendons: PASS"
    # with loads and a simulation that does not settle
    _fake_validate(monkeypatch, settled=False, residual=0.25)
    code, out, _ = run(capsys, "validate", str(e), "--displacements-mm", "1,-1,-0.8,-1", "--method", "simulate",
                       "--gravity", "0,0,-9.81")
    lines = out.splitlines()
    assert code == 1 and lines[0] == ("vnlkit.solve_displacements vs MuJoCo (elastic tension-only actuators; damped "
                                      "simulation to rest) with loads")
    assert lines[-2].endswith("MuJoCo residual 2.5e-01 (not settled)")
    assert lines[-1] == "target <= 0.01 deg, tensions to 1e-6 relative, the same slack tendons: FAIL"


def test_validate_displacements_slack_joints_are_not_compared(capsys, monkeypatch, tmp_path):
    """Every tendon pushed out (-1 mm against 1 N / 2 N/mm = 0.5 mm of pretension stretch): every joint slack."""
    e = _elastic_file(tmp_path)
    _fake_validate(monkeypatch)
    D = [-1e-3] * 4
    ref = vnlkit.solve_displacements(e, D, kernel="numpy")
    assert ref.slack.all() and not np.isfinite(ref.joint_angles).any()
    code, out, _ = run(capsys, "validate", str(e), "--displacements-mm", "-1,-1,-1,-1")
    lines = out.splitlines()
    assert code == 1  # nothing compared: the angle deviation is undefined, never a pass
    assert lines[-3] == "joints 1, 2, 3, 4 undefined in vnlkit (every crossing tendon slack): not compared"
    assert lines[-2].startswith("max angle dev. undefined deg, tip dev. 0.00e+00 mm")
    assert all(ln.split()[1:] == ["0", "0", "yes", "yes"] for ln in lines[4:8])
    code, out, _ = run(capsys, "validate", str(e), "--displacements-mm", "-1,-1,-1,-1", "--json")
    d = json.loads(out)
    assert d["defined_joints"] == [False] * 4 and d["max_angle_deviation_deg"] is None and d["pass"] is False


# ---------------------------------------------------------------------------------------------- hysteresis
def test_hysteresis_json_is_the_api(capsys, tmp_path):
    m = vnlkit.load("paper-1")
    c = vnlkit.hysteresis_cycle(m, 1, (0.5, 2.0), tensions=[1.5, 0.5], friction=[0.1, 0.2], steps=3)
    d = json.loads(ok(capsys, "hysteresis", "paper-1", "--tendon", "1", "--range", "0.5,2", "--tensions", "1.5",
                      "--friction", "0.1,0.2", "--steps", "3", "--json"))
    assert d["manipulator"] == "paper-1" and d["tendon"] == 1 and d["tension_range_N"] == [0.5, 2.0]
    assert d["fixed_tensions_N"] == [1.5, None] and d["friction"] == [0.1, 0.2]
    assert d["steps_per_branch"] == 3 and d["n_steps"] == 5 and d["tension_N"] == c.tension.tolist()
    assert d["branch"] == c.branch and d["status"] == np.asarray(c.path.status).tolist()
    np.testing.assert_allclose(d["joint_angles_deg"], np.degrees(c.path.joint_angles), atol=1e-12)
    np.testing.assert_allclose(d["tip_position_mm"], c.path.tip_pose[:, :3, 3] * 1e3, atol=1e-12)
    np.testing.assert_allclose(d["actuator_work_J"], c.path.actuator_work, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(d["dissipation_J"], c.path.dissipation, rtol=1e-12, atol=1e-18)
    assert d["cycle_actuator_work_J"] == pytest.approx(c.actuator_work, rel=1e-12)
    assert d["cycle_dissipation_J"] == pytest.approx(c.dissipation, rel=1e-12)
    assert d["tip_band_mm"] == pytest.approx(c.tip_band() * 1e3, rel=1e-12)
    np.testing.assert_allclose(d["frictionless"]["joint_angles_deg"], np.degrees(c.frictionless.joint_angles),
                               atol=1e-12)
    np.testing.assert_allclose(d["frictionless"]["tip_position_mm"], c.frictionless.tip_pose[:, :3, 3] * 1e3,
                               atol=1e-12)
    assert "loads" not in d and "figure" not in d
    # loads: recorded; the others default to LO (a 2-joint file: a loaded cycle of paper-1 takes 1.6 s)
    small = tmp_path / "small.toml"
    small.write_text("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\n")
    d = json.loads(ok(capsys, "hysteresis", str(small), "--tendon", "0", "--range", "1,2", "--steps", "2",
                      "--gravity", "0,-9.81,0", "--json"))
    assert d["fixed_tensions_N"] == [None, 1.0] and d["friction"] == [0.0, 0.0]
    assert d["loads"] == {"gravity_m_s2": [0.0, -9.81, 0.0], "tip_force_N": [0, 0, 0], "tip_moment_Nm": [0, 0, 0]}
    c = vnlkit.hysteresis_cycle(small, 0, (1, 2), steps=2, loads=vnlkit.Loads(gravity=(0, -9.81, 0)))
    np.testing.assert_allclose(d["joint_angles_deg"], np.degrees(c.path.joint_angles), atol=1e-12)


def test_hysteresis_table_is_the_api(capsys):
    m = vnlkit.load("paper-1")
    c = vnlkit.hysteresis_cycle(m, 0, (1.0, 2.0), tensions=[1.0, 0.5], friction=0.1, steps=3)
    out = ok(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "1,2", "--tensions", "0.5",
             "--friction", "0.1", "--steps", "3")
    lines = out.splitlines()
    assert lines[0] == "paper-1: tendon 0 cycled 1 -> 2 -> 1 N in 3 steps per branch (T1 0.5 N); friction 0.1"
    assert lines[1].split()[:3] == ["step", "branch", "T0"]
    tip, tip0 = c.path.tip_pose[:, :3, 3] * 1e3, c.frictionless.tip_pose[:, :3, 3] * 1e3
    for s in range(5):
        row = lines[3 + s].split()
        assert row[:3] == [str(s), c.branch[s], f"{c.tension[s]:.4g}"]
        np.testing.assert_allclose([float(x) for x in row[3:6]], tip[s], atol=5e-4)  # 3 decimals, mm
        assert float(row[6]) == pytest.approx(np.linalg.norm(tip[s] - tip0[s]), abs=5e-4)
        assert float(row[7]) == pytest.approx(c.path.dissipation[s] * 1e3, rel=5e-4)  # mJ, 4 digits
    assert lines[8] == (f"over the cycle: dissipated {c.dissipation * 1e3:.6g} mJ, actuators' net work "
                        f"{c.actuator_work * 1e3:.6g} mJ (equal without loads and, with conservative loads, over a "
                        f"closed cycle); widest tip band {c.tip_band() * 1e3:.4g} mm")
    end = np.degrees(np.abs(c.path.joint_angles[-1] - c.path.joint_angles[0])).max()
    assert end > 1e-3  # friction holds it away from the start
    assert lines[9] == (f"note: the cycle ends {end:.3g} deg (largest joint) away from where it started: friction "
                        f"holds the shape (docs/model.md, section 8)")
    assert len(lines) == 10
    # per-tendon friction prints every coefficient; a cycle that comes back prints no note
    out = ok(capsys, "hysteresis", "paper-1", "--tendon", "1", "--range", "1,2", "--friction", "0.1,0", "--steps", "2")
    assert out.splitlines()[0].endswith("(T0 1 N); friction 0.1, 0")


def test_hysteresis_figure_is_written_by_save_hysteresis(capsys, monkeypatch, tmp_path):
    import vnlkit.viz

    seen = []
    monkeypatch.setattr(vnlkit.viz, "save_hysteresis", lambda c, path: seen.append((c, path)))
    target = str(tmp_path / "loop.PDF")  # the suffix in any case
    out = ok(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "1,2", "--steps", "2", "-o", target)
    assert out.splitlines()[-1] == f"wrote {target}" and seen[0][1] == target and seen[0][0].tendon == 0
    d = json.loads(ok(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "1,2", "--steps", "2", "-o",
                      target, "--json"))
    assert d["figure"] == target


def test_hysteresis_bad_input(capsys, monkeypatch):
    h = ["hysteresis", "paper-1", "--tendon", "0", "--range", "1,2"]
    assert bad(capsys, "hysteresis", "paper-1", "--tendon", "x", "--range", "1,2") == \
        "--tendon: expected a tendon number 0..1, got 'x'"
    assert bad(capsys, "hysteresis", "paper-1", "--tendon", "2", "--range", "1,2") == \
        "--tendon: paper-1 has tendons 0..1, got 2"
    assert bad(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "1,-2") == \
        "--range: tensions must be >= 0 N, got '1,-2'"
    assert bad(capsys, *h, "--steps", "x") == "--steps: expected an integer >= 2, got 'x'"
    assert bad(capsys, *h, "--steps", "1") == "--steps: tensions per branch must be >= 2, got 1"
    assert bad(capsys, *h, "--steps", "2001") == "--steps: at most 2000 tensions per branch, got 2001"
    assert bad(capsys, *h, "--tensions", "1,1") == \
        "--tensions: give the other tendons' tensions, one value or 1 (tendon 0's is the cycle), got 2 ('1,1')"
    assert bad(capsys, *h, "--tensions", "-1") == "--tensions: tensions must be >= 0 N, got '-1'"
    assert bad(capsys, *h, "--friction", "0.1,0.1,0.1") == \
        "--friction: give one coefficient or 2 (one per tendon), got 3 ('0.1,0.1,0.1')"
    assert bad(capsys, *h, "--friction", "0.1,-0.1") == "--friction: coefficients must be >= 0, got '0.1,-0.1'"
    assert bad(capsys, *h, "-o", "loop.txt") == "-o: the figure's suffix must be .png, .svg or .pdf, got 'loop.txt'"
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n, *a: None if n == "matplotlib" else real(n, *a))
    assert bad(capsys, *h, "-o", "loop.png") == ("No module named 'matplotlib' (vnlkit hysteresis -o draws with it) "
                                                 "(pip install 'vnlkit[viz]')")


# ---------------------------------------------------------------------------------------------- sweep
def _fake_sweep(monkeypatch, **info):
    import vnlkit.sweep

    calls = []

    def fake(m, spec, output, **kw):
        calls.append(dict(m=m, spec=spec, output=output, **kw))
        return {"rows": spec.n_rows, "invalid_rows": 0, "chunks": spec.n_chunks, "resumed_chunks": 0,
                "path": str(output), "files": [str(output)], **info}

    monkeypatch.setattr(vnlkit.sweep, "sweep", fake)
    return calls


def test_sweep_random_and_grid_pass_the_spec_and_the_command(capsys, monkeypatch, tmp_path):
    from vnlkit.sweep import grid_spec, random_spec

    out = str(tmp_path / "d.parquet")
    calls = _fake_sweep(monkeypatch)
    text = ok(capsys, "sweep", "paper-2", "--random", "500", "--tension-range", "0.5,2", "-o", out)
    (c,) = calls
    assert c["spec"] == random_spec(500, 0.5, 2.0, chunk=100_000, seed=0) and c["output"] == out
    assert c["m"] == vnlkit.load("paper-2")
    assert c["dask_address"] is None and c["workers"] is None and c["overwrite"] is False and c["resume"] is False
    assert c["progress"] is False  # stderr is not a terminal here
    assert c["command"] == f"vnlkit sweep paper-2 --random 500 --tension-range 0.5,2 --chunk 100000 --seed 0 -o {out}"
    assert text == f"wrote 500 rows (0 flagged invalid) in 1 chunks to {out}\n"
    calls.clear()
    ok(capsys, "sweep", "paper-2", "--grid", "3", "--tension-range", "0.5,2", "--chunk", "7", "-o", out,
       "--overwrite", "--workers", "2")
    (c,) = calls
    assert c["spec"] == grid_spec(4, 3, 0.5, 2.0, chunk=7) and c["workers"] == 2 and c["overwrite"] is True
    assert c["command"] == f"vnlkit sweep paper-2 --grid 3 --tension-range 0.5,2 --chunk 7 -o {out} --workers 2"
    calls.clear()
    ok(capsys, "sweep", "paper-2", "--random", "5", "--seed", "4", "--tension-range", "1,2", "-o", out, "--resume",
       "--dask", "tcp://h:1")
    (c,) = calls
    assert c["spec"] == random_spec(5, 1.0, 2.0, seed=4) and c["dask_address"] == "tcp://h:1" and c["resume"] is True
    assert c["command"].endswith(f"--chunk 100000 --seed 4 -o {out} --dask tcp://h:1")


def test_sweep_progress_on_a_terminal_unless_no_progress(capsys, monkeypatch, tmp_path):
    import sys

    calls = _fake_sweep(monkeypatch)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    ok(capsys, "sweep", "paper-1", "--random", "5", "--tension-range", "1,2", "-o", str(tmp_path / "a.parquet"))
    ok(capsys, "sweep", "paper-1", "--random", "5", "--tension-range", "1,2", "-o", str(tmp_path / "a.parquet"),
       "--no-progress")
    assert [c["progress"] for c in calls] == [True, False]


def test_sweep_messages(capsys, monkeypatch, tmp_path):
    out = str(tmp_path / "d")
    _fake_sweep(monkeypatch, already_complete=True, rows=5)
    assert ok(capsys, "sweep", "paper-1", "--random", "5", "--tension-range", "1,2", "-o", out, "--resume") == \
        f"{out}: already complete (5 rows); nothing to resume\n"
    _fake_sweep(monkeypatch, resumed_chunks=2, chunks=3, invalid_rows=1, files=["a", "b", "c"])
    assert ok(capsys, "sweep", "paper-1", "--random", "5", "--tension-range", "1,2", "-o", out, "--workers", "2") == \
        f"wrote 5 rows (1 flagged invalid) in 3 chunks (2 resumed) to {out} (3 partition files)\n"
    _fake_sweep(monkeypatch)  # one partition, but on a cluster: still counted
    assert ok(capsys, "sweep", "paper-1", "--random", "5", "--tension-range", "1,2", "-o", out, "--dask", "x") == \
        f"wrote 5 rows (0 flagged invalid) in 1 chunks to {out} (1 partition files)\n"


def test_sweep_friction_becomes_the_swept_manipulators(capsys, monkeypatch, tmp_path):
    calls = _fake_sweep(monkeypatch)
    ok(capsys, "sweep", "paper-1", "--random", "5", "--tension-range", "1,2", "-o", str(tmp_path / "a"),
       "--friction", "0.1")
    ok(capsys, "sweep", "paper-1", "--random", "5", "--tension-range", "1,2", "-o", str(tmp_path / "a"),
       "--friction", "0.1,0.3")
    np.testing.assert_array_equal(calls[0]["m"].tendon_friction, [0.1, 0.1])
    np.testing.assert_array_equal(calls[1]["m"].tendon_friction, [0.1, 0.3])


@pytest.mark.parametrize("args, message", [
    (["--random", "5", "--grid", "2"], "give exactly one of --random N and --grid K"),
    ([], "give exactly one of --random N and --grid K"),
    (["--random", "5", "--chunk", "0"], "--chunk: must be >= 1, got 0"),
    (["--random", "5", "--dask", "x", "--workers", "2"], "give --dask ADDRESS or --workers N, not both"),
    (["--random", "5", "--workers", "0"], "--workers: must be >= 1, got 0"),
    (["--random", "0"], "--random: must be >= 1, got 0"),
    (["--grid", "0"], "--grid: must be >= 1, got 0"),
    (["--random", "5", "--overwrite", "--resume"], "give --overwrite or --resume, not both"),
])
def test_sweep_bad_input(capsys, monkeypatch, tmp_path, args, message):
    calls = _fake_sweep(monkeypatch)
    out = str(tmp_path / "a")
    assert bad(capsys, "sweep", "paper-1", "--tension-range", "1,2", "-o", out, *args) == message
    assert bad(capsys, "sweep", str(_elastic_file(tmp_path)), "--displacement-range", "-1,1", "-o", out,
               *args) == message
    assert not calls


def test_sweep_displacements_pass_the_spec_in_metres(capsys, monkeypatch, tmp_path):
    from vnlkit.sweep import grid_spec, random_spec

    e = _elastic_file(tmp_path)
    out = str(tmp_path / "m.parquet")
    calls = _fake_sweep(monkeypatch)
    text = ok(capsys, "sweep", str(e), "--random", "10", "--displacement-range=-1.5,1", "-o", out)
    (c,) = calls
    assert c["spec"] == random_spec(10, -1.5e-3, 1e-3, seed=0, quantity="displacement")  # mm -> m
    assert c["m"] == vnlkit.load(e) and c["overwrite"] is False and c["resume"] is False and c["progress"] is False
    assert c["dask_address"] is None and c["workers"] is None
    assert c["command"] == f"vnlkit sweep {e} --random 10 --displacement-range -1.5,1 --chunk 100000 --seed 0 -o {out}"
    assert text == f"wrote 10 rows of actuator displacements (0 flagged invalid) in 1 chunks to {out}\n"
    calls.clear()
    ok(capsys, "sweep", "paper-1", "--grid", "2", "--displacement-range", "0,1", "--chunk", "3", "-o", out,
       "--stiffness-N-per-mm", "2,3", "--pretension-N", "1,0.5", "--workers", "2", "--overwrite")
    (c,) = calls
    assert c["spec"] == grid_spec(2, 2, 0.0, 1e-3, chunk=3, quantity="displacement")
    np.testing.assert_allclose(c["m"].tendon_stiffnesses, [2e3, 3e3], rtol=1e-15)  # N/mm -> N/m
    np.testing.assert_array_equal(c["m"].tendon_pretensions, [1.0, 0.5])
    assert c["workers"] == 2 and c["overwrite"] is True
    assert c["command"] == (f"vnlkit sweep paper-1 --grid 2 --displacement-range 0,1 --stiffness-N-per-mm 2,3 "
                            f"--pretension-N 1,0.5 --chunk 3 -o {out} --workers 2")
    calls.clear()
    ok(capsys, "sweep", str(e), "--random", "3", "--seed", "5", "--displacement-range", "0,1", "-o", out,
       "--dask", "tcp://h:1", "--resume")
    (c,) = calls
    assert c["spec"] == random_spec(3, 0.0, 1e-3, seed=5, quantity="displacement")
    assert c["dask_address"] == "tcp://h:1" and c["resume"] is True
    assert c["command"].endswith(f"--seed 5 -o {out} --dask tcp://h:1")


def test_sweep_displacement_messages(capsys, monkeypatch, tmp_path):
    e = str(_elastic_file(tmp_path))
    out = str(tmp_path / "d")
    _fake_sweep(monkeypatch, already_complete=True, rows=5)
    assert ok(capsys, "sweep", e, "--random", "5", "--displacement-range", "0,1", "-o", out, "--resume") == \
        f"{out}: already complete (5 rows); nothing to resume\n"
    _fake_sweep(monkeypatch, resumed_chunks=2, chunks=3, invalid_rows=1, files=["a", "b"])
    assert ok(capsys, "sweep", e, "--random", "5", "--displacement-range", "0,1", "-o", out) == \
        f"wrote 5 rows of actuator displacements (1 flagged invalid) in 3 chunks (2 resumed) to {out} (2 partition files)\n"
    _fake_sweep(monkeypatch)
    assert ok(capsys, "sweep", e, "--random", "5", "--displacement-range", "0,1", "-o", out, "--workers", "1") == \
        f"wrote 5 rows of actuator displacements (0 flagged invalid) in 1 chunks to {out} (1 partition files)\n"
    assert ok(capsys, "sweep", e, "--random", "5", "--displacement-range", "0,1", "-o", out, "--dask", "x").endswith(
        "(1 partition files)\n")
    assert bad(capsys, "sweep", e, "--random", "5", "--displacement-range", "0,1", "-o", out,
               "--stiffness-N-per-mm", "1,1,1,0") == "--stiffness-N-per-mm: every stiffness must be positive, got '1,1,1,0'"
    assert bad(capsys, "sweep", e, "--random", "5", "--displacement-range", "0,1", "-o", out,
               "--pretension-N", "1,1,1,-1") == "--pretension-N: every pretension must be >= 0, got '1,1,1,-1'"
    calls = _fake_sweep(monkeypatch)
    ok(capsys, "sweep", e, "--random", "5", "--displacement-range", "0.5,0.5", "-o", out)  # LO == HI: one value
    assert calls[0]["spec"].low == calls[0]["spec"].high == 0.5e-3


# ---------------------------------------------------------------------------------------------- plot, view
def test_plot_passes_every_state_loads_and_angles(capsys, monkeypatch, tmp_path):
    import vnlkit.viz

    seen = {}

    def fake(m, T, path, loads=None, angles=False):
        seen.update(m=m, T=T, path=path, loads=loads, angles=angles)
        return tmp_path / "x.png"

    monkeypatch.setattr(vnlkit.viz, "save_shape", fake)
    out = ok(capsys, "plot", "paper-1", "--tensions", "2,1", "--tensions", "1,2", "-o", "s.png", "--angles",
             "--tip-force", "0,0.01,0")
    assert out == f"wrote {tmp_path / 'x.png'}\n" and seen["path"] == "s.png" and seen["angles"] is True
    np.testing.assert_array_equal(seen["T"], [[2.0, 1.0], [1.0, 2.0]])
    assert seen["loads"] == vnlkit.Loads(tip_force=(0, 0.01, 0)) and seen["m"].name == "paper-1"
    ok(capsys, "plot", "paper-1", "--tensions", "2,1", "-o", "s.png")
    assert seen["angles"] is False and seen["loads"] == vnlkit.Loads()


def _fake_serve(monkeypatch):
    import vnlkit.view

    seen = []
    monkeypatch.setattr(vnlkit.view, "serve", lambda m, T, **kw: seen.append(dict(m=m, T=T, **kw)))
    return seen


def test_view_passes_its_flags(capsys, monkeypatch, tmp_path):
    seen = _fake_serve(monkeypatch)
    ok(capsys, "view", "paper-1")
    ok(capsys, "view", "paper-1", "--tensions", "2,1", "--port", "65535", "--host", "0.0.0.0", "--max-tension", "3")
    assert seen[0]["T"] is None and seen[0]["port"] == 8080 and seen[0]["host"] == "127.0.0.1"
    assert seen[0]["max_tension"] == 5.0 and set(seen[0]) == {"m", "T", "port", "host", "max_tension"}
    np.testing.assert_array_equal(seen[1]["T"], [2.0, 1.0])
    assert seen[1]["port"] == 65535 and seen[1]["host"] == "0.0.0.0" and seen[1]["max_tension"] == 3.0
    ok(capsys, "view", "paper-1", "--port", "1")
    assert bad(capsys, "view", "paper-1", "--port", "0") == "--port: must be in 1..65535, got 0"
    assert bad(capsys, "view", "paper-1", "--port", "65536") == "--port: must be in 1..65535, got 65536"
    assert bad(capsys, "view", "paper-1", "--max-tension", "0") == "--max-tension: must be positive, got 0"
    assert bad(capsys, "view", "paper-1", "--max-tension", "inf") == "--max-tension: must be positive, got inf"
    # displacement mode: the stiffnesses from the flags, displacements and their range in m
    e = _elastic_file(tmp_path)
    ok(capsys, "view", str(e))
    ok(capsys, "view", str(e), "--displacements-mm", "1,-1,0.5,0", "--max-displacement-mm", "1.5", "--port", "9000",
       "--host", "h", "--max-tension", "4", "--tensions", "1,1,1,1")
    ok(capsys, "view", "paper-1", "--stiffness-N-per-mm", "2,3", "--pretension-N", "1,0.5")
    assert "displacements" not in seen[3]  # a file with stiffnesses, no displacement flag: tension mode
    d = seen[4]
    np.testing.assert_allclose(d["displacements"], [1e-3, -1e-3, 0.5e-3, 0.0], rtol=1e-15)
    assert d["max_displacement"] == pytest.approx(1.5e-3, rel=1e-15) and d["port"] == 9000 and d["host"] == "h"
    assert d["max_tension"] == 4.0
    np.testing.assert_array_equal(d["T"], [1.0] * 4)
    d = seen[5]
    assert d["displacements"] is None and d["max_displacement"] == pytest.approx(2e-3, rel=1e-15) and d["T"] is None
    assert d["port"] == 8080 and d["host"] == "127.0.0.1" and d["max_tension"] == 5.0
    np.testing.assert_allclose(d["m"].tendon_stiffnesses, [2e3, 3e3], rtol=1e-15)
    np.testing.assert_array_equal(d["m"].tendon_pretensions, [1.0, 0.5])
    v = ["view", str(e), "--displacements-mm", "1,1,1,1"]
    assert bad(capsys, *v, "--max-displacement-mm", "0") == "--max-displacement-mm: must be positive, got 0"
    assert bad(capsys, *v, "--max-displacement-mm", "nan") == "--max-displacement-mm: must be positive, got nan"
    ok(capsys, *v, "--max-displacement-mm", "1")  # exactly at the range: allowed
    assert bad(capsys, *v, "--max-displacement-mm", "0.99") == \
        "--displacements-mm: every value must be within +/- --max-displacement-mm (0.99), got '1,1,1,1'"
    assert bad(capsys, *v, "--port", "0") == "--port: must be in 1..65535, got 0"
    assert bad(capsys, *v, "--port", "65536") == "--port: must be in 1..65535, got 65536"
    assert bad(capsys, *v, "--max-tension", "-1") == "--max-tension: must be positive, got -1"
    assert bad(capsys, *v, "--max-tension", "inf") == "--max-tension: must be positive, got inf"
    assert bad(capsys, *v, "--tensions", "1,1") == "--tensions: e has 4 tendons, got 2 tensions ('1,1')"
    assert bad(capsys, "view", str(e), "--displacements-mm", "1,1") == \
        "--displacements-mm: e has 4 tendons, got 2 displacements ('1,1')"
    assert bad(capsys, *v, "--max-tension", "0") == "--max-tension: must be positive, got 0"
    ok(capsys, *v, "--port", "1", "--max-tension", "0.5")
    assert seen[-1]["port"] == 1 and seen[-1]["max_tension"] == 0.5
    ok(capsys, "view", str(e), "--port", "65535", "--stiffness-N-per-mm", "1,1,1,1")  # a stiffness alone: displacements
    assert seen[-1]["port"] == 65535 and seen[-1]["displacements"] is None and "max_displacement" in seen[-1]
    ok(capsys, "view", "paper-1", "--max-tension", "0.5")  # any positive upper end
    assert seen[-1]["max_tension"] == 0.5 and seen[-1]["m"] == vnlkit.load("paper-1") and "displacements" not in seen[-1]


# ---------------------------------------------------------------------------------------------- exports, cad
def test_export_mjcf_passes_loads_meshes_and_actuation(capsys, monkeypatch, tmp_path):
    import vnlkit.sim

    seen = []
    monkeypatch.setattr(vnlkit.sim, "export_mjcf", lambda m, path, loads, **kw: seen.append(dict(m=m, path=path,
                                                                                                   loads=loads, **kw)))
    out = ok(capsys, "export-mjcf", "paper-1", "-o", "m.xml", "--gravity", "0,0,-9.81")
    assert seen[0]["path"] == "m.xml" and seen[0]["loads"] == vnlkit.Loads(gravity=(0, 0, -9.81))
    assert seen[0]["m"] == vnlkit.load("paper-1")
    assert seen[0]["meshes"] is False and seen[0]["contacts"] is False and "actuation" not in seen[0]
    m = vnlkit.load("paper-1")  # 10 disks, 9 joints, 2 tendons
    assert out == ("wrote m.xml: 10 bodies, 18 hinges coupled in 9 pairs, 2 tendons with motors T0..T1 (ctrl = "
                   "tension, N), site 'tip', sensors t*_length, T*_tension, tip_pos, tip_quat, keyframe 'straight'\n")
    assert (m.n_disks, m.n_joints, m.n_tendons) == (10, 9, 2)
    out = ok(capsys, "export-mjcf", "paper-1", "-o", "m.xml", "--meshes")
    assert seen[1]["meshes"] is True and seen[1]["contacts"] is False and out.endswith("keyframe 'straight'; mesh geoms\n")
    out = ok(capsys, "export-mjcf", "paper-1", "-o", "m.xml", "--contacts")
    assert seen[2]["contacts"] is True and out.endswith("; mesh geoms, contacts between non-adjacent disks\n")
    e = _elastic_file(tmp_path)
    out = ok(capsys, "export-mjcf", str(e), "-o", "e.xml", "--actuation", "displacement", "--meshes")
    d = seen[3]
    assert d["actuation"] == "displacement" and d["stiffnesses"] is None and d["pretensions"] is None
    assert d["path"] == "e.xml" and d["m"] == vnlkit.load(e)
    assert d["meshes"] is True and d["contacts"] is False and d["loads"] == vnlkit.Loads()
    assert out == ("wrote e.xml: 5 bodies, 8 hinges coupled in 4 pairs, 4 elastic tension-only tendons with actuators "
                   "D0..D3 (ctrl = displacement, m, + = pulled in), site 'tip', sensors t*_length, T*_tension, "
                   "tip_pos, tip_quat, keyframe 'straight'; mesh geoms\n")
    ok(capsys, "export-mjcf", "paper-1", "-o", "e.xml", "--actuation", "displacement", "--stiffness-N-per-mm", "2,3",
       "--pretension-N", "1,0.5", "--contacts", "--gravity", "0,-9.81,0")
    d = seen[4]
    np.testing.assert_allclose(d["stiffnesses"], [2e3, 3e3], rtol=1e-15)  # N/mm -> N/m
    np.testing.assert_array_equal(d["pretensions"], [1.0, 0.5])
    assert d["contacts"] is True and d["loads"] == vnlkit.Loads(gravity=(0, -9.81, 0))
    assert bad(capsys, "export-mjcf", "paper-1", "-o", "e.xml", "--stiffness-N-per-mm", "2,3") == \
        "--stiffness-N-per-mm and --pretension-N apply only with --actuation displacement"


def test_export_urdf_and_ros_pass_their_options(capsys, monkeypatch):
    import vnlkit.ros
    import vnlkit.sim

    seen = []
    monkeypatch.setattr(vnlkit.sim, "export_urdf", lambda m, path: seen.append((m.name, path)))
    m = vnlkit.load("paper-6")
    assert ok(capsys, "export-urdf", "paper-6", "-o", "r.urdf") == \
        f"wrote r.urdf: {m.n_disks} disk links, {m.n_joints} rolling joints as revolute + mimic pairs\n"
    assert seen == [("paper-6", "r.urdf")]
    info = {"package": "pk", "files": ["a", "b", "c"], "links": 11, "mass_kg": 0.0123456789}
    calls = []
    monkeypatch.setattr(vnlkit.ros, "export_ros", lambda m, out, **kw: calls.append(dict(m=m, out=out, **kw)) or info)
    out = ok(capsys, "export-ros", "paper-6", "-o", "pkg")
    assert calls[0]["out"] == "pkg" and calls[0]["m"].name == "paper-6"
    assert {k: v for k, v in calls[0].items() if k not in ("m", "out")} == dict(
        package_name=None, hole_diameter=pytest.approx(0.8e-3, rel=1e-15), overwrite=False, maintainer="vnlkit",
        email="vnlkit@localhost", license="MIT")  # the defaults of vnlkit.ros.export_ros, hole 0.8 mm
    assert out.splitlines() == [
        f"wrote pkg: ROS 2 package pk (3 files), 11 links with inertials (12.3457 g), {m.n_joints} rolling joints "
        f"as j{{k}}a + j{{k}}b (mimic), q(j{{k}}a) + q(j{{k}}b) = phi_k",
        "  colcon build --packages-select pk && ros2 launch pk display.launch.py"]
    ok(capsys, "export-ros", "paper-6", "-o", "pkg", "--package-name", "snake", "--hole-mm", "1.5", "--overwrite",
       "--maintainer", "me", "--email", "me@x", "--license", "BSD-3-Clause")
    assert {k: v for k, v in calls[1].items() if k not in ("m", "out")} == dict(
        package_name="snake", hole_diameter=pytest.approx(1.5e-3, rel=1e-15), overwrite=True, maintainer="me",
        email="me@x", license="BSD-3-Clause")
    assert bad(capsys, "export-ros", "paper-6", "-o", "pkg", "--hole-mm", "0") == "--hole-mm: must be positive, got 0"
    assert bad(capsys, "export-ros", "paper-6", "-o", "pkg", "--hole-mm", "nan") == \
        "--hole-mm: must be positive, got nan"


def test_cad_reports_every_file(capsys, monkeypatch):
    import vnlkit.cad

    seen = []
    report = [{"file": "disk-0.stl", "disks": [0], "watertight": True, "volume_mm3": 123.456, "extents_mm": [10, 10, 6]},
              {"file": "disk-1.stl", "disks": [1, 2], "watertight": False, "volume_mm3": 7.0,
               "extents_mm": [1.23456, 2, 3]}]
    monkeypatch.setattr(vnlkit.cad, "write_disks",
                        lambda m, out, hole_diameter: seen.append((m.name, out, hole_diameter)) or report)
    assert ok(capsys, "cad", "paper-1", "-o", "d").splitlines() == [
        "wrote d/disk-0.stl: disks [0], watertight True, 123.46 mm^3, extents 10.000, 10.000, 6.000 mm",
        "wrote d/disk-1.stl: disks [1, 2], watertight False, 7.00 mm^3, extents 1.235, 2.000, 3.000 mm",
        "wrote d/disks.json"]
    assert seen == [("paper-1", "d", pytest.approx(0.8e-3, rel=1e-15))]  # the default 0.8 mm, in m
    assert bad(capsys, "cad", "paper-1", "-o", "d", "--hole-mm", "0") == "--hole-mm: must be positive, got 0"
    assert bad(capsys, "cad", "paper-1", "-o", "d", "--hole-mm", "nan") == "--hole-mm: must be positive, got nan"


# ---------------------------------------------------------------------------------------------- solve's table
T6 = [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5]  # paper-6, Table I case 3


def _expected_table(m, T, res):
    """The readable form of ``solve`` built from the API's result: the digits each column states."""
    lines = [f"{m.name or 'manipulator'}: {m.n_disks} disks, {m.n_joints} joints, {m.n_tendons} tendons",
             "tensions (N): " + ", ".join(f"{t:g}" for t in T)]
    rows = []
    for k in range(m.n_joints):
        n, mu = res.contact_normal_forces[k], res.required_contact_friction[k]
        angle = f"{math.degrees(res.joint_angles[k]):.4f}"
        rows.append([str(k + 1), f"{math.degrees(m.joint_orientations[k]):.1f}",
                     "0.0000" if angle == "-0.0000" else angle, f"{math.degrees(m.contact_range[k]):.1f}",
                     f"{np.linalg.norm(res.contact_forces[k]):.4f}",
                     f"{np.linalg.norm(res.contact_moments[k]) * 1e3:.4f}",
                     "0.0000" if f"{n:.4f}" == "-0.0000" else f"{n:.4f}",
                     "lift-off" if n < 0 else ("-" if not np.isfinite(mu) else f"{mu:.4f}")])
    return lines, rows


def _check_solve_table(out, m, T, res):
    lines, rows = _expected_table(m, T, res)
    got = out.splitlines()
    assert got[:2] == lines
    i = next(q for q, ln in enumerate(got) if ln.startswith("joint  theta"))
    assert re.split(r"\s{2,}", got[i].strip()) == ["joint", "theta (deg)", "angle (deg)", "range +/- (deg)",
                                                  "|contact force| (N)", "|contact moment| (N mm)",
                                                  "normal force (N)", "friction needed"]
    assert set(got[i + 1].replace(" ", "")) == {"-"}
    assert [ln.split() for ln in got[i + 2:i + 2 + m.n_joints]] == rows
    return got[2:i], got[i + 2 + m.n_joints:]  # the lines before the table, and after it


def _check_pose(after, res):
    p, R = res.tip_pose[:3, 3] * 1e3, res.tip_pose[:3, :3]
    words = after[0].split()
    x, y, z = words[4::2]
    assert after[0].startswith("tip position (mm): x ") and words[5] == "y" and words[7] == "z"
    np.testing.assert_allclose([float(x), float(y), float(z)], p, atol=5e-5)  # 4 decimals, mm
    from scipy.spatial.transform import Rotation

    rpy = Rotation.from_matrix(R).as_euler("xyz", degrees=True)  # R = Rz(yaw) Ry(pitch) Rx(roll)
    words = after[1].split()
    assert words[:3] == ["tip", "orientation:", "roll"] and words[4] == "pitch" and words[6] == "yaw"
    np.testing.assert_allclose([float(words[3]), float(words[5]), float(words[7])], rpy, atol=5e-5)
    assert after[1].endswith(f"deg (R = Rz(yaw) Ry(pitch) Rx(roll)); tip axis "
                             f"{math.degrees(math.acos(R[2, 2])):.4f} deg from world z")
    for q in range(3):
        assert after[2 + q].startswith("  [") and after[2 + q].endswith("]")
        np.testing.assert_allclose([float(v) for v in after[2 + q][3:-1].split()], R[q], atol=5e-7)  # 6 decimals
    assert after[5] == f"clearance between non-adjacent disks (mm): {res.clearance * 1e3:.4f}"
    return after[6:]


def test_solve_table_is_the_api_in_3d(capsys):
    m = vnlkit.load("paper-6")
    res = vnlkit.solve(m, T6, kernel="numpy")
    before, after = _check_solve_table(ok(capsys, "solve", "paper-6", "--tensions", ",".join(map(str, T6))), m, T6, res)
    assert before == [] and np.ptp(m.joint_orientations) > 1 and np.abs(res.joint_angles).min() > 1e-3
    assert _check_pose(after, res) == []  # no warning: valid, no collision, no lift-off, stable


def test_solve_table_with_loads(capsys):
    m = vnlkit.load("paper-1")
    g = vnlkit.Loads(gravity=(0, -9.81, 0))
    res = vnlkit.solve(m, [1, 1], loads=g, kernel="numpy")
    before, after = _check_solve_table(ok(capsys, "solve", "paper-1", "--tensions", "1,1", "--gravity", "0,-9.81,0"),
                                       m, [1, 1], res)
    assert before == [f"loads: gravity [0.0, -9.81, 0.0] m/s^2, tip force [0.0, 0.0, 0.0] N, tip moment [0.0, 0.0, "
                      f"0.0] N m; Newton: {int(res.iterations)} iterations, residual {float(res.residual):.2e} N m"]
    assert res.iterations > 0 and _check_pose(after, res) == []


def test_solve_table_with_friction(capsys):
    """The coefficients, the sliding directions and every span's tension."""
    m = vnlkit.load("paper-1")
    res = vnlkit.solve(m, [2, 1], friction=0.1, kernel="numpy")
    before, after = _check_solve_table(ok(capsys, "solve", "paper-1", "--tensions", "2,1", "--friction", "0.1"),
                                       m, [2, 1], res)
    assert before[0] == "friction: 0.1, 0.1; sliding (+1 toward the actuator): " + ", ".join(
        f"{int(s):+d}" for s in res.sliding)
    assert res.sliding.tolist() == [1, -1]
    for j in range(2):
        e = int(m.tendon_end_disks[j])
        assert before[1 + j].startswith(f"  tendon {j}: span tensions (N) joint 1 .. {e}: ")
        np.testing.assert_allclose([float(v) for v in before[1 + j].split(":")[-1].split()], res.span_tensions[j, :e],
                                   rtol=5e-4)  # 4 significant digits
    assert len(before) == 3 and _check_pose(after, res) == []


def test_solve_table_warnings(capsys):
    m = vnlkit.load("paper-1")
    # a self-collision (paper-1 at (3, 1) N: disks 0 and 9 meet, test_feasibility.py)
    res = vnlkit.solve(m, [3, 1], kernel="numpy")
    _, after = _check_solve_table(ok(capsys, "solve", "paper-1", "--tensions", "3,1"), m, [3, 1], res)
    assert _check_pose(after, res) == [f"warning: self-collision: disks 0, 9 overlap a non-adjacent disk (clearance "
                                       f"{res.clearance * 1e3:.4f} mm)"]
    # lift-off: a tip force pulling along the axis, 3 N > the tensions' 2 N
    tf = vnlkit.Loads(tip_force=(0, 0, 3))
    res = vnlkit.solve(m, [1, 1], loads=tf, kernel="numpy")
    _, after = _check_solve_table(ok(capsys, "solve", "paper-1", "--tensions", "1,1", "--tip-force", "0,0,3"),
                                  m, [1, 1], res)
    assert _check_pose(after, res) == ["warning: contact separation at joint(s) 1, 2, 3, 4, 5, 6, 7, 8, 9: the contact "
                                       "force would pull the disks apart (negative normal force)"]
    # unstable: 3 N pushing the straight shape down its axis (it buckles)
    res = vnlkit.solve(m, [1, 1], loads=vnlkit.Loads(tip_force=(0, 0, -3)), kernel="numpy")
    _, after = _check_solve_table(ok(capsys, "solve", "paper-1", "--tensions", "1,1", "--tip-force", "0,0,-3"),
                                  m, [1, 1], res)
    assert not res.stable and _check_pose(after, res) == [
        f"warning: unstable equilibrium (smallest stiffness eigenvalue {float(res.min_eigenvalue):.3g} N m/rad)"]


def test_solve_table_of_a_flagged_row_says_why_and_prints_no_pose(capsys, tmp_path):
    # 5 N across a 2-joint arm held by 1 N each: bent beyond the contact range (flagged, NaN), in 76 iterations
    p = tmp_path / "two.toml"
    p.write_text('name = "two"\n[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\nfirst_angle_deg = 90\n')
    m = vnlkit.load(p)
    res = vnlkit.solve(m, [1, 1], loads=vnlkit.Loads(tip_force=(0, 5, 0)), kernel="numpy")
    assert not res.valid
    _, after = _check_solve_table(ok(capsys, "solve", str(p), "--tensions", "1,1", "--tip-force", "0,5,0"),
                                  m, [1, 1], res)
    assert after == ["warning: " + "; ".join(msg for _, msg in res.errors())]
    d = json.loads(ok(capsys, "solve", str(p), "--tensions", "1,1", "--tip-force", "0,5,0", "--json"))
    assert d["valid"] is False and d["status"] == int(res.status) != 0
    assert d["tip_rotation_vector_rad"] == [None] * 3 and d["tip_rpy_deg"] == [None] * 3
    assert d["joint_angles_rad"] == [None] * 2


def test_solve_table_of_a_nameless_file(capsys, tmp_path):
    p = tmp_path / "noname.toml"
    p.write_text("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\nfirst_angle_deg = 90\n")
    m = vnlkit.load(p)
    assert m.name == ""
    res = vnlkit.solve(m, [2, 1], kernel="numpy")
    _, after = _check_solve_table(ok(capsys, "solve", str(p), "--tensions", "2,1"), m, [2, 1], res)
    assert _check_pose(after, res) == []


# ---------------------------------------------------------------------------------------------- solve --displacements-mm
D_MM = [1, -1, -0.8, -1]  # tendons 1 and 3 pushed out past their pretension stretch (1 N / 2 N/mm): slack


def test_solve_displacements_json_is_the_api(capsys, tmp_path):
    e = _elastic_file(tmp_path)
    ref = vnlkit.solve_displacements(e, np.array(D_MM) * 1e-3)
    d = json.loads(ok(capsys, "solve", str(e), "--displacements-mm", _csv(D_MM), "--json"))
    assert d["schema"] == "vnlkit.solve" and d["manipulator"] == "e" and d["valid"] is True
    np.testing.assert_allclose(d["tensions_N"], ref.tensions, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d["joint_angles_rad"], ref.joint_angles, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d["tip_position_mm"], ref.tip_pose[:3, 3] * 1e3, rtol=1e-12)
    assert d["displacements_mm"] == pytest.approx(D_MM, rel=1e-15) and d["slack"] == [False, True, False, True]
    assert d["tendon_stiffnesses_N_per_mm"] == pytest.approx([2.0] * 4, rel=1e-15) and d["pretensions_N"] == [1.0] * 4
    assert d["converged"] is True and d["iterations"] == int(ref.iterations) > 0
    assert d["residual_Nm"] == pytest.approx(float(ref.residual), abs=1e-15)
    assert d["loads"] == {"gravity_m_s2": [0, 0, 0], "tip_force_N": [0, 0, 0], "tip_moment_Nm": [0, 0, 0]}
    # flags: the stiffness N/mm -> N/m, the pretension and the loads reach solve_displacements
    L = vnlkit.Loads(gravity=(0, 0, -9.81), tip_force=(0.01, 0, 0))
    ref = vnlkit.solve_displacements("paper-1", [0.5e-3, -0.2e-3], stiffnesses=[3e3, 1e3], pretensions=[1.0, 0.5],
                                     loads=L)
    d = json.loads(ok(capsys, "solve", "paper-1", "--displacements-mm", "0.5,-0.2", "--stiffness-N-per-mm", "3,1",
                      "--pretension-N", "1,0.5", "--gravity", "0,0,-9.81", "--tip-force", "0.01,0,0", "--json"))
    np.testing.assert_allclose(d["joint_angles_rad"], ref.joint_angles, rtol=1e-10, atol=1e-13)
    assert d["tendon_stiffnesses_N_per_mm"] == pytest.approx([3.0, 1.0], rel=1e-15)
    assert d["pretensions_N"] == [1.0, 0.5]
    assert d["loads"] == {"gravity_m_s2": [0, 0, -9.81], "tip_force_N": [0.01, 0, 0], "tip_moment_Nm": [0, 0, 0]}


def test_solve_displacements_table_is_the_api(capsys, tmp_path):
    e = _elastic_file(tmp_path)
    m = vnlkit.load(e)
    ref = vnlkit.solve_displacements(m, np.array(D_MM) * 1e-3)
    out = ok(capsys, "solve", str(e), "--displacements-mm", _csv(D_MM))
    first, rest = out.split("\n", 1)
    assert first == (f"displacements (mm): 1, -1, -0.8, -1; slack tendons: 1, 3; Newton: {int(ref.iterations)} "
                     f"iterations, residual {float(ref.residual):.2e} N m")
    T = [float(f"{t:g}") for t in ref.tensions]  # the table prints %g of the solved tensions
    lines, rows = _expected_table(m, ref.tensions, ref)
    assert rest.splitlines()[:2] == lines and "tip position (mm)" in rest and T[1] == T[3] == 0.0
    out = ok(capsys, "solve", str(e), "--displacements-mm", "1,1,1,1")
    assert out.startswith("displacements (mm): 1, 1, 1, 1; slack tendons: none; Newton: ")


def test_solve_displacements_undefined_angles(capsys, tmp_path):
    e = _elastic_file(tmp_path)
    ref = vnlkit.solve_displacements(e, [-1e-3] * 4)
    assert not ref.valid and ref.slack.all()
    msg = "; ".join(m for _, m in ref.errors())
    assert ok(capsys, "solve", str(e), "--displacements-mm", "-1,-1,-1,-1").splitlines() == [
        "e: 5 disks, 4 joints, 4 tendons", "displacements (mm): -1, -1, -1, -1",
        "tensions (N): 0, 0, 0, 0; slack: 0, 1, 2, 3",
        "joint angles (deg): undefined, undefined, undefined, undefined", f"warning: {msg}"]
    d = json.loads(ok(capsys, "solve", str(e), "--displacements-mm", "-1,-1,-1,-1", "--json"))
    assert list(d)[3:] == ["manipulator", "tensions_N", "joint_angles_deg", "joint_angles_rad", "status", "valid",
                           "error", "method", "displacements_mm", "slack", "tendon_stiffnesses_N_per_mm",
                           "pretensions_N", "converged", "iterations", "residual_Nm", "loads"]
    assert d["manipulator"] == "e" and d["tensions_N"] == [0.0] * 4 and d["joint_angles_deg"] == [None] * 4
    assert d["joint_angles_rad"] == [None] * 4 and d["status"] == int(ref.status) and d["valid"] is False
    assert d["error"] == msg and d["method"] == ref.method == "displacement" and d["slack"] == [True] * 4
    assert d["displacements_mm"] == [-1.0] * 4 and d["converged"] is bool(ref.converged)
    assert d["iterations"] == int(ref.iterations) and d["residual_Nm"] == float(ref.residual)
    assert d["tendon_stiffnesses_N_per_mm"] == pytest.approx([2.0] * 4, rel=1e-15)


def test_solve_displacements_bad_input(capsys, tmp_path):
    e = str(_elastic_file(tmp_path))
    assert bad(capsys, "solve", e, "--displacements-mm", "1,1") == \
        "--displacements-mm: e has 4 tendons, got 2 displacements ('1,1')"
    assert bad(capsys, "solve", e, "--displacements-mm", "1,1,1,1", "--stiffness-N-per-mm", "1") == \
        "--stiffness-N-per-mm: e has 4 tendons, got 1 stiffnesses ('1')"
    assert bad(capsys, "solve", e, "--displacements-mm", "1,1,1,1", "--pretension-N", "1,2") == \
        "--pretension-N: e has 4 tendons, got 2 pretensions ('1,2')"
    assert bad(capsys, "solve", e, "--tensions", "1,1,1,1", "--stiffness-N-per-mm", "1,1,1,1") == \
        "--stiffness-N-per-mm and --pretension-N apply only with --displacements-mm"
    assert bad(capsys, "solve", e, "--tensions", "1,1,1,1", "--pretension-N", "1,1,1,1") == \
        "--stiffness-N-per-mm and --pretension-N apply only with --displacements-mm"
    assert bad(capsys, "solve", e, "--displacements-mm", "1,1,1,1", "--friction", "-1") == \
        "--friction: coefficients must be >= 0, got '-1'"


# ---------------------------------------------------------------------------------------------- show
FACED = """name = "faced"
[base]
mass_g = 2.0
[[segments]]
joints = 2
disk_length_mm = 2.0
orientations_deg = [30.0, 120.0]
lower_face = { ellipse_mm = [6.5, 5.0] }
upper_face = { radius_mm = 7.0 }
disk_mass_g = 1.5
[[segments.tendon_sets]]
count = 3
friction = 0.15
[loads]
gravity_m_s2 = [0.0, 0.0, -9.81]
tip_force_N = [0.0, 0.01, 0.0]
"""


def _cells(line):
    return re.split(r"\s{2,}", line.strip())


def test_show_json_is_the_manipulator(capsys, tmp_path):
    for src in ("paper-6", "faced"):
        if src == "faced":
            src = tmp_path / "faced.toml"
            src.write_text(FACED)
        m = vnlkit.load(src)
        d = json.loads(ok(capsys, "show", str(src), "--json"))
        assert (d["name"], d["n_disks"], d["n_joints"], d["n_tendons"]) == (m.name, m.n_disks, m.n_joints, m.n_tendons)
        assert d["straight_length_mm"] == pytest.approx(m.straight_length * 1e3, rel=1e-15)
        assert d["mass_source"] == m.mass_note
        np.testing.assert_allclose([x["length_mm"] for x in d["disks"]], m.disk_lengths * 1e3, rtol=1e-15)
        np.testing.assert_allclose([x["radius_mm"] for x in d["disks"]], m.disk_radii * 1e3, rtol=1e-15)
        np.testing.assert_allclose([x["mass_g"] for x in d["disks"]], m.masses * 1e3, rtol=1e-15)
        np.testing.assert_allclose([x["orientation_deg"] for x in d["joints"]], np.degrees(m.joint_orientations),
                                   rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose([x["contact_range_deg"] for x in d["joints"]], np.degrees(m.contact_range),
                                   rtol=1e-15)
        for x, js, r in zip(d["joints"], m.joint_shapes, m.curve_radii):
            assert x["lower_face"] == json.loads(json.dumps(js.lower.mapping()))
            assert x["upper_face"] == json.loads(json.dumps(js.upper.mapping()))
            assert x["curve_radius_mm"] == (pytest.approx(r * 1e3, rel=1e-15) if js.equal_circles else None)
        np.testing.assert_allclose([x["angle_deg"] for x in d["tendons"]], np.degrees(m.tendon_angles), atol=1e-13)
        np.testing.assert_allclose([x["offset_mm"] for x in d["tendons"]], m.tendon_offsets * 1e3, rtol=1e-15)
        assert [x["end_disk"] for x in d["tendons"]] == m.tendon_end_disks.tolist()
        assert [x["joints_crossed"] for x in d["tendons"]] == [list(range(1, e + 1)) for e in m.tendon_end_disks]
        if m.tendon_friction is None:
            assert all("friction" not in x for x in d["tendons"])
        else:
            assert [x["friction"] for x in d["tendons"]] == m.tendon_friction.tolist()
    assert d["joints"][0]["curve_radius_mm"] is None and d["tendons"][0]["friction"] == 0.15


def test_show_table_of_equal_circles(capsys):
    m = vnlkit.load("paper-6")
    lines = ok(capsys, "show", "paper-6").splitlines()
    assert lines[0] == (f"paper-6: {m.n_disks} disks (base = disk 0, fixed), {m.n_joints} rolling joints, "
                        f"{m.n_tendons} tendons; straight length {m.straight_length * 1e3:g} mm")
    assert lines[1] == "" and _cells(lines[2]) == ["disk", "length (mm)", "radius (mm)", "mass (g)"]
    for i in range(m.n_disks):
        assert _cells(lines[4 + i]) == [str(i), f"{m.disk_lengths[i] * 1e3:g}", f"{m.disk_radii[i] * 1e3:g}",
                                        f"{m.masses[i] * 1e3:.4g}"]
    q = 4 + m.n_disks
    assert lines[q] == f"masses: {m.mass_note}" and lines[q + 1] == ""
    assert _cells(lines[q + 2]) == ["joint", "between disks", "theta (deg)", "curve radius (mm)",
                                    "contact range +/- (deg)", "tendons"]
    for k in range(m.n_joints):
        crossing = ",".join(str(j) for j in range(m.n_tendons) if m.tendon_end_disks[j] > k)
        assert _cells(lines[q + 4 + k]) == [str(k + 1), f"{k}/{k + 1}", f"{math.degrees(m.joint_orientations[k]):g}",
                                            f"{m.curve_radii[k] * 1e3:g}", f"{math.degrees(m.contact_range[k]):.2f}",
                                            crossing]
    q += 4 + m.n_joints
    assert lines[q] == "contact range: |phi| <= 2 asin(min(1, c/r)), c the smaller disk radius at the joint"
    assert lines[q + 1] == "" and _cells(lines[q + 2]) == ["tendon", "angle (deg)", "offset (mm)", "knotted on disk",
                                                          "crosses joints"]
    for j in range(m.n_tendons):
        e = int(m.tendon_end_disks[j])
        assert _cells(lines[q + 4 + j]) == [str(j), f"{math.degrees(m.tendon_angles[j]):g}",
                                            f"{m.tendon_offsets[j] * 1e3:g}", str(e), f"1-{e}"]
    assert len(lines) == q + 4 + m.n_tendons  # no loads in the file: no loads line


def test_show_table_of_faces_friction_notes_and_loads(capsys, tmp_path):
    p = tmp_path / "faced.toml"
    p.write_text(FACED)
    m = vnlkit.load(p)
    lines = ok(capsys, "show", str(p)).splitlines()
    q = 4 + m.n_disks
    assert lines[q] == "masses: file (mass_g)" == f"masses: {m.mass_note}"
    notes = m.geometry_notes()
    assert notes and lines[q + 1:q + 1 + len(notes)] == [f"note: {n}" for n in notes]
    q += 1 + len(notes)
    assert _cells(lines[q + 1])[3] == "faces (mm): lower / upper"
    for k in range(m.n_joints):
        js = m.joint_shapes[k]
        cells = _cells(lines[q + 3 + k])
        assert cells[2] == f"{math.degrees(m.joint_orientations[k]):g}" and cells[2] in ("30", "120")
        assert cells[3] == f"{js.lower.describe()} / {js.upper.describe()}" == "ellipse 6.5 x 5 / circle r 7"
    q += 3 + m.n_joints
    assert lines[q] == ("contact range: where the rolling contact (equal arcs from the two apexes) reaches either "
                        "disk's rim")
    assert _cells(lines[q + 2])[-1] == "friction"
    assert [_cells(lines[q + 4 + j])[-1] for j in range(m.n_tendons)] == [f"{v:g}" for v in m.tendon_friction]
    assert lines[-2] == ""
    assert lines[-1] == ("loads (file): gravity [0.0, 0.0, -9.81] m/s^2, tip force [0.0, 0.01, 0.0] N, tip moment "
                         "[0.0, 0.0, 0.0] N m, 0 point forces")


def test_show_of_a_nameless_file_names_the_source(capsys, tmp_path):
    p = tmp_path / "noname.toml"
    p.write_text("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\n")
    assert ok(capsys, "show", str(p)).splitlines()[0].startswith(f"{p}: 3 disks (base = disk 0, fixed)")


# ---------------------------------------------------------------------------------------------- reproduce
# the paper's Section IV: 10 disks of 12 mm (paper-1..3, 6), 9 disks (paper-4, 5)
PAPER_LENGTHS = {"paper-1": 120.0, "paper-2": 120.0, "paper-3": 120.0, "paper-4": 108.0, "paper-5": 108.0,
                 "paper-6": 120.0}


def _reproduced(name):
    from vnlkit._paper import TABLE_II

    m = vnlkit.load(name)
    cases = vnlkit.paper_cases(name)
    T = np.array([c.tensions for c in cases])
    res, rec = vnlkit.solve(m, T), vnlkit.solve(m, T, method="recursion")
    straight = float(vnlkit.solve(m, np.ones(m.n_tendons)).tip_pose[2, 3]) * 1e3
    dev = (float(np.max(np.abs(np.degrees(res.joint_angles[-1]) - np.array(TABLE_II[name]))))
           if name in TABLE_II else None)
    return m, cases, res, float(np.max(np.abs(res.joint_angles - rec.joint_angles))), straight, dev


def test_reproduce_json_is_the_api(capsys):
    d = json.loads(ok(capsys, "reproduce", "--json"))
    assert d["failures"] == 0 and [x["name"] for x in d["manipulators"]] == list(PAPER_LENGTHS)
    assert sorted(d) == ["failures", "manipulators", "schema", "schema_version", "vnlkit_version"]
    for rec in d["manipulators"]:
        m, cases, res, agree, straight, dev = _reproduced(rec["name"])
        assert rec["straight_length_mm"] == pytest.approx(straight, rel=1e-15)
        assert rec["paper_length_mm"] == PAPER_LENGTHS[rec["name"]]
        assert rec["closed_form_vs_recursion_rad"] == pytest.approx(agree, abs=1e-15)
        assert rec["table_ii_max_deviation_deg"] == (None if dev is None else pytest.approx(dev, rel=1e-12))
        assert len(rec["cases"]) == len(cases)
        for c, x, phi, pose in zip(cases, rec["cases"], res.joint_angles, res.tip_pose):
            assert x["case"] == c.case and x["tensions_N"] == list(c.tensions)
            np.testing.assert_allclose(x["joint_angles_deg"], np.degrees(phi), atol=1e-12)
            np.testing.assert_allclose(x["tip_position_mm"], pose[:3, 3] * 1e3, atol=1e-12)
            assert x["adams_angle_error_deg"] == c.adams_angle_error_deg
            assert x["adams_tip_error_mm"] == c.adams_tip_error_mm
    assert [x["table_ii_max_deviation_deg"] is None for x in d["manipulators"]] == [False] * 3 + [True] * 3


def test_reproduce_table_is_the_api(capsys):
    lines = ok(capsys, "reproduce").splitlines()
    assert lines[0] == ("Reproducing Huang et al., 'A Static Model for a Stiffness-Adjustable Snake-Like Robot' "
                        "(Tables I and II)")
    assert lines[1] == "" and lines[-1] == "all checks passed" and lines[-2] == ""
    q = 2
    for name in PAPER_LENGTHS:
        m, cases, res, agree, straight, dev = _reproduced(name)
        assert lines[q] == (f"{name}: {m.n_joints} joints, {m.n_tendons} tendons; straight length {straight:.6f} mm "
                            f"(paper: {PAPER_LENGTHS[name]:g} mm)")
        assert lines[q + 1] == "joint angles (deg), Table II layout:"
        assert lines[q + 2].split() == (["case", "tensions", "(N)"] + [str(k) for k in range(1, m.n_joints + 1)]
                                        + ["tip", "x", "(mm)", "y", "z", "Adams", "dev.", "(deg/mm)"])
        for i, (c, phi, pose) in enumerate(zip(cases, res.joint_angles, res.tip_pose)):
            row = lines[q + 4 + i].split()
            assert row[:2] == [str(c.case), ",".join(f"{t:g}" for t in c.tensions)]
            assert row[2:-1] == [_fx(v, 2) for v in np.r_[np.degrees(phi), pose[:3, 3] * 1e3]]  # 2 decimals
            assert "-0.00" not in row and row[-1] == f"{c.adams_angle_error_deg}/{c.adams_tip_error_mm}"
        q += 4 + len(cases)
        assert lines[q] == f"closed form vs recursion: max |difference| {agree:.1e} rad"
        if dev is not None:
            q += 1
            assert lines[q] == (f"Table II row {name[-1]} (last case): max deviation {dev:.4f} deg PASS "
                                f"(printed to 0.01 deg)")
        assert lines[q + 1] == ""
        q += 2


def test_reproduce_counts_every_failed_check(capsys, monkeypatch):
    import vnlkit._paper
    import vnlkit._solve

    real = vnlkit._solve.solve

    def off(m, T, method="auto", **kw):  # recursion off by 2e-12 rad (> 1e-12); the straight tip 2e-12 m = 2e-9 mm long
        res = real(m, T, method=method, **kw)
        if method == "recursion":
            return SimpleNamespace(joint_angles=res.joint_angles + 2e-12)  # all the command reads of it
        if np.ndim(T) == 1:
            pose = res.tip_pose.copy()
            pose[2, 3] += 2e-12
            return SimpleNamespace(tip_pose=pose)
        return res

    monkeypatch.setattr(vnlkit._solve, "solve", off)
    code, out, _ = run(capsys, "reproduce")
    assert code == 1 and out.splitlines()[-1] == "12 check(s) FAILED"  # 6 lengths, 6 comparisons
    monkeypatch.setattr(vnlkit._solve, "solve", real)
    table = dict(vnlkit._paper.TABLE_II)
    table["paper-2"] = tuple(v + 0.0051 for v in table["paper-2"])  # past the printed 0.005 deg
    monkeypatch.setattr(vnlkit._paper, "TABLE_II", table)
    code, out, _ = run(capsys, "reproduce")
    assert code == 1 and out.splitlines()[-1] == "1 check(s) FAILED"
    assert "Table II row 2 (last case): max deviation " in out and " deg FAIL (printed to 0.01 deg)" in out
    code, out, _ = run(capsys, "reproduce", "--json")
    assert code == 1 and json.loads(out)["failures"] == 1
    # a deviation of exactly the printed 0.005 deg passes (the bound is 0.005 + 1e-9 for the round-off)
    last = np.degrees(vnlkit.solve("paper-2", vnlkit.paper_cases("paper-2")[-1].tensions).joint_angles)
    table["paper-2"] = tuple(last + 0.005)
    code, out, _ = run(capsys, "reproduce")
    assert code == 0 and "Table II row 2 (last case): max deviation 0.0050 deg PASS" in out


def test_reproduce_plots(capsys, monkeypatch, tmp_path):
    import vnlkit.viz

    seen = []
    monkeypatch.setattr(vnlkit.viz, "reproduce_plots", lambda d: seen.append(d) or [tmp_path / "a.png", "b.png"])
    out = ok(capsys, "reproduce", "--plots", "figs")
    assert seen == ["figs"] and out.splitlines()[-2:] == [f"wrote {tmp_path / 'a.png'}", "wrote b.png"]


# ---------------------------------------------------------------------------------------------- stiffness, estimate
def _floats_in(line):
    return [float(x) for x in re.findall(r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?", line)]


def _check_stiffness_table(out, name, T, loads=None):
    K = vnlkit.joint_stiffness(name, T, loads=loads)
    C = vnlkit.tip_compliance(name, T, loads=loads)
    dirs = vnlkit.compliance_directions(C)
    lines = out.splitlines()
    assert lines[0] == f"{name}: tensions (N) " + ", ".join(f"{t:g}" for t in T)
    assert lines[1] == "joint stiffness K (N m/rad), the potential's Hessian:"
    n = K.shape[0]
    if loads is None:
        assert lines[2].startswith("  diagonal (joints decouple without loads): ")
        np.testing.assert_allclose(_floats_in(lines[2].split(":")[1]), np.diag(K), rtol=5e-6)
        q = 3
    else:
        assert np.abs(K - np.diag(np.diag(K))).max() > 1e-6  # loads couple the joints: the whole matrix
        # the same call as the command's: the same doubles, so the same text (4 significant decimals, sign column)
        assert lines[2:2 + n] == ["  [" + "  ".join(f"{v: .4e}" for v in row) + "]" for row in K]
        q = 2 + n
    assert lines[q] == "tip compliance C, [force N; moment N m] -> [displacement m; rotation rad], world frame:"
    assert lines[q + 1:q + 7] == ["  [" + "  ".join(f"{v: .4e}" for v in row) + "]" for row in C]
    q += 7
    assert lines[q] == "principal directions of the tip's force -> displacement compliance (world frame):"
    for i, (lam, v) in enumerate(zip(dirs.compliances, dirs.directions.T)):
        head = f"  [{v[0]: .4f} {v[1]: .4f} {v[2]: .4f}]  "
        tag = "rigid" if lam == 0 else f"{lam * 1e3:.6g} mm/N  (stiffness {1 / lam:.6g} N/m)"
        assert lines[q + 1 + i] == head + tag
    q += 4
    assert lines[q] == (f"stiffest compliant direction: {np.round(dirs.stiffest, 4).tolist()}; softest: "
                        f"{np.round(dirs.softest, 4).tolist()}")
    return lines[q + 1:], dirs


def test_stiffness_table_of_a_planar_arm_names_the_rigid_direction(capsys):
    rest, dirs = _check_stiffness_table(ok(capsys, "stiffness", "paper-1", "--tensions", "2,1"), "paper-1", [2, 1])
    assert dirs.rigid.shape[1] == 1 and dirs.compliances[0] == 0  # x: paper-1 bends in the y-z plane only
    assert rest == ["directions no tension can stiffen or soften (carried by the rigid contacts, rigid in this model): "
                    + "; ".join(str(np.round(v, 4).tolist()) for v in dirs.rigid.T)]


def test_stiffness_table_with_loads_prints_the_whole_matrix(capsys):
    g = vnlkit.Loads(gravity=(0, 0, -9.81))
    rest, dirs = _check_stiffness_table(ok(capsys, "stiffness", "paper-6", "--tensions", _csv(T6), "--gravity",
                                           "0,0,-9.81"), "paper-6", T6, g)
    assert dirs.rigid.shape[1] == 0 and rest == [
        "directions no tension can stiffen: none -- every tip direction is compliant, and scaling every tension by s "
        "divides the compliance by s"]
    d = json.loads(ok(capsys, "stiffness", "paper-1", "--tensions", "2,1", "--json"))
    assert d["tensions_N"] == [2.0, 1.0] and d["tip_compliance_units"] == (
        "rows/cols [force N (3); moment N m (3)] -> [displacement m (3); rotation rad (3)]")
    np.testing.assert_allclose(d["rigid_directions"], [[1.0, 0.0, 0.0]], atol=1e-12)


def test_estimate_table_with_moment_and_unobservable_directions(capsys, tmp_path):
    phi = np.radians([-5.0] * 9)
    est = vnlkit.estimate_tip_force("paper-1", [1, 1], phi)  # planar: x forces make no joint moment
    lines = ok(capsys, "estimate", "paper-1", "--tensions", "1,1", "--angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5").splitlines()
    assert lines[0] == "tip force (N, world): " + ", ".join(f"{v:.6g}" for v in est.force)
    assert lines[1] == "tip moment (N m, world): " + ", ".join(f"{v:.6g}" for v in est.moment)
    assert est.unobservable.shape[1] > 0
    assert lines[2] == ("unobservable wrench directions (make no joint moment): "
                        + "; ".join(str(np.round(v, 4).tolist()) for v in est.unobservable.T))
    assert lines[3] == f"joint-moment residual {est.residual:.3e} N m" and len(lines) == 4
    d = json.loads(ok(capsys, "estimate", "paper-1", "--tensions", "1,1", "--angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5",
                      "--json"))
    np.testing.assert_allclose(d["tip_moment_Nm"], est.moment, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(d["unobservable_directions"], est.unobservable.T, atol=1e-12)
    assert d["residual_Nm"] == pytest.approx(est.residual, abs=1e-15)
    # directions with digits beyond the 4 printed (a 2-joint arm, its tendons at 45 deg)
    p = tmp_path / "r45.toml"
    p.write_text('name = "r45"\n[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\nfirst_angle_deg = 45\n')
    est = vnlkit.estimate_tip_force(p, [1, 1], np.radians([-5.0, -5.0]))
    line = ok(capsys, "estimate", str(p), "--tensions", "1,1", "--angles-deg=-5,-5").splitlines()[2]
    assert line == ("unobservable wrench directions (make no joint moment): "
                    + "; ".join(str(np.round(v, 4).tolist()) for v in est.unobservable.T))
    assert np.round(est.unobservable, 4).tolist() != np.round(est.unobservable, 5).tolist()
    est = vnlkit.estimate_tip_force("paper-6", T6, np.radians(np.full(9, 3.0)), moment=False)
    lines = ok(capsys, "estimate", "paper-6", "--tensions", _csv(T6), "--angles-deg", "3,3,3,3,3,3,3,3,3",
               "--force-only").splitlines()
    assert est.unobservable.shape[1] == 0 and len(lines) == 2  # 3D: every force seen; no moment line
    assert lines[1] == f"joint-moment residual {est.residual:.3e} N m"
    assert bad(capsys, "estimate", "paper-1", "--tensions", "1,1", "--angles-deg", "1,2") == \
        "--angles-deg: expected 9 numbers, got 2 ('1,2')"


# ---------------------------------------------------------------------------------------------- inverse
ANGLES = "--angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5"


def _p1_target():
    return vnlkit.solve("paper-1", [1.0, 0.5]).tip_pose[:3, 3]  # reachable: a planar arm's own tip (m)


def test_inverse_angles_table(capsys):
    phi = np.radians([-5.0] * 9)
    T = vnlkit.tensions_for_angles("paper-1", phi, min_tension=0.1)
    res = vnlkit.solve("paper-1", T)
    lines = ok(capsys, "inverse", "paper-1", ANGLES).splitlines()
    assert lines[0] == "paper-1: tensions (N) " + ", ".join(f"{t:.6g}" for t in T)
    assert lines[1] == "joint angles (deg): " + ", ".join(["-5.0000"] * 9)
    np.testing.assert_allclose(_floats_in(lines[2].split(":")[1]), res.tip_pose[:3, 3] * 1e3, atol=5e-5)
    assert lines[2].startswith("tip position (mm): 0.0000, ")
    err = float(np.abs(res.joint_angles - phi).max())
    assert lines[3] == f"forward check: max joint-angle error {err:.2e} rad" and len(lines) == 4
    d = json.loads(ok(capsys, "inverse", "paper-1", ANGLES, "--stiffness", "0.02", "--json"))
    np.testing.assert_allclose(d["tensions_N"], vnlkit.tensions_for_angles("paper-1", phi, min_tension=0.1,
                                                                           stiffness=[0.02]), rtol=1e-12)


def test_inverse_tip_table_and_orientation(capsys):
    p = _p1_target()
    sol = vnlkit.tensions_for_tip("paper-1", p, min_tension=0.1)
    lines = ok(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3)).splitlines()
    assert lines[0] == "paper-1: tensions (N) " + ", ".join(f"{t:.6g}" for t in sol.tensions)
    assert lines[3] == (f"position error {sol.position_error * 1e3:.3e} mm, orientation error "
                        f"{np.degrees(sol.orientation_error):.3e} deg, reachable: True") and len(lines) == 4
    d = json.loads(ok(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3), "--json"))
    assert d["forward_solves"] == sol.nfev and np.allclose(d["tip_pose_m"], sol.tip_pose, rtol=0, atol=1e-15)
    assert d["orientation_error_deg"] == pytest.approx(np.degrees(sol.orientation_error), abs=1e-12)
    # --rpy-deg reaches tensions_for_tip as the rotation R = Rz(yaw) Ry(pitch) Rx(roll)
    from scipy.spatial.transform import Rotation

    R = vnlkit.solve("paper-1", [1.0, 0.5]).tip_pose[:3, :3]
    rpy = Rotation.from_matrix(R).as_euler("xyz", degrees=True)
    sol = vnlkit.tensions_for_tip("paper-1", p, R, min_tension=0.1)
    d = json.loads(ok(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3), "--rpy-deg", _csv(rpy), "--json"))
    np.testing.assert_allclose(d["tensions_N"], sol.tensions, rtol=1e-9)
    assert d["reachable"] is True and d["orientation_error_deg"] < 1e-4


def test_inverse_unreachable_tip_message_is_the_api(capsys):
    sol = vnlkit.tensions_for_tip("paper-1", np.array([0.05, 0.05, 0.05]), min_tension=0.3)
    err = bad(capsys, "inverse", "paper-1", "--tip-mm", "50,50,50", "--min-tension", "0.3")
    assert err == ("the tip target (50, 50, 50) mm is not reachable with this tendon layout and every tension >= 0.3 N; "
                   "nearest reachable tip position (mm): ["
                   + ", ".join(f"{v:.4f}" for v in sol.tip_pose[:3, 3] * 1e3)
                   + f"] (error {sol.position_error * 1e3:.4g} mm, {np.degrees(sol.orientation_error):.4g} deg) with "
                   "tensions (N) [" + ", ".join(f"{t:.6g}" for t in sol.tensions) + "]")


def test_inverse_bad_input(capsys):
    assert bad(capsys, "inverse", "paper-1") == "give exactly one of --angles-deg and --tip-mm"
    assert bad(capsys, "inverse", "paper-1", ANGLES, "--tip-mm", "0,0,100") == \
        "give exactly one of --angles-deg and --tip-mm"
    assert bad(capsys, "inverse", "paper-1", ANGLES, "--min-tension", "-0.5") == "--min-tension: must be >= 0, got -0.5"
    assert bad(capsys, "inverse", "paper-1", ANGLES, "--stiffness", "1,2") == "--stiffness: give 1 or 9 values, got 2"
    assert bad(capsys, "inverse", "paper-1", "--tip-mm", "0,100") == "--tip-mm: expected 3 numbers, got 2 ('0,100')"
    assert bad(capsys, "inverse", "paper-1", ANGLES, "--displacements", "--min-tension", "-1",
               "--stiffness-N-per-mm", "2,2") == "--min-tension: must be >= 0, got -1"
    assert bad(capsys, "inverse", "paper-1", ANGLES, "--stiffness-N-per-mm", "2,2") == \
        "--stiffness-N-per-mm and --pretension-N apply only with --displacements"
    assert bad(capsys, "inverse", "paper-1", ANGLES, "--displacements", "--stiffness-N-per-mm", "2,2",
               "--pretension-N", "1,-1") == "--pretension-N: every pretension must be >= 0, got '1,-1'"
    ok(capsys, "inverse", "paper-1", ANGLES, "--min-tension", "0", "--stiffness", "0.02")  # 0 N is allowed


def test_inverse_displacements_tables(capsys):
    k = [2e3, 2e3]
    phi = np.radians([-5.0] * 9)
    sol = vnlkit.displacements_for_angles("paper-1", phi, min_tension=0.1, stiffnesses=k)
    back = vnlkit.solve_displacements("paper-1", sol.displacements, stiffnesses=k)
    lines = ok(capsys, "inverse", "paper-1", ANGLES, "--displacements", "--stiffness-N-per-mm", "2,2").splitlines()
    assert lines[0] == ("paper-1: displacements (mm) " + ", ".join(f"{v:.6g}" for v in sol.displacements * 1e3)
                        + " (+ = pulled in)")
    assert lines[1] == "tensions (N): " + ", ".join(f"{t:.6g}" for t in sol.tensions)
    assert lines[2] == "joint angles (deg): " + ", ".join(["-5.0000"] * 9)
    np.testing.assert_allclose(_floats_in(lines[3].split(":")[1]), sol.tip_pose[:3, 3] * 1e3, atol=5e-5)
    err = float(np.abs(back.joint_angles - sol.joint_angles).max())
    assert lines[4] == f"forward check (solve_displacements): max joint-angle error {err:.2e} rad" and len(lines) == 5
    d = json.loads(ok(capsys, "inverse", "paper-1", ANGLES, "--displacements", "--stiffness-N-per-mm", "2,2",
                      "--json"))
    assert d["tendon_stiffnesses_N_per_mm"] == pytest.approx([2.0, 2.0], rel=1e-15) and d["pretensions_N"] == [0, 0]
    assert "tip_pose_m" not in d and "reachable" not in d
    np.testing.assert_allclose(d["joint_angles_deg"], np.degrees(sol.joint_angles), atol=1e-12)
    # a tip target: the errors and reachability too, the rotation from --rpy-deg
    p = _p1_target()
    sol = vnlkit.displacements_for_tip("paper-1", p, min_tension=0.1, stiffnesses=k)
    lines = ok(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3), "--displacements", "--stiffness-N-per-mm",
               "2,2").splitlines()
    assert lines[4] == (f"position error {sol.position_error * 1e3:.3e} mm, orientation error "
                        f"{np.degrees(sol.orientation_error):.3e} deg, reachable: True")
    assert lines[5].startswith("forward check (solve_displacements): ") and len(lines) == 6
    d = json.loads(ok(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3), "--displacements",
                      "--stiffness-N-per-mm", "2,2", "--json"))
    assert np.allclose(d["tip_pose_m"], sol.tip_pose, rtol=0, atol=1e-15) and d["reachable"] is True
    assert d["position_error_mm"] == pytest.approx(sol.position_error * 1e3, rel=1e-9, abs=1e-15)
    assert d["orientation_error_deg"] == pytest.approx(np.degrees(sol.orientation_error), abs=1e-12)
    R = vnlkit.solve("paper-1", [1.0, 0.5]).tip_pose[:3, :3]
    from scipy.spatial.transform import Rotation

    rpy = Rotation.from_matrix(R).as_euler("xyz", degrees=True)
    sol = vnlkit.displacements_for_tip("paper-1", p, R, min_tension=0.1, stiffnesses=k)
    d = json.loads(ok(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3), "--rpy-deg", _csv(rpy),
                      "--displacements", "--stiffness-N-per-mm", "2,2", "--json"))
    np.testing.assert_allclose(d["displacements_mm"], sol.displacements * 1e3, rtol=1e-9, atol=1e-12)


def test_inverse_displacements_unreachable_tip(capsys):
    k = [2e3, 2e3]
    sol = vnlkit.displacements_for_tip("paper-1", np.array([0.05, 0.05, 0.05]), min_tension=0.1, stiffnesses=k)
    err = bad(capsys, "inverse", "paper-1", "--tip-mm", "50,50,50", "--displacements", "--stiffness-N-per-mm", "2,2")
    assert err == ("the tip target (50, 50, 50) mm is not reachable with this tendon layout and every tension >= 0.1 N; "
                   "nearest reachable tip position (mm): [" + ", ".join(f"{v:.4f}" for v in sol.tip_pose[:3, 3] * 1e3)
                   + f"] (error {sol.position_error * 1e3:.4g} mm)")


# ---------------------------------------------------------------------------------------------- convert, load flags
def test_convert_loads_flags_and_no_loads(capsys, tmp_path):
    src, out = tmp_path / "g.toml", tmp_path / "out.toml"
    L = vnlkit.Loads(gravity=(0, -9.81, 0), tip_force=(0.01, 0, 0))
    vnlkit.save(vnlkit.load("paper-1").replace(loads=L), src)
    m = vnlkit.load("paper-1")
    assert ok(capsys, "convert", str(src), "-o", str(out)) == (
        f"wrote {out} (explicit form: {m.n_disks} [[disks]], {m.n_joints} [[joints]], {m.n_tendons} [[tendons]])\n")
    assert vnlkit.load(out).loads == L  # the file's loads kept
    ok(capsys, "convert", str(src), "-o", str(out), "--tip-moment", "0,0,0.001")
    assert vnlkit.load(out).loads == vnlkit.Loads(gravity=(0, -9.81, 0), tip_force=(0.01, 0, 0), tip_moment=(0, 0, 0.001))
    ok(capsys, "convert", str(src), "-o", str(out), "--tip-force", "0,0,0")
    assert vnlkit.load(out).loads == vnlkit.Loads(gravity=(0, -9.81, 0))
    # --no-loads: the file is written without its [loads] (it was ignored before 2026-12-17, a bug)
    ok(capsys, "convert", str(src), "-o", str(out), "--no-loads")
    assert vnlkit.load(out).loads is None and "[loads]" not in out.read_text()
    assert bad(capsys, "convert", str(src), "-o", str(out), "--no-loads", "--tip-moment", "0,0,1") == \
        "--no-loads contradicts --tip-moment: give one or the other"


def test_load_flags_override_the_file_one_by_one(capsys, tmp_path):
    src = tmp_path / "l.toml"
    pf = vnlkit.PointForce(disk=5, force=(0, 0.02, 0), point=(0, 0, 0))
    L = vnlkit.Loads(gravity=(0, -9.81, 0), tip_force=(0, 0.01, 0), tip_moment=(0.001, 0, 0), point_forces=[pf])
    vnlkit.save(vnlkit.load("paper-1").replace(loads=L), src)
    for flag, key, v in [("--gravity", "gravity", (0, 0, -9.81)), ("--tip-force", "tip_force", (0, 0, 0.02)),
                         ("--tip-moment", "tip_moment", (0, 0, 0.002))]:
        d = json.loads(ok(capsys, "solve", str(src), "--tensions", "1,1", flag, _csv(v), "--json"))
        want = {"gravity": L.gravity, "tip_force": L.tip_force, "tip_moment": L.tip_moment, key: v}
        assert d["loads"] == {"gravity_m_s2": list(want["gravity"]), "tip_force_N": list(want["tip_force"]),
                              "tip_moment_Nm": list(want["tip_moment"])}
        ref = vnlkit.solve(src, [1, 1], loads=vnlkit.Loads(**want, point_forces=[pf]), kernel="numpy")
        np.testing.assert_allclose(d["joint_angles_rad"], ref.joint_angles, atol=1e-12)  # the point force kept
    assert bad(capsys, "solve", str(src), "--tensions", "1,1", "--no-loads", "--tip-force", "0,0,1") == \
        "--no-loads contradicts --tip-force: give one or the other"
    assert bad(capsys, "solve", str(src), "--tensions", "1,1", "--tip-moment", "1,2") == \
        "--tip-moment: expected 3 numbers, got 2 ('1,2')"
    assert bad(capsys, "solve", str(src), "--tensions", "1,1", "--tip-force", "1,2,3,4") == \
        "--tip-force: expected 3 numbers, got 4 ('1,2,3,4')"
    d = json.loads(ok(capsys, "solve", str(src), "--tensions", "1,1", "--no-loads", "--json"))
    assert d["method"] == "closed_form" and d["joint_angles_rad"] == [0.0] * 9  # the point force dropped too


def test_numbers_with_a_leading_minus_after_a_numeric_flag(capsys, tmp_path):
    d = json.loads(ok(capsys, "solve", "paper-1", "--tensions", "1,1", "--gravity", "-9.81,0,0", "--tip-force",
                      "-.01,0,0", "--json"))
    assert d["loads"]["gravity_m_s2"] == [-9.81, 0, 0] and d["loads"]["tip_force_N"] == [-0.01, 0, 0]
    assert bad(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "-1,2") == \
        "--range: tensions must be >= 0 N, got '-1,2'"
    assert bad(capsys, "solve", "paper-1", "--tensions", " 1 , -2 ") == "tensions[1] is -2 N; tensions must be >= 0"
    assert bad(capsys, "solve", "paper-1", "--tensions") == "argument --tensions: expected one argument"
    assert bad(capsys, "solve", "paper-1", "--tensions", "1,2,3") == \
        "--tensions: paper-1 has 2 tendons, got 3 tensions ('1,2,3')"
    p = tmp_path / "noname.toml"
    p.write_text("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\n")
    assert bad(capsys, "solve", str(p), "--tensions", "1") == "--tensions: the manipulator has 2 tendons, got 1 " \
        "tensions ('1')"
    assert bad(capsys, "solve", str(p), "--displacements-mm", "1") == \
        "--displacements-mm: the manipulator has 2 tendons, got 1 displacements ('1')"
    assert bad(capsys, "solve", "paper-1", "--tensions", "1,inf") == "--tensions: every value must be finite, got '1,inf'"
    assert bad(capsys, "solve", "paper-1", "--tensions", "1,x") == \
        "--tensions: expected comma-separated numbers, got '1,x'"


def test_friction_and_sliding_flags(capsys):
    m = vnlkit.load("paper-1")
    d = json.loads(ok(capsys, "solve", "paper-1", "--tensions", "2,1", "--friction", "0.1,0.2", "--sliding", "1,-1",
                      "--json"))
    ref = vnlkit.solve(m, [2, 1], friction=np.array([0.1, 0.2]), sliding=[1, -1], kernel="numpy")
    assert d["friction"] == [0.1, 0.2] and d["sliding"] == [1, -1]
    np.testing.assert_allclose(d["span_tensions_N"], ref.span_tensions, rtol=1e-12)
    np.testing.assert_allclose(d["joint_angles_rad"], ref.joint_angles, atol=1e-12)
    assert "converged" not in d  # only the loaded method reports its Newton iterations
    ref = vnlkit.solve(m, [2, 1], friction=0.1, sliding=[-1, 1], kernel="numpy")
    d = json.loads(ok(capsys, "solve", "paper-1", "--tensions", "2,1", "--friction", "0.1", "--sliding=-1,1", "--json"))
    np.testing.assert_allclose(d["joint_angles_rad"], ref.joint_angles, atol=1e-12)
    assert d["sliding"] == [-1, 1] and d["friction"] == [0.1, 0.1]
    assert bad(capsys, "solve", "paper-1", "--tensions", "2,1", "--friction", "0.1,0.1,0.1") == \
        "--friction: give one coefficient or 2 (one per tendon), got 3 ('0.1,0.1,0.1')"
    assert bad(capsys, "solve", "paper-1", "--tensions", "2,1", "--friction", "0.1,-0.1") == \
        "--friction: coefficients must be >= 0, got '0.1,-0.1'"
    ok(capsys, "solve", "paper-1", "--tensions", "2,1", "--friction", "0")  # 0 is allowed
    assert bad(capsys, "solve", "paper-1", "--tensions", "2,1", "--friction", "0.1", "--sliding", "1,0") == \
        "--sliding: each tendon +1 (toward its actuator) or -1 (away), got '1,0'"
    assert bad(capsys, "solve", "paper-1", "--tensions", "2,1", "--friction", "0.1", "--sliding", "1") == \
        "--sliding: expected 2 numbers, got 1 ('1')"


def test_solve_json_of_a_loaded_solve(capsys):
    L = vnlkit.Loads(gravity=(0, -9.81, 0))
    ref = vnlkit.solve("paper-1", [1, 1], loads=L, kernel="numpy")
    d = json.loads(ok(capsys, "solve", "paper-1", "--tensions", "1,1", "--gravity", "0,-9.81,0", "--json"))
    assert d["method"] == "loaded" and d["converged"] is True and d["iterations"] == int(ref.iterations)
    assert d["residual_Nm"] == pytest.approx(float(ref.residual), abs=1e-18)
    assert d["contact_frame"] == ("disk k's paper frame: origin at mid-length, z along the axis, x along joint k's "
                                  "rolling axis")
    np.testing.assert_allclose(d["contact_normal_forces_N"], ref.contact_normal_forces, rtol=1e-10)
    np.testing.assert_allclose(d["contact_tangential_forces_N"], ref.contact_tangential_forces, rtol=1e-8,
                               atol=1e-14)
    np.testing.assert_allclose(d["required_contact_friction"], ref.required_contact_friction, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(d["tendon_length_changes_mm"], ref.tendon_length_changes * 1e3, rtol=1e-10)
    assert d["in_contact_range"] == ref.in_contact_range.tolist() and d["stable"] is True
    assert d["min_stiffness_eigenvalue_Nm_per_rad"] == pytest.approx(float(ref.min_eigenvalue), rel=1e-9)
    assert d["clearance_mm"] == pytest.approx(ref.clearance * 1e3, rel=1e-10) and d["self_collision"] is False
    assert d["colliding_disks"] == [] and d["contact_separates"] == [False] * 9 and d["feasible"] is True
    assert d["tensions_N"] == [1.0, 1.0] and d["manipulator"] == "paper-1"
    np.testing.assert_allclose(d["tip_rotation_vector_rad"], [math.radians(float(_rpy(ref)[0])), 0, 0], atol=1e-10)


def _rpy(res):
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(res.tip_pose[:3, :3]).as_euler("xyz", degrees=True)


def test_solve_json_collision(capsys):
    d = json.loads(ok(capsys, "solve", "paper-1", "--tensions", "3,1", "--json"))
    assert d["self_collision"] is True and d["colliding_disks"] == [0, 9] and d["feasible"] is False
    assert d["clearance_mm"] == pytest.approx(vnlkit.solve("paper-1", [3, 1], kernel="numpy").clearance * 1e3, rel=1e-12)


# ---------------------------------------------------------------------------------------------- main, JSON printing
def test_print_json_strict_and_numpy_free(capsys):
    from vnlkit import cli

    cli._print_json(SimpleNamespace(command="x"), {"a": np.float32(1.5), "b": (np.int64(3), np.bool_(True)),
                                                   "c": np.array([[-0.0, np.inf]]), "tip_pose": [np.nan, -0.0],
                                                   "d": {"tip_pose": 1.0, "e": [np.float64(-0.0)]}, "s": "t"})
    out = capsys.readouterr().out
    assert out == json.dumps({"schema": "vnlkit.x", "schema_version": cli.JSON_SCHEMA_VERSION,
                              "vnlkit_version": vnlkit.__version__, "a": 1.5, "b": [3, True], "c": [[0.0, None]],
                              "tip_pose_m": [None, 0.0], "d": {"tip_pose_m": 1.0, "e": [0.0]}, "s": "t"},
                             indent=2) + "\n"
    assert "-0.0" not in out


def _with_command(monkeypatch, fn):
    """Make ``vnlkit show`` run ``fn(args)`` instead (main's handling is the same for every command)."""
    from vnlkit import cli

    monkeypatch.setattr(cli, "cmd_show", fn)


def test_main_prints_each_warning_once_as_one_line(capsys, monkeypatch):
    import warnings

    def fn(args):
        warnings.warn("first line\nsecond line", UserWarning)
        warnings.warn("first line\nother", UserWarning)  # the same first line: printed once
        warnings.warn("b", RuntimeWarning)
        warnings.warn(UserWarning(""))
        print("output")

    _with_command(monkeypatch, fn)
    code, out, err = run(capsys, "show", "paper-1")
    assert code == 0 and out == "output\n"
    assert err == "warning: first line\nwarning: b\nwarning: UserWarning\n"


@pytest.mark.parametrize("exc, message", [
    (vnlkit.GeometryError("bad geometry\nmore"), "error: bad geometry"),
    (ValueError(""), "error: ValueError"),
    (OSError("disk full"), "error: disk full"),
    (ImportError("No module named 'foo'", name="foo"),
     "error: No module named 'foo' (install the optional extra that provides it)"),
    (ImportError("no"), "error: no (install the optional extra that provides it)"),
    (RuntimeError("boom"), "error: internal error RuntimeError: boom (a bug in vnlkit; VNLKIT_DEBUG=1 shows the "
                           "traceback)"),
])
def test_main_turns_every_exception_into_one_error_line(capsys, monkeypatch, exc, message):
    def fn(args):
        raise exc

    _with_command(monkeypatch, fn)
    monkeypatch.delenv("VNLKIT_DEBUG", raising=False)
    code, out, err = run(capsys, "show", "paper-1")
    assert code == 2 and out == "" and err == message + "\n"


def test_main_names_the_extra_of_a_missing_module(capsys, monkeypatch):
    """The module -> extra map is pyproject.toml's: the first (smallest) extra that lists the package."""
    import tomllib
    from pathlib import Path

    extras = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())
    extras = extras["project"]["optional-dependencies"]
    first = {}
    for extra in ("fast", "data", "dist", "sim", "viz", "cad", "ros"):
        for req in extras[extra]:
            first.setdefault(re.split(r"[<>=!\[ ]", req)[0], extra)
    assert set(first) == {"numba", "pyarrow", "tqdm", "dask", "distributed", "mujoco", "matplotlib", "viser",
                          "trimesh", "manifold3d", "yourdfpy"}
    for module, extra in first.items():
        def fn(args, module=module):
            raise ImportError(f"No module named '{module}'", name=f"{module}.sub")

        _with_command(monkeypatch, fn)
        code, _, err = run(capsys, "show", "paper-1")
        assert code == 2 and err == f"error: No module named '{module}' (pip install 'vnlkit[{extra}]')\n"


def test_main_exit_codes(capsys, monkeypatch):
    from vnlkit import cli

    _with_command(monkeypatch, lambda args: None)
    assert run(capsys, "show", "paper-1")[0] == 0
    _with_command(monkeypatch, lambda args: 1)
    assert run(capsys, "show", "paper-1")[0] == 1

    def interrupted(args):
        raise KeyboardInterrupt

    _with_command(monkeypatch, interrupted)
    assert run(capsys, "show", "paper-1")[:2] == (130, "")

    def debug(args):
        raise RuntimeError("boom")

    _with_command(monkeypatch, debug)
    monkeypatch.setenv("VNLKIT_DEBUG", "1")
    with pytest.raises(RuntimeError, match="boom"):
        cli.main(["show", "paper-1"])


def test_main_reads_sys_argv_and_survives_a_closed_pipe(capsys, monkeypatch):
    import sys

    from vnlkit import cli

    monkeypatch.setattr(sys, "argv", ["vnlkit", "show", "paper-1", "--json"])
    assert cli.main() == 0 and json.loads(capsys.readouterr().out)["name"] == "paper-1"

    def broken(args):
        raise BrokenPipeError

    _with_command(monkeypatch, broken)
    monkeypatch.setattr(sys, "stdout", sys.stdout)  # restored after the test
    assert cli.main(["show", "paper-1"]) == 0
    assert sys.stdout.name == __import__("os").devnull
    print("the interpreter's last flush goes here", file=sys.stdout)  # (writable: no error at exit)
    sys.stdout.close()


def test_main_without_a_command_lists_them(capsys):
    from vnlkit import cli

    names = list(cli._build_parser()._subparsers._group_actions[0].choices)
    assert names[:3] == ["solve", "show", "convert"] and "hysteresis" in names
    assert bad(capsys) == f"give a command: {', '.join(names)} (vnlkit --help, or vnlkit COMMAND --help)"


def test_stiffness_table_names_diagonal_and_rigid_directions_exactly(capsys, tmp_path):
    p = tmp_path / "one.toml"  # one joint, its tendons at 45 deg: two rigid tip directions with digits to round
    p.write_text('name = "one"\n[[segments]]\njoints = 1\n[[segments.tendon_sets]]\ncount = 2\nfirst_angle_deg = 45\n')
    K = vnlkit.joint_stiffness(p, [2, 1])
    dirs = vnlkit.compliance_directions(vnlkit.tip_compliance(p, [2, 1]))
    lines = ok(capsys, "stiffness", str(p), "--tensions", "2,1").splitlines()
    assert lines[0] == "one: tensions (N) 2, 1"  # the manipulator's name, not the path
    assert lines[2] == "  diagonal (joints decouple without loads): " + ", ".join(f"{v:.6g}" for v in np.diag(K))
    assert dirs.rigid.shape[1] == 2 and np.round(dirs.rigid, 4).tolist() != np.round(dirs.rigid, 5).tolist()
    assert lines[-1] == ("directions no tension can stiffen or soften (carried by the rigid contacts, rigid in this "
                         "model): " + "; ".join(str(np.round(v, 4).tolist()) for v in dirs.rigid.T))
    # a tiny tip force couples the joints by ~1e-10 N m/rad: no longer "diagonal" (the test is to 1e-15)
    L = vnlkit.Loads(tip_force=(0, 1e-9, 0))
    K = vnlkit.joint_stiffness("paper-1", [2, 1], loads=L)
    off = np.abs(K - np.diag(np.diag(K))).max()
    assert 1e-15 < off < 1e-8
    lines = ok(capsys, "stiffness", "paper-1", "--tensions", "2,1", "--tip-force", "0,1e-9,0").splitlines()
    assert lines[2:11] == ["  [" + "  ".join(f"{v: .4e}" for v in row) + "]" for row in K]


def test_sweep_edges(capsys, monkeypatch, tmp_path):
    """1 row, 1 level, chunks of 1 are allowed; the range needs 2 numbers; chunk and LO reach the spec."""
    import sys

    from vnlkit.sweep import grid_spec, random_spec

    e, out = str(_elastic_file(tmp_path)), str(tmp_path / "d")
    calls = _fake_sweep(monkeypatch)
    ok(capsys, "sweep", "paper-1", "--random", "1", "--chunk", "1", "--tension-range", "1,2", "-o", out)
    ok(capsys, "sweep", "paper-1", "--grid", "1", "--tension-range", "1,2", "-o", out)
    ok(capsys, "sweep", "paper-1", "--random", "3", "--chunk", "2", "--tension-range", "1,2", "-o", out)
    ok(capsys, "sweep", e, "--grid", "1", "--chunk", "1", "--displacement-range=-0.5,1", "-o", out)
    ok(capsys, "sweep", e, "--random", "3", "--chunk", "2", "--displacement-range=-0.5,1", "-o", out)
    assert [c["spec"] for c in calls] == [
        random_spec(1, 1.0, 2.0, chunk=1), grid_spec(2, 1, 1.0, 2.0), random_spec(3, 1.0, 2.0, chunk=2),
        grid_spec(4, 1, -0.5e-3, 1e-3, chunk=1, quantity="displacement"),
        random_spec(3, -0.5e-3, 1e-3, chunk=2, quantity="displacement")]
    assert bad(capsys, "sweep", "paper-1", "--random", "1", "--tension-range", "1,2,3", "-o", out) == \
        "--tension-range: expected 2 numbers, got 3 ('1,2,3')"
    assert bad(capsys, "sweep", e, "--random", "1", "--displacement-range", "1,2,3", "-o", out) == \
        "--displacement-range: expected 2 numbers, got 3 ('1,2,3')"
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    ok(capsys, "sweep", e, "--random", "1", "--displacement-range", "0,1", "-o", out)
    ok(capsys, "sweep", e, "--random", "1", "--displacement-range", "0,1", "-o", out, "--no-progress")
    assert [c["progress"] for c in calls[-2:]] == [True, False]


def test_inverse_displacements_with_min_tension_zero_is_refused_not_reported_as_a_success(capsys):
    # without loads the least-norm tensions >= 0 N are all 0 N: they hold no joint, and the forward check of the
    # displacements came back NaN while the command exited 0; now one error line naming the joints
    msg = bad(capsys, "inverse", "paper-6", "--angles-deg", "5,5,5,5,5,5,5,5,5", "--displacements",
              "--min-tension", "0", "--stiffness-N-per-mm", "20,20,20,20,20,20,20,20")
    assert "every tendon crossing joint(s) [1, 2, 3, 4, 5, 6, 7, 8, 9] carries 0 N" in msg and "min_tension > 0" in msg
    # the API says the same
    m = vnlkit.load("paper-6").replace(tendon_stiffnesses=[2e4] * 8, tendon_pretensions=[0.5] * 8)
    with pytest.raises(vnlkit.InverseError, match=r"carries 0 N"):
        vnlkit.displacements_for_angles(m, np.radians([-5.0] * 9), min_tension=0.0)


def test_validate_displacements_table_small_tensions_and_tip_digits(capsys, monkeypatch, tmp_path):
    """Every tendon pushed out 0.49999 mm against T0 = 1 N, k = 2 N/mm: straight, each T = 1 - 2 x 0.49999 = 2e-5 N
    (below 1e-4 N, where ``.9g`` writes an exponent); a 0.9e-6 m tip deviation is 9.00e-04 mm."""
    e = _elastic_file(tmp_path)
    _fake_validate(monkeypatch, dtip=0.9e-6)
    out = ok(capsys, "validate", str(e), "--displacements-mm", "-0.49999,-0.49999,-0.49999,-0.49999")
    ref = vnlkit.solve_displacements(e, [-0.49999e-3] * 4, kernel="numpy")
    np.testing.assert_allclose(ref.tensions, 1.0 - 2.0 * 0.49999, rtol=1e-6)  # the hand value above
    lines = out.splitlines()
    for j in range(4):
        t = format(ref.tensions[j], ".9g")
        assert "e-05" in t and lines[4 + j].split() == [str(j), t, t, "no", "no"]
    assert lines[-2].startswith("max angle dev. 0.00e+00 deg, tip dev. 9.00e-04 mm, ")


def test_stiffness_diagonal_line_of_several_joints(capsys):
    """paper-1 without loads: 9 decoupled joints, the diagonal printed comma-separated (values from the API)."""
    K = vnlkit.joint_stiffness("paper-1", [2, 1])
    assert K.shape == (9, 9) and np.array_equal(K, np.diag(np.diag(K)))
    lines = ok(capsys, "stiffness", "paper-1", "--tensions", "2,1").splitlines()
    assert lines[2] == "  diagonal (joints decouple without loads): " + ", ".join(f"{v:.6g}" for v in np.diag(K))


def test_solve_displacements_sliding_and_number_errors(capsys, tmp_path):
    """--sliding reaches solve_displacements (the default is +1, -1 here: the frictionless length changes);
    a bad number names its flag."""
    m = vnlkit.load("paper-1").replace(tendon_stiffnesses=np.full(2, 2e3), tendon_pretensions=np.ones(2))
    D = [0.5e-3, -0.5e-3]
    ref = vnlkit.solve_displacements(m, D, friction=0.1, sliding=[-1, 1])
    default = vnlkit.solve_displacements(m, D, friction=0.1)
    assert np.abs(ref.joint_angles - default.joint_angles).max() > 1e-3  # the sliding direction changes the shape
    out = json.loads(ok(capsys, "solve", "paper-1", "--displacements-mm", "0.5,-0.5", "--stiffness-N-per-mm", "2,2",
                        "--pretension-N", "1,1", "--friction", "0.1", "--sliding=-1,1", "--json"))
    np.testing.assert_allclose(out["joint_angles_rad"], ref.joint_angles, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["tensions_N"], ref.tensions, rtol=1e-12, atol=0)
    e = str(_elastic_file(tmp_path))
    assert bad(capsys, "solve", e, "--displacements-mm", "1,x,1,1") == \
        "--displacements-mm: expected comma-separated numbers, got '1,x,1,1'"
    assert bad(capsys, "solve", e, "--displacements-mm", "1,1,1,1", "--stiffness-N-per-mm", "2,2,2,nan") == \
        "--stiffness-N-per-mm: every value must be finite, got '2,2,2,nan'"
    assert bad(capsys, "solve", e, "--displacements-mm", "1,1,1,1", "--pretension-N", "1,,1,1") == \
        "--pretension-N: expected comma-separated numbers, got '1,,1,1'"


def test_solve_displacements_slack_under_loads_of_a_nameless_file(capsys, tmp_path):
    """Every tendon pushed out with a load: the loaded solve leaves the tensions undefined too (NaN, the
    flagged-row rule), printed "undefined"; a file without a name is "manipulator"."""
    p = tmp_path / "nameless.toml"
    p.write_text(_elastic_file(tmp_path).read_text().replace('name = "e"\n', ""))
    g = vnlkit.Loads(gravity=(0.0, 0.0, -9.81))
    ref = vnlkit.solve_displacements(p, [-1e-3] * 4, loads=g)
    assert vnlkit.load(p).name == "" and not ref.valid and ref.slack.all() and np.isnan(ref.tensions).all()
    msg = "; ".join(m for _, m in ref.errors())
    assert ok(capsys, "solve", str(p), "--displacements-mm", "-1,-1,-1,-1", "--gravity", "0,0,-9.81").splitlines() == [
        "manipulator: 5 disks, 4 joints, 4 tendons", "displacements (mm): -1, -1, -1, -1",
        "tensions (N): undefined, undefined, undefined, undefined; slack: 0, 1, 2, 3",
        "joint angles (deg): undefined, undefined, undefined, undefined", f"warning: {msg}"]


def test_solve_displacements_slack_suffix_prints_the_defined_angles(capsys, tmp_path):
    """Two segments; the two tendons that reach segment 2 pushed out: joints 3, 4 undefined, joints 1, 2 defined
    (to 4 decimals of a degree, as the solve table)."""
    p = tmp_path / "two.toml"
    p.write_text('name = "two"\n[[segments]]\njoints = 2\norientations_deg = [0.0, 90.0]\n[[segments.tendon_sets]]\n'
                 "count = 4\nstiffness_N_per_mm = 2.0\npretension_N = 1.0\n[[segments]]\njoints = 2\n"
                 "[[segments.tendon_sets]]\ncount = 2\nstiffness_N_per_mm = 2.0\npretension_N = 1.0\n")
    D = [0.5, -1, 0, 0.1, -1, 0]
    ref = vnlkit.solve_displacements(p, np.array(D) * 1e-3)
    deg = np.degrees(ref.joint_angles)
    assert not ref.valid and np.isnan(deg[2:]).all() and abs(deg[0]) < 5e-5 and abs(deg[1]) > 1
    lines = ok(capsys, "solve", str(p), "--displacements-mm", "0.5,-1,0,0.1,-1,0").splitlines()
    assert lines[3] == f"joint angles (deg): 0.0000, {deg[1]:.4f}, undefined, undefined"


def test_validate_displacements_with_every_tension_undefined(capsys, monkeypatch, tmp_path):
    """Every tendon pushed out under a load: vnlkit's tensions are all NaN (the loaded slack rule), so there is no
    tension deviation (null) and no warning (no max over an all-NaN array)."""
    e = _elastic_file(tmp_path)
    _fake_validate(monkeypatch)
    ref = vnlkit.solve_displacements(e, [-1e-3] * 4, loads=vnlkit.Loads(gravity=(0.0, 0.0, -9.81)))
    assert np.isnan(ref.tensions).all()
    code, out, err = run(capsys, "validate", str(e), "--displacements-mm", "-1,-1,-1,-1", "--gravity", "0,0,-9.81",
                         "--json")
    d = json.loads(out)
    assert code == 1 and err == "" and d["max_tension_deviation_N"] is None and d["pass"] is False


# ------------------------------------------------------- the seventh pass: inverse, hysteresis, flags by name
def _fx(v, digits):
    """The CLI's fixed-point text (no "-0.000")."""
    s = f"{v:.{digits}f}"
    return f"{0.0:.{digits}f}" if float(s) == 0 else s


def _nameless(tmp_path):
    path = tmp_path / "nameless.toml"
    path.write_text("[[segments]]\njoints = 3\n[[segments.tendon_sets]]\ncount = 4\n")
    return str(path)


def test_inverse_rpy_is_the_xyz_euler_rotation_on_both_paths(capsys):
    """An orientation the planar arm cannot take: the nearest solution (in the exit-2 message) depends on the
    rotation, so the message is that of R = Rz(30) Ry(20) Rx(10) (extrinsic x-y-z), not of no target."""
    from scipy.spatial.transform import Rotation

    p = _p1_target()
    R = Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_matrix()
    sol = vnlkit.tensions_for_tip("paper-1", p, R, min_tension=0.1)
    assert not sol.reachable
    err = bad(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3), "--rpy-deg", "10,20,30")
    assert err.endswith("with tensions (N) [" + ", ".join(f"{t:.6g}" for t in sol.tensions) + "]"), err
    k = [2e3, 2e3]
    sol = vnlkit.displacements_for_tip("paper-1", p, R, min_tension=0.1, stiffnesses=k)
    err = bad(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3), "--rpy-deg", "10,20,30", "--displacements",
              "--stiffness-N-per-mm", "2,2")
    assert err.endswith("nearest reachable tip position (mm): [" + ", ".join(
        f"{v:.4f}" for v in sol.tip_pose[:3, 3] * 1e3) + f"] (error {sol.position_error * 1e3:.4g} mm)"), err


def test_inverse_passes_the_loads_to_every_solver(capsys):
    loads = vnlkit.Loads(tip_force=(0.0, 0.01, 0.0))
    held = vnlkit.solve("paper-1", [1.0, 0.5], loads=loads)  # a shape and a tip the loaded arm can hold
    phi = held.joint_angles
    force = ("--tip-force", "0,0.01,0")
    angles = "--angles-deg=" + _csv(np.degrees(phi))
    T = vnlkit.tensions_for_angles("paper-1", phi, min_tension=0.1, loads=loads)
    d = json.loads(ok(capsys, "inverse", "paper-1", angles, *force, "--json"))
    np.testing.assert_allclose(d["tensions_N"], T, rtol=1e-12)
    np.testing.assert_allclose(d["joint_angles_deg"], np.degrees(vnlkit.solve("paper-1", T, loads=loads).joint_angles),
                               atol=1e-9)
    assert d["max_angle_error_rad"] < 1e-9  # the forward solve has the loads too
    p = held.tip_pose[:3, 3]
    sol = vnlkit.tensions_for_tip("paper-1", p, min_tension=0.1, loads=loads)
    d = json.loads(ok(capsys, "inverse", "paper-1", "--tip-mm", _csv(p * 1e3), *force, "--json"))
    np.testing.assert_allclose(d["tensions_N"], sol.tensions, rtol=1e-9)
    k = [2e3, 2e3]
    for target, api in (([angles], lambda: vnlkit.displacements_for_angles("paper-1", phi, min_tension=0.1,
                                                                           loads=loads, stiffnesses=k)),
                        (["--tip-mm", _csv(p * 1e3)], lambda: vnlkit.displacements_for_tip(
                            "paper-1", p, min_tension=0.1, loads=loads, stiffnesses=k))):
        sol = api()
        d = json.loads(ok(capsys, "inverse", "paper-1", *target, *force, "--displacements", "--stiffness-N-per-mm",
                          "2,2", "--json"))
        np.testing.assert_allclose(d["displacements_mm"], sol.displacements * 1e3, rtol=1e-9, atol=1e-12)
        assert d["forward_max_angle_error_rad"] < 1e-9  # solve_displacements with the same loads and tendons


def test_inverse_text_names_the_file_and_prints_the_tip_to_4_decimals(capsys, tmp_path):
    src = str(_elastic_file(tmp_path))  # name "e", a path that is not the name
    m = vnlkit.load(src)
    phi = np.radians([-5.0, 5.0, -5.0, 5.0])
    angles = "--angles-deg=" + _csv(np.degrees(phi))
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.1)
    lines = ok(capsys, "inverse", src, angles).splitlines()
    assert lines[0] == "e: tensions (N) " + ", ".join(f"{t:.6g}" for t in T)
    tip = vnlkit.solve(m, T).tip_pose[:3, 3] * 1e3
    assert lines[2] == "tip position (mm): " + ", ".join(_fx(v, 4) for v in tip)
    sol = vnlkit.displacements_for_angles(m, phi, min_tension=0.1)  # the file's k and pretensions
    lines = ok(capsys, "inverse", src, angles, "--displacements").splitlines()
    assert lines[0] == "e: displacements (mm) " + ", ".join(f"{v:.6g}" for v in sol.displacements * 1e3) + \
        " (+ = pulled in)"
    assert lines[3] == "tip position (mm): " + ", ".join(_fx(v, 4) for v in sol.tip_pose[:3, 3] * 1e3)
    # the command line's pretensions reach the inverse and its forward check: 0 N is allowed
    sol = vnlkit.displacements_for_angles(m, phi, min_tension=0.1, pretensions=np.zeros(4))
    d = json.loads(ok(capsys, "inverse", src, angles, "--displacements", "--pretension-N", "0,0,0,0", "--json"))
    np.testing.assert_allclose(d["displacements_mm"], sol.displacements * 1e3, rtol=1e-9, atol=1e-12)
    assert d["pretensions_N"] == [0, 0, 0, 0] and d["forward_max_angle_error_rad"] < 1e-9


def test_numbers_are_checked_and_named_flag_by_flag(capsys, tmp_path):
    src = str(_elastic_file(tmp_path))
    a4 = "--angles-deg=1,1,1,1"
    for extra in ([], ["--displacements"]):
        assert bad(capsys, "inverse", src, "--angles-deg", "1,2", *extra) == \
            "--angles-deg: expected 4 numbers, got 2 ('1,2')"
        assert bad(capsys, "inverse", src, "--tip-mm", "1,2", *extra) == "--tip-mm: expected 3 numbers, got 2 ('1,2')"
        assert bad(capsys, "inverse", src, "--tip-mm", "1,2,30", "--rpy-deg", "1", *extra) == \
            "--rpy-deg: expected 3 numbers, got 1 ('1')"
    assert bad(capsys, "inverse", src, a4, "--stiffness", "stiff") == \
        "--stiffness: expected comma-separated numbers, got 'stiff'"
    assert bad(capsys, "inverse", src, a4, "--displacements", "--pretension-N", "x") == \
        "--pretension-N: expected comma-separated numbers, got 'x'"
    assert bad(capsys, "inverse", src, a4, "--displacements", "--pretension-N", "1,2") == \
        "--pretension-N: e has 4 tendons, got 2 pretensions ('1,2')"
    assert bad(capsys, "solve", src, "--tensions", "1,1,1,1", "--friction", "mu") == \
        "--friction: expected comma-separated numbers, got 'mu'"
    nameless = _nameless(tmp_path)
    assert bad(capsys, "solve", nameless, "--tensions", "1,2") == \
        "--tensions: the manipulator has 4 tendons, got 2 tensions ('1,2')"
    assert bad(capsys, "solve", nameless, "--displacements-mm", "1,1,1,1", "--stiffness-N-per-mm", "1,2") == \
        "--stiffness-N-per-mm: the manipulator has 4 tendons, got 2 stiffnesses ('1,2')"
    for flag in ("--tensions", "--friction"):
        assert bad(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "1,2", flag, "abc") == \
            f"{flag}: expected comma-separated numbers, got 'abc'"
    assert bad(capsys, "hysteresis", nameless, "--tendon", "4", "--range", "1,2") == \
        "--tendon: the manipulator has tendons 0..3, got 4"


def test_soft_tendons_and_a_hysteresis_from_zero_are_accepted(capsys, tmp_path, monkeypatch):
    """The bounds are what the messages say: a stiffness just above 0 (0.5 N/m), a range from 0 N to below 1 N,
    2000 steps a branch (the cycle itself replaced by a recording stand-in: 2000 friction solves take minutes)."""
    src = str(_elastic_file(tmp_path))
    d = json.loads(ok(capsys, "solve", src, "--displacements-mm", "0.1,0,0,0", "--stiffness-N-per-mm",
                      "0.0005,0.0005,0.0005,0.0005", "--json"))
    assert d["tendon_stiffnesses_N_per_mm"] == pytest.approx([0.0005] * 4, rel=1e-12)
    # solve checks its elastic flags as inverse, sweep and validate do (one helper), naming the flag
    assert bad(capsys, "solve", src, "--displacements-mm", "0.1,0,0,0", "--stiffness-N-per-mm", "1,0,1,1") == \
        "--stiffness-N-per-mm: every stiffness must be positive, got '1,0,1,1'"
    assert bad(capsys, "solve", src, "--displacements-mm", "0.1,0,0,0", "--pretension-N", "1,-1,1,1") == \
        "--pretension-N: every pretension must be >= 0, got '1,-1,1,1'"
    d = json.loads(ok(capsys, "solve", src, "--displacements-mm", "0.1,0,0,0", "--pretension-N", "0,0,0,0", "--json"))
    assert d["pretensions_N"] == [0, 0, 0, 0]
    import vnlkit._hysteresis

    seen = []

    def stand_in(m, tendon, tension_range, **kw):
        seen.append((tendon, tension_range, kw["steps"], kw["tensions"].tolist()))
        raise vnlkit.SolveError("recorded")

    monkeypatch.setattr(vnlkit._hysteresis, "hysteresis_cycle", stand_in)
    for rng, steps in (("0,0.5", "3"), ("1,2", "2000")):
        assert bad(capsys, "hysteresis", "paper-1", "--tendon", "1", "--range", rng, "--steps", steps) == "recorded"
    # one value for the other tendons of a 4-tendon file: each of them; tendon 1's place holds LO
    assert bad(capsys, "hysteresis", src, "--tendon", "1", "--range", "1,2", "--tensions", "0.5") == "recorded"
    assert seen == [(1, (0.0, 0.5), 3, [0.0, 0.0]), (1, (1.0, 2.0), 2000, [1.0, 1.0]),
                    (1, (1.0, 2.0), 21, [0.5, 1.0, 0.5, 0.5])]
    assert bad(capsys, "hysteresis", "paper-1", "--tendon", "1", "--range", "1,2", "--steps", "2001") == \
        "--steps: at most 2000 tensions per branch, got 2001"


def test_hysteresis_table_of_a_named_file_with_every_other_tension(capsys, tmp_path):
    src = str(_elastic_file(tmp_path))
    m = vnlkit.load(src)
    c = vnlkit.hysteresis_cycle(m, 2, (1.0, 2.0), tensions=[0.5, 0.7, 1.0, 0.9], friction=0.2, steps=2)
    lines = ok(capsys, "hysteresis", src, "--tendon", "2", "--range", "1,2", "--tensions", "0.5,0.7,0.9",
               "--friction", "0.2", "--steps", "2").splitlines()
    assert lines[0] == "e: tendon 2 cycled 1 -> 2 -> 1 N in 2 steps per branch (T0 0.5, T1 0.7, T3 0.9 N); " \
                       "friction 0.2"
    assert lines[1].split() == ["step", "branch", "T2", "(N)", "tip", "x", "(mm)", "tip", "y", "(mm)", "tip", "z",
                                "(mm)", "from", "frictionless", "(mm)", "dissipated", "(mJ)"]
    tip, tip0 = c.path.tip_pose[:, :3, 3] * 1e3, c.frictionless.tip_pose[:, :3, 3] * 1e3
    for s in range(3):
        row = lines[3 + s].split()
        assert row[3:6] == [_fx(v, 3) for v in tip[s]]
    end = np.degrees(np.abs(c.path.joint_angles[-1] - c.path.joint_angles[0])).max()
    assert (lines[-1].startswith("note: the cycle ends ")) == (end > 1e-6)


def test_solve_text_below_one_newton_and_the_tip_to_4_decimals(capsys):
    """Normal forces of 0.5 N are contact, not lift-off (only a negative normal force is); the tip line prints
    each coordinate to 4 decimals."""
    res = vnlkit.solve("paper-1", [0.3, 0.2])
    lines = ok(capsys, "solve", "paper-1", "--tensions", "0.3,0.2").splitlines()
    rows = [ln.split() for ln in lines[4:13]]
    assert [r[6:] for r in rows] == [["0.5000", f"{mu:.4f}"] for mu in res.required_contact_friction]
    x, y, z = res.tip_pose[:3, 3] * 1e3
    assert lines[13] == f"tip position (mm): x {_fx(x, 4)}  y {_fx(y, 4)}  z {_fx(z, 4)}"


def test_solve_json_orientation_method_and_separation_are_the_api(capsys):
    from scipy.spatial.transform import Rotation

    res = vnlkit.solve("paper-4", [1.0, 0.5, 0.2, 0.3, 0.6, 0.1, 0.4, 0.2], method="recursion")
    d = json.loads(ok(capsys, "solve", "paper-4", "--tensions", "1,0.5,0.2,0.3,0.6,0.1,0.4,0.2", "--method",
                      "recursion", "--json"))
    assert d["method"] == "recursion"
    R = res.tip_pose[:3, :3]  # a 3-D tip orientation: roll, pitch and yaw all non-zero
    np.testing.assert_allclose(d["tip_rpy_deg"], Rotation.from_matrix(R).as_euler("xyz", degrees=True), atol=1e-9)
    assert np.abs(d["tip_rpy_deg"]).min() > 0.1
    # a tip pulled along the axis harder than the tendons press: every contact would separate
    pulled = vnlkit.solve("paper-1", [1.0, 1.0], loads=vnlkit.Loads(tip_force=(0.0, 0.0, 3.0)))
    d = json.loads(ok(capsys, "solve", "paper-1", "--tensions", "1,1", "--tip-force", "0,0,3", "--json"))
    assert d["contact_separates"] == pulled.contact_separates.tolist() == [True] * 9


def test_the_table_right_aligns_every_column(capsys):
    lines = ok(capsys, "solve", "paper-1", "--tensions", "0.3,0.2").splitlines()
    header, rule, first = lines[2], lines[3], lines[4]
    widths = [len(w) for w in rule.split("  ")]
    assert first == "  ".join(c.rjust(w) for c, w in zip(first.split(), widths)).rstrip()
    assert first.startswith("    1") and header.startswith("joint")


def test_hysteresis_figure_suffixes(capsys, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    import vnlkit.viz

    drawn = []
    monkeypatch.setattr(vnlkit.viz, "save_hysteresis", lambda c, path: drawn.append(str(path)))
    for suffix in (".png", ".svg", ".pdf", ".SVG"):
        out = tmp_path / f"loop{suffix}"
        ok(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "1,2", "--steps", "2", "-o", str(out))
    assert [p[-4:] for p in drawn] == [".png", ".svg", ".pdf", ".SVG"]
    assert bad(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "1,2", "-o", str(tmp_path / "a.jpg")) == \
        f"-o: the figure's suffix must be .png, .svg or .pdf, got {str(tmp_path / 'a.jpg')!r}"


# ---------------------------------------------------------------------------------------------- messages, the rest
def test_hysteresis_of_a_one_tendon_file_and_a_cycle_ending_under_a_degree_away(capsys, tmp_path):
    one = tmp_path / "one.toml"
    one.write_text("[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 1\n")
    lines = ok(capsys, "hysteresis", str(one), "--tendon", "0", "--range", "1,2", "--steps", "2").splitlines()
    assert lines[0] == f"{one}: tendon 0 cycled 1 -> 2 -> 1 N in 2 steps per branch; friction 0"  # no other tendons
    c = vnlkit.hysteresis_cycle(vnlkit.load("paper-1"), 0, (1.0, 2.0), tensions=[1.0, 0.5], friction=0.001, steps=3)
    end = np.degrees(np.abs(c.path.joint_angles[-1] - c.path.joint_angles[0])).max()
    assert 1e-6 < end < 1  # the premise: friction holds it, by half a degree
    last = ok(capsys, "hysteresis", "paper-1", "--tendon", "0", "--range", "1,2", "--tensions", "0.5", "--friction",
              "0.001", "--steps", "3").splitlines()[-1]
    assert last == (f"note: the cycle ends {end:.3g} deg (largest joint) away from where it started: friction holds "
                    f"the shape (docs/model.md, section 8)")


def test_sweep_counts_two_partition_files_on_one_machine(capsys, monkeypatch, tmp_path):
    out = str(tmp_path / "d")
    _fake_sweep(monkeypatch, files=["a", "b"])
    assert ok(capsys, "sweep", "paper-1", "--random", "5", "--tension-range", "1,2", "-o", out) == \
        f"wrote 5 rows (0 flagged invalid) in 1 chunks to {out} (2 partition files)\n"


def test_validate_names_every_case_that_did_not_settle(capsys, monkeypatch):
    _fake_validate(monkeypatch, settled=False, residual=0.5)
    code, out, _ = run(capsys, "validate", "--method", "simulate", "--sim-time", "0.5")
    last = out.splitlines()[-1]
    cases = [f"{n} case {c.case}" for n in vnlkit.builtin_names() for c in vnlkit.paper_cases(n)]
    assert code == 1 and last.startswith("FAIL: MuJoCo did not settle (") and last.endswith(
        f" in {len(cases)} case(s): " + ", ".join(cases))


def test_solve_displacements_flagged_with_every_tendon_taut_says_slack_none(capsys, tmp_path):
    """30 mm on every tendon (about 60 N each) and a 2 N m tip moment bend joints 1 and 3 past their contact range
    with no tendon slack: the row is flagged, and its slack list is "none"."""
    e = _elastic_file(tmp_path)
    ref = vnlkit.solve_displacements(e, [30e-3] * 4, loads=vnlkit.Loads(tip_moment=(2.0, 0.0, 0.0)))
    assert not ref.valid and not ref.slack.any() and int(ref.status) == vnlkit.Status.OUT_OF_CONTACT_RANGE
    lines = ok(capsys, "solve", str(e), "--displacements-mm", "30,30,30,30", "--tip-moment", "2,0,0").splitlines()
    assert lines[2] == "tensions (N): " + ", ".join(f"{t:g}" for t in ref.tensions) + "; slack: none"
    assert lines[4] == "warning: a joint angle is beyond its contact-range bound"
