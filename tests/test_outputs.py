"""Outputs are never broken: every command writes under a temporary name and renames when complete.

A write that fails (an exception, or the file-size limit of ``setrlimit(RLIMIT_FSIZE)`` with SIGXFSZ
ignored, which makes ``write`` fail with EFBIG as a full disk would) leaves the earlier output byte for
byte, no temporary files and no empty directories; the CLI prints one ``error:`` line and exits 2.
"""

from __future__ import annotations

import os
import pathlib
import resource
import signal
import subprocess
import sys

import pytest

import vnlkit
from vnlkit import _atomic
from vnlkit.cli import main

SRC = str(pathlib.Path(vnlkit.__file__).resolve().parent.parent)


def _env():
    env = dict(os.environ, PYTHONPATH=SRC, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    env.pop("VNLKIT_DEBUG", None)
    return env


def run_cli(args, cwd, fsize=None):
    """``vnlkit ARGS`` in a subprocess, optionally under a file-size limit (bytes)."""
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return subprocess.run([sys.executable, "-m", "vnlkit.cli", *args], cwd=cwd, env=_env(), capture_output=True,
                          text=True, timeout=300, preexec_fn=limit if fsize is not None else None)


def snapshot(root: pathlib.Path) -> dict:
    """Every file and directory under ``root`` (hidden ones included) with its bytes."""
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))}


def assert_one_error_line(proc):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "Traceback" not in proc.stderr


# --- the module itself -------------------------------------------------------------------------------


def test_atomic_path_replaces_on_success_and_keeps_mode_and_suffix(tmp_path):
    f = tmp_path / "a.txt"
    f.write_text("old")
    f.chmod(0o640)
    with _atomic.atomic_path(f) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".a.txt.tmp-") and tmp.suffix == ".txt"
        tmp.write_text("new")
        assert f.read_text() == "old"  # not touched until the block ends
    assert f.read_text() == "new" and (f.stat().st_mode & 0o777) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    g = tmp_path / "b.txt"
    _atomic.write_text(g, "x")
    mask = os.umask(0)
    os.umask(mask)
    assert (g.stat().st_mode & 0o777) == 0o666 & ~mask


def test_atomic_path_failure_leaves_the_earlier_file(tmp_path):
    f = tmp_path / "a.bin"
    f.write_bytes(b"earlier\x00bytes")
    with pytest.raises(RuntimeError):
        with _atomic.atomic_path(f) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("boom")
    assert f.read_bytes() == b"earlier\x00bytes"
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]
    with pytest.raises(_atomic.WriteError, match=r"could not write .*a\.bin: .*earlier file is untouched"):
        with _atomic.atomic_path(f) as tmp:
            raise OSError(28, "No space left on device")
    assert f.read_bytes() == b"earlier\x00bytes"


