"""The helper scripts: scripts/mutation lists its modules and refuses unknown ones (a mutation run itself
takes minutes and is not part of the suite; docs/testing.md records its scores)."""

from __future__ import annotations

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).parent.parent


def test_mutation_script_lists_the_modules_and_their_tests():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mutation"), "--list"], capture_output=True,
                         text=True, check=True).stdout
    rows = {ln.split()[0]: ln.split()[1:] for ln in out.splitlines() if ln.strip()}
    assert rows["_tensions"][:2] == ["test_tensions.py", "test_status_flags.py"]
    assert "test_io_errors.py" in rows["_io"] and "test_cli_values.py" in rows["cli"]
    for mod in ("_statics", "_loads", "_kinematics", "_geometry", "_stiffness", "_inverse", "_io", "cli"):
        assert rows[mod] and all((ROOT / "tests" / t.split("::")[0]).is_file() for t in rows[mod])  # (file::test ids)


def test_mutation_script_rejects_an_unknown_module():
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "mutation"), "no_such_module"], capture_output=True,
                         text=True)
    assert res.returncode != 0 and "no module 'no_such_module'" in res.stderr
