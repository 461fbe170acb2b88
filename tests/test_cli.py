"""The command line: JSON output against the API, the reproduce job, and exit code 2 on bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import vnlkit
from vnlkit.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("case", vnlkit.paper_cases(), ids=lambda c: f"{c.manipulator}-{c.case}")
def test_solve_json_every_table_i_case(capsys, case):
    code, out, err = run(capsys, "solve", case.manipulator, "--tensions", ",".join(map(str, case.tensions)), "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    ref = vnlkit.solve(case.manipulator, case.tensions)
    # (the CLI uses the numpy path, the API default the compiled kernel: the same to 1e-12)
    np.testing.assert_allclose(data["joint_angles_rad"], ref.joint_angles, rtol=0, atol=1e-13)
    np.testing.assert_allclose(data["joint_angles_deg"], np.degrees(ref.joint_angles), rtol=0, atol=1e-11)
    np.testing.assert_allclose(data["tip_pose_m"], ref.tip_pose, rtol=0, atol=1e-13)
    np.testing.assert_allclose(data["contact_forces_N"], ref.contact_forces, rtol=0, atol=1e-13)
    np.testing.assert_allclose(data["contact_moments_Nm"], ref.contact_moments, rtol=0, atol=1e-15)
    assert data["valid"] is True and data["status"] == 0


def test_solve_table(capsys):
    code, out, _ = run(capsys, "solve", "paper-1", "--tensions", "2,1")
    assert code == 0
    # -26.9259 deg: paper-1 at (2, 1) N by hand, -2 atan(3.5 / (3 sqrt(6^2 - 3.5^2))) (test_statics.py's
    # test_paper_1_by_hand); the paper's Table II row 1 prints -26.93
    assert "-26.9259" in out and "tip position (mm)" in out and "roll" in out


def test_solve_with_loads_flags(capsys):
    code, out, _ = run(capsys, "solve", "paper-1", "--tensions", "1,1", "--gravity", "0,-9.81,0",
                       "--tip-force", "0,0.01,0", "--json")
    data = json.loads(out)
    ref = vnlkit.solve("paper-1", [1, 1], loads=vnlkit.Loads(gravity=(0, -9.81, 0), tip_force=(0, 0.01, 0)))
    np.testing.assert_allclose(data["joint_angles_rad"], ref.joint_angles, atol=1e-14)
    assert data["converged"] is True and data["residual_Nm"] < 1e-10


def test_file_loads_and_flag_override(tmp_path, capsys):
    p = tmp_path / "m.toml"
    m = vnlkit.load("paper-1").replace(loads=vnlkit.Loads(tip_force=(0, 0.02, 0)))
    vnlkit.save(m, p)
    _, out, _ = run(capsys, "solve", str(p), "--tensions", "1,1", "--json")
    assert json.loads(out)["loads"]["tip_force_N"] == [0, 0.02, 0]
    _, out, _ = run(capsys, "solve", str(p), "--tensions", "1,1", "--tip-force", "0,0,0", "--json")
    assert json.loads(out)["method"] == "closed_form"


def test_reproduce(capsys):
    code, out, _ = run(capsys, "reproduce")
    assert code == 0
    assert "all checks passed" in out
    assert out.count("Table II row") == 3 and "PASS" in out and "FAIL" not in out
    # the paper's Section IV: 10 disks of 12 mm (paper-1..3, 6) and 9 disks (paper-4, 5)
    assert "straight length 108.000000 mm" in out and "straight length 120.000000 mm" in out
    code, out, _ = run(capsys, "reproduce", "--json")
    data = json.loads(out)
    assert data["failures"] == 0 and len(data["manipulators"]) == 6


def test_show(capsys):
    code, out, _ = run(capsys, "show", "paper-6")
    assert code == 0
    # 112.89 deg = 2 asin(5 mm / 6 mm), the derived contact range (docs/conventions.md)
    assert "crosses joints" in out and "1-6" in out and "112.89" in out and "default density" in out
    code, out, _ = run(capsys, "show", "paper-4", "--json")
    data = json.loads(out)
    assert data["tendons"][0]["joints_crossed"] == [1, 2, 3, 4]


BAD_ARGS = [
    (["solve", "paper-1"], "--tensions"),
    (["solve", "paper-1", "--tensions", "1,2,3"], "2 tendons, got 3"),
    (["solve", "paper-1", "--tensions", "1,x"], "comma-separated numbers"),
    (["solve", "paper-1", "--tensions", "1,,2"], "comma-separated numbers"),
    (["solve", "paper-1", "--tensions", ""], "comma-separated numbers"),
    (["solve", "paper-1", "--tensions", "-1,2"], "tensions[0] is -1 N"),
    (["solve", "paper-1", "--tensions", "nan,2"], "finite"),
    (["solve", "paper-1", "--tensions", "inf,2"], "finite"),
    (["solve", "paper-1", "--tensions", "0,0"], "joint 1 is left with no tension"),
    (["solve", "paper-9", "--tensions", "1,1"], "no such file"),
    (["solve", "paper-1", "--tensions", "1,1", "--gravity", "0,0"], "--gravity: expected 3 numbers"),
    (["solve", "paper-1", "--tensions", "1,1", "--method", "magic"], "invalid choice"),
    (["frobnicate"], "invalid choice"),
    ([], "give a command"),
]


@pytest.mark.parametrize("argv, piece", BAD_ARGS)
def test_bad_arguments_exit_2_with_one_error_line(capsys, argv, piece):
    code, out, err = run(capsys, *argv)
    assert code == 2
    if piece is not None:
        assert err.startswith("error: ") and err.count("\n") == 1 and piece in err
        assert "Traceback" not in err


def test_bad_files_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    for text in ["[[disks]\n", "[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\noffset_mm = 9\n",
                 "name = 3\n"]:
        bad.write_text(text)
        code, _, err = run(capsys, "solve", str(bad), "--tensions", "1,1")
        assert code == 2 and err.startswith(f"error: {bad}") and err.count("\n") == 1
    bad.write_bytes(b"\xff\xfe\x00")
    code, _, err = run(capsys, "show", str(bad))
    assert code == 2 and err.startswith("error: ")


def test_console_script_end_to_end(tmp_path):
    out = subprocess.run([sys.executable, "-m", "vnlkit.cli", "solve", "paper-2", "--tensions", "2,2,2,1", "--json"],
                         capture_output=True, text=True, check=True)
    # the paper's Table II row 2 (paper-2 under its last Table I case), printed to 0.01 deg
    assert json.loads(out.stdout)["joint_angles_deg"][0] == pytest.approx(-10.36, abs=0.005)
    bad = subprocess.run([sys.executable, "-m", "vnlkit.cli", "solve", "paper-2", "--tensions", "2,2"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("error: ") and "Traceback" not in bad.stderr


def test_convert_writes_the_explicit_form(tmp_path, capsys):
    out = tmp_path / "p6.toml"
    assert main(["convert", "paper-6", "-o", str(out)]) == 0
    assert vnlkit.load(out) == vnlkit.load("paper-6")
    assert "[[tendons]]" in out.read_text()
    assert main(["convert", "paper-1", "-o", str(out), "--gravity", "0,0,-9.81"]) == 0
    assert vnlkit.load(out).loads.gravity == (0.0, 0.0, -9.81)