def test_missing_parent_is_an_error_naming_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.* does not exist"):
        _atomic.write_text(tmp_path / "nope" / "a.txt", "x")
    with pytest.raises(FileNotFoundError, match="nope"):
        vnlkit.save(vnlkit.load("paper-1"), tmp_path / "nope" / "m.toml")
    (tmp_path / "file").write_text("")
    with pytest.raises(NotADirectoryError):
        _atomic.write_text(tmp_path / "file" / "a.txt", "x")
    with pytest.raises(IsADirectoryError):
        _atomic.write_text(tmp_path, "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_symlink_is_followed(tmp_path):
    target = tmp_path / "real.toml"
    target.write_text("old")
    link = tmp_path / "link.toml"
    link.symlink_to(target)
    vnlkit.save(vnlkit.load("paper-1"), link)
    assert link.is_symlink() and vnlkit.load(target).n_joints == vnlkit.load("paper-1").n_joints


def test_staged_dir_new_existing_and_failed(tmp_path):
    d = tmp_path / "out"
    with _atomic.staged_dir(d) as stage:
        (stage / "disk-0.stl").write_text("a")
        (stage / "disk-1.stl").write_text("b")
        assert not d.exists()
    assert sorted(p.name for p in d.iterdir()) == ["disk-0.stl", "disk-1.stl"]
    (d / "mine.txt").write_text("user file")
    before = snapshot(tmp_path)
    with pytest.raises(KeyError):
        with _atomic.staged_dir(d, stale="disk-*.stl") as stage:
            (stage / "disk-0.stl").write_text("A")
            raise KeyError("x")
    assert snapshot(tmp_path) == before
    with _atomic.staged_dir(d, stale="disk-*.stl") as stage:
        (stage / "disk-0.stl").write_text("A")
    assert snapshot(d) == {"disk-0.stl": b"A", "mine.txt": b"user file"}  # disk-1.stl was stale
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("exchange", [True, False])
def test_replace_path_swaps_directories(tmp_path, monkeypatch, exchange):
    if not exchange:
        monkeypatch.setattr(_atomic, "_exchange", lambda a, b: False)
    old, new = tmp_path / "ds", tmp_path / "stage"
    old.mkdir()
    (old / "part-0.parquet").write_text("old")
    (old / "part-1.parquet").write_text("old")
    new.mkdir()
    (new / "part-0.parquet").write_text("new")
    _atomic.replace_path(new, old)
    assert snapshot(tmp_path) == {"ds": None, "ds/part-0.parquet": b"new"}
    f = tmp_path / "f"
    f.write_text("file")
    _atomic.replace_path(f, old)  # a file over a directory
    assert snapshot(tmp_path) == {"ds": b"file"}


# --- every command, under a file-size limit over an earlier output ------------------------------------------

LIMIT = 300  # bytes: every output below is larger


@pytest.mark.parametrize("first, second", [
    (["convert", "paper-1", "-o", "out.toml"], ["convert", "paper-6", "-o", "out.toml"]),
    (["export-mjcf", "paper-1", "-o", "out.xml"], ["export-mjcf", "paper-6", "-o", "out.xml"]),
    (["export-urdf", "paper-1", "-o", "out.urdf"], ["export-urdf", "paper-6", "-o", "out.urdf"]),
    (["plot", "paper-1", "--tensions", "2,1", "-o", "out.png"], ["plot", "paper-1", "--tensions", "1,2", "-o", "out.png"]),
    (["cad", "paper-1", "-o", "disks"], ["cad", "paper-1", "-o", "disks", "--hole-mm", "0.5"]),
    (["sweep", "paper-2", "--random", "300", "--tension-range", "0.5,2", "-o", "d.parquet", "--no-progress"],
     ["sweep", "paper-2", "--random", "300", "--tension-range", "0.5,2", "-o", "d.parquet", "--no-progress",
      "--seed", "5", "--overwrite"]),
], ids=["convert", "export-mjcf", "export-urdf", "plot", "cad", "sweep"])
def test_a_write_that_fails_leaves_the_earlier_output(tmp_path, first, second):
    if first[0] == "plot":
        pytest.importorskip("matplotlib")
    if first[0] == "cad":
        pytest.importorskip("trimesh")
        pytest.importorskip("manifold3d")
    if first[0] == "sweep":
        pytest.importorskip("pyarrow")
    ok = run_cli(first, tmp_path)
    assert ok.returncode == 0, ok.stderr
    before = snapshot(tmp_path)
    assert any(v is not None and len(v) > LIMIT for v in before.values())
    bad = run_cli(second, tmp_path, fsize=LIMIT)
    assert_one_error_line(bad)
    assert "could not write" in bad.stderr and ("File too large" in bad.stderr or "too large" in bad.stderr.lower())
    assert snapshot(tmp_path) == before  # byte for byte; no temporary, no staging directory
    again = run_cli(second, tmp_path)  # without the limit the same command works
    assert again.returncode == 0, again.stderr
    assert snapshot(tmp_path) != before


def test_reproduce_plots_fail_over_earlier_figures(tmp_path):
    pytest.importorskip("matplotlib")
    assert run_cli(["reproduce", "--plots", "figs"], tmp_path).returncode == 0
    (tmp_path / "figs" / "notes.txt").write_text("mine")
    before = snapshot(tmp_path)
    assert len([k for k in before if k.endswith(".png")]) == 6
    bad = run_cli(["reproduce", "--plots", "figs"], tmp_path, fsize=LIMIT)
    assert_one_error_line(bad)
    assert snapshot(tmp_path) == before


def test_missing_parent_directory_in_every_command(tmp_path, capsys):
    cases = [["convert", "paper-1"], ["export-mjcf", "paper-1"], ["export-urdf", "paper-1"],
             ["plot", "paper-1", "--tensions", "2,1"], ["cad", "paper-1"],
             ["sweep", "paper-1", "--random", "10", "--tension-range", "1,2", "--no-progress"]]
    for args in cases:
        out = tmp_path / "missing" / ("out.png" if args[0] == "plot" else "out")
        if args[0] == "plot":
            pytest.importorskip("matplotlib")
        assert main([*args, "-o", str(out)]) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "missing" in err and "does not exist" in err, (args, err)
    assert main(["reproduce", "--plots", str(tmp_path / "missing" / "figs")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # nothing created, not even an empty directory


def test_cad_replaces_stale_parts_and_keeps_other_files(tmp_path, capsys):
    pytest.importorskip("trimesh")
    pytest.importorskip("manifold3d")
    d = tmp_path / "disks"
    assert main(["cad", "paper-6", "-o", str(d)]) == 0
    n6 = len(list(d.glob("disk-*.stl")))
    (d / "README.txt").write_text("mine")
    assert main(["cad", "paper-1", "-o", str(d)]) == 0
    import json

    parts = json.loads((d / "disks.json").read_text())["parts"]
    assert sorted(p.name for p in d.glob("disk-*.stl")) == sorted(p["file"] for p in parts)
    assert len(parts) <= n6 and (d / "README.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["disks"]
