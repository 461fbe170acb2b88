"""CLI help: every sub-command has a description and an example; the top-level help names the extras; --no-loads."""

from __future__ import annotations

import contextlib
import math
import re
import io
import json

import numpy as np
import pytest

import vnlkit
from vnlkit import cli


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(argv)
        except SystemExit as e:  # --help exits 0
            code = e.code
    return code, out.getvalue(), err.getvalue()


def test_top_level_help_names_the_extra_of_every_command():
    code, out, _ = _run(["--help"])
    assert code == 0
    parser = cli._build_parser()
    commands = parser._subparsers._group_actions[0].choices
    for name in commands:
        extra = cli._HELP[name][0]
        assert f"{name:<12} {'[' + extra + ']' if extra else 'core'}" in out
    assert "vnlkit[all]" in out


@pytest.mark.parametrize("name", list(cli._HELP))
def test_every_command_has_a_description_and_an_example(name):
    code, out, _ = _run([name, "--help"])
    assert code == 0
    extra, text, example = cli._HELP[name]
    assert " ".join(text.split()[:6]) in " ".join(out.split())
    assert f"example:\n  {example}" in out
    if extra:
        assert f"pip install 'vnlkit[{extra}]'" in " ".join(out.split())


def test_no_loads_ignores_the_file_loads(tmp_path):
    m = vnlkit.load("paper-1").replace(loads=vnlkit.Loads(gravity=(0.0, -9.81, 0.0)))
    path = tmp_path / "g.toml"
    vnlkit.save(m, path)
    _, with_loads, _ = _run(["solve", str(path), "--tensions", "1,1", "--json"])
    _, without, _ = _run(["solve", str(path), "--tensions", "1,1", "--json", "--no-loads"])
    a = np.array(json.loads(with_loads)["joint_angles_rad"])
    b = np.array(json.loads(without)["joint_angles_rad"])
    assert np.abs(a).max() > 1e-4  # gravity across the axis bends it
    np.testing.assert_array_equal(b, vnlkit.solve("paper-1", [1.0, 1.0]).joint_angles)  # straight, exactly
    code, _, err = _run(["solve", str(path), "--tensions", "1,1", "--no-loads", "--gravity", "0,0,-9.81"])
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: --no-loads contradicts --gravity")


def test_closed_form_rotations_match_scipy():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(7)
    Rs = list(Rotation.random(200, random_state=rng).as_matrix())
    Rs += [Rotation.from_euler("xyz", [0.3, np.pi / 2, -0.2]).as_matrix(), np.eye(3),
           Rotation.from_rotvec([np.pi, 0, 0]).as_matrix(), Rotation.from_rotvec([0, 0.0, np.pi - 1e-9]).as_matrix()]
    for R in Rs:
        ref = Rotation.from_matrix(R)
        np.testing.assert_allclose(Rotation.from_rotvec(cli._rotvec(R)).as_matrix(), R, atol=1e-12)
        assert np.linalg.norm(cli._rotvec(R)) <= np.pi + 1e-12
        np.testing.assert_allclose(Rotation.from_euler("xyz", cli._rpy_deg(R), degrees=True).as_matrix(), R,
                                   atol=1e-9)
        if abs(R[2, 0]) < 0.999:
            np.testing.assert_allclose(cli._rpy_deg(R), ref.as_euler("xyz", degrees=True), atol=1e-9)
            np.testing.assert_allclose(cli._rotvec(R), ref.as_rotvec(), atol=1e-9)


@pytest.mark.parametrize("argv", [
    ["solve", "paper-1", "--tensions", "2,1", "--json"],
    ["solve", "paper-1", "--tensions", "1,1", "--json"],  # straight: zeros that could be -0.0
    ["solve", "paper-6", "--tensions", "1,1,1,1,1,1,1,1", "--gravity", "0,-9.81,0", "--json"],
    ["show", "paper-6", "--json"],
    ["stiffness", "paper-1", "--tensions", "1,1", "--json"],
    ["inverse", "paper-1", "--angles-deg=-20,-20,-20,-20,-20,-20,-20,-20,-20", "--json"],
    ["inverse", "paper-1", "--angles-deg=-20,-20,-20,-20,-20,-20,-20,-20,-20", "--displacements",
     "--stiffness-N-per-mm", "2,2", "--pretension-N", "1,1", "--json"],
    ["estimate", "paper-1", "--tensions", "1,1", "--angles-deg=-1,-1,-1,-1,-1,-1,-1,-1,-1", "--json"],
    ["reproduce", "--json"],
])
def test_json_follows_the_schema_rules(argv):
    code, out, err = _run(argv)
    assert code in (0, 1), err
    doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert list(doc)[:3] == ["schema", "schema_version", "vnlkit_version"]
    assert doc["schema"] == f"vnlkit.{argv[0]}" and doc["schema_version"] == cli.JSON_SCHEMA_VERSION
    assert doc["vnlkit_version"] == vnlkit.__version__
    assert not re.search(r"-0\.0\b(?![0-9])", out) and "tip_pose\"" not in out

    def floats(v):
        if isinstance(v, float):
            yield v
        elif isinstance(v, list):
            for x in v:
                yield from floats(x)
        elif isinstance(v, dict):
            for x in v.values():
                yield from floats(x)

    assert all(math.copysign(1.0, x) > 0 or x != 0 for x in floats(doc))  # no negative zero anywhere
