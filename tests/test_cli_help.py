"""CLI help: every sub-command has a description and an example; the top-level help names the extras; --no-loads."""

from __future__ import annotations

import argparse
import contextlib
import difflib
import math
import re
import io
import json
from pathlib import Path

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


# ---------------------------------------------------------------------------------------------- the CLI reference
# docs/cli.md is generated from the parser (below) and this test keeps it equal to it: every command's summary,
# description, example, and every flag's name, value name, type, choices, default, whether it is required and its
# help text -- what `vnlkit COMMAND --help` shows, written out independently of argparse's layout (which changes
# between Python versions).  After changing a flag or its help: PYTHONPATH=src python tests/test_cli_help.py --write
REFERENCE = Path(__file__).resolve().parent.parent / "docs" / "cli.md"


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _value(a) -> str:
    """What follows the flag: its value name, type, choices, or how it is given."""
    kind = type(a).__name__
    if kind == "_StoreTrueAction":
        return "(flag)"
    if kind == "_HelpAction":
        return "(flag)"
    if kind == "_VersionAction":
        return "(flag)"
    v = a.metavar if a.metavar is not None else (a.dest.upper() if a.option_strings else a.dest)
    if a.choices is not None:
        v = "{" + ",".join(a.choices) + "}"
    if a.type is not None:
        v += f" ({a.type.__name__})"
    if a.nargs is not None:
        v += f" (nargs {a.nargs})"
    if kind == "_AppendAction":
        v += " (repeatable)"
    elif kind != "_StoreAction":
        v += f" ({kind})"
    return v


def _options_table(parser) -> list[str]:
    rows = ["| option | value | default | help |", "|---|---|---|---|"]
    for a in parser._actions:
        kind = type(a).__name__
        if kind in ("_SubParsersAction", "_HelpAction"):  # the command list above; -h is argparse's own
            continue
        if kind == "_VersionAction":
            help_ = f"prints `{a.version.replace(vnlkit.__version__, 'VERSION')}`"
        else:
            help_ = a.help or ""
        if a.required and a.option_strings:
            help_ = "**required**" + (". " + help_ if help_ else "")
        default = "" if a.default is None or a.default is False or a.default == argparse.SUPPRESS else f"`{a.default}`"
        name = ", ".join(f"`{o}`" for o in a.option_strings) if a.option_strings else f"`{a.dest}` (positional)"
        if not a.option_strings and a.nargs == "?":
            name += ", optional"
        rows.append(f"| {name} | {_cell(_value(a))} | {_cell(default)} | {_cell(help_)} |")
    for g in parser._mutually_exclusive_groups:
        names = ", ".join(f"`{a.option_strings[0]}`" for a in g._group_actions)
        rows += ["", f"{'Exactly one' if g.required else 'At most one'} of {names}."]
    return rows


def reference() -> str:
    """docs/cli.md: the command-line reference, from ``vnlkit.cli``'s parser."""
    p = cli._build_parser()
    sub = p._subparsers._group_actions[0]
    out = ["# Command-line reference", "",
           "<!-- generated from vnlkit.cli's parser: PYTHONPATH=src python tests/test_cli_help.py --write; "
           "tests/test_cli_help.py checks it is current -->", "",
           p.description, "",
           f"`{p.prog} {sub.metavar} [OPTIONS]`; `{p.prog} {sub.metavar} --help` prints a command's flags "
           "(this page lists them all; every command also takes `-h`, `--help`). A flag's value is in the unit its "
           "help names; lists are comma-separated, and a negative one may follow the flag directly (`--tensions "
           "-1,2`). `--json` output is SI with the unit in every key (docs/json.md).", "",
           "| command | |", "|---|---|"]
    out += [f"| [`{c.dest}`](#{c.dest}) | {_cell(c.help)} |" for c in sub._choices_actions]
    out += ["", "```text", p.epilog, "```", "", "Top-level options:", ""] + _options_table(p)
    for c in sub._choices_actions:
        sp = sub.choices[c.dest]
        out += ["", f"## {c.dest}", "", sp.description or "", "", "```text", sp.epilog or "", "```", ""]
        out += _options_table(sp)
    return "\n".join(out) + "\n"


def test_the_cli_reference_page_is_the_parser():
    want = reference()
    have = REFERENCE.read_text()
    if have != want:
        diff = "\n".join(difflib.unified_diff(have.splitlines(), want.splitlines(), "docs/cli.md", "parser",
                                              lineterm="", n=1))
        pytest.fail("docs/cli.md differs from the parser (PYTHONPATH=src python tests/test_cli_help.py --write):\n"
                    + diff[:3000])


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["--write"]:
        REFERENCE.write_text(reference())
        print(f"wrote {REFERENCE}")
    else:
        sys.stdout.write(reference())
