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


def test_mutation_script_stops_a_worker_that_eats_memory(monkeypatch):
    """A mutant that loops appending grows by gigabytes a minute: the run stops its worker past the limit (here
    lowered to 50 MB for a worker of 120 MB) and leaves the others of its group alone."""
    import importlib.machinery
    import importlib.util
    import os
    import time

    import pytest

    if not pathlib.Path("/proc").is_dir():
        pytest.skip("stop_hogs reads /proc (Linux)")
    loader = importlib.machinery.SourceFileLoader("vnlkit_mutation_script", str(ROOT / "scripts" / "mutation"))
    spec = importlib.util.spec_from_loader(loader.name, loader)
    script = importlib.util.module_from_spec(spec)
    loader.exec_module(script)
    code = "import time; x = bytearray({size}); [x.__setitem__(i, 1) for i in range(0, len(x), 4096)]; time.sleep(60)"
    hog = subprocess.Popen([sys.executable, "-c", code.format(size=120_000_000)], start_new_session=True)
    small = subprocess.Popen([sys.executable, "-c", code.format(size=1000)], start_new_session=True)
    try:
        time.sleep(1.5)  # both allocated
        monkeypatch.setattr(script, "MEMORY_LIMIT_KB", 50_000)
        script.stop_hogs(hog.pid)
        script.stop_hogs(small.pid)
        assert hog.wait(timeout=10) == -9
        assert small.poll() is None  # under the limit: left running
    finally:
        for p in (hog, small):
            if p.poll() is None:
                os.killpg(p.pid, 9)
                p.wait()
