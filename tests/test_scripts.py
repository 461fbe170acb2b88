"""The helper scripts: scripts/mutation lists its modules and refuses unknown ones (a mutation run itself
takes minutes and is not part of the suite; docs/testing.md records its scores); scripts/compile-kernels fills
numba's cache before the test workers start, spreads its groups over the processes and names a group that fails."""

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


def _compile_kernels(*args, env=None):
    import os

    return subprocess.run([sys.executable, str(ROOT / "scripts" / "compile-kernels"), *args], capture_output=True,
                          text=True, env=None if env is None else dict(os.environ, **env))


def test_compile_kernels_lists_its_groups_and_refuses_bad_arguments():
    groups = _compile_kernels("--list").stdout.split()
    assert groups[0] == "friction_path" and len(groups) == len(set(groups)) == 7
    for args, msg in ((["no_such_group"], "error: unknown group 'no_such_group' (groups: friction_path, "),
                      (["--jobs", "0"], "error: --jobs must be at least 1, got 0")):
        res = _compile_kernels(*args)
        assert res.returncode == 2 and res.stderr.startswith(msg), res.stderr


def test_compile_kernels_spreads_the_groups_longest_first_to_the_least_loaded_process():
    import importlib.machinery
    import importlib.util

    loader = importlib.machinery.SourceFileLoader("vnlkit_compile_kernels", str(ROOT / "scripts" / "compile-kernels"))
    ck = importlib.util.module_from_spec(importlib.util.spec_from_loader(loader.name, loader))
    loader.exec_module(ck)
    every = list(ck.GROUPS)
    two = ck.shares(every, 2)
    assert sorted(g for s in two for g in s) == sorted(every)  # each group once
    assert two[0][0] == "friction_path" and "friction_path" not in two[1]  # the longest alone first
    loads = [sum(ck.GROUPS[g][1] for g in s) for s in two]
    assert abs(loads[0] - loads[1]) <= max(c for _, c in ck.GROUPS.values())  # the greedy bound
    assert ck.shares(["faces"], 4) == [["faces"]] and ck.shares(every, 1) == [sorted(every, key=lambda g: -ck.GROUPS[g][1])]


def test_compile_kernels_fills_numbas_cache_and_reports_a_failed_group(tmp_path):
    # a group compiles its kernels into numba's cache (here NUMBA_CACHE_DIR), where a later process finds them
    res = _compile_kernels("closed_form", env={"NUMBA_CACHE_DIR": str(tmp_path / "cache")})
    assert res.returncode == 0 and res.stdout.startswith("compiled the kernels (1 group, 1 process) in "), res.stderr
    assert any("_closed_form_rows" in p.name for p in (tmp_path / "cache").rglob("*.nbc"))
    # a group that fails is named with its error, exit 1 (scripts/test goes on: the tests show the error)
    broken = tmp_path / "broken" / "vnlkit"
    broken.mkdir(parents=True)
    (broken / "__init__.py").write_text("raise ImportError('broken on purpose')\n")
    res = _compile_kernels("closed_form", "tip_inverse", env={"PYTHONPATH": str(broken.parent)})
    assert res.returncode == 1
    assert res.stderr.startswith("note: compile-kernels: some groups failed (the tests that use them compile their "
                                 "kernels and show the error): ")
    assert "ImportError: broken on purpose" in res.stderr and "closed_form" in res.stderr and "tip_inverse" in res.stderr
