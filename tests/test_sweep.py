"""Datasets: chunked Parquet sweeps, locally and on a local Dask cluster, checked row by row."""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import sweep as sw
from vnlkit.cli import main

pq = pytest.importorskip("pyarrow.parquet")


def _check_rows(m, table):
    cols = sw.columns(m)
    assert table.schema.names == cols
    T = np.stack([table.column(f"tension_{j}_N").to_numpy() for j in range(m.n_tendons)], axis=-1)
    ref = vnlkit.solve(m, T)
    phi = np.stack([table.column(f"joint_angle_{k}_rad").to_numpy() for k in range(1, m.n_joints + 1)], axis=-1)
    np.testing.assert_allclose(phi, ref.joint_angles, rtol=0, atol=1e-15)
    tip = np.stack([table.column(c).to_numpy() for c in ("tip_x_m", "tip_y_m", "tip_z_m")], axis=-1)
    np.testing.assert_allclose(tip, ref.tip_pose[:, :3, 3], rtol=0, atol=1e-15)
    R = np.stack([table.column(f"tip_R{i}{j}").to_numpy() for i in range(3) for j in range(3)], axis=-1)
    np.testing.assert_allclose(R.reshape(-1, 3, 3), ref.tip_pose[:, :3, :3], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(table.column("valid").to_numpy(), ref.valid)
    return T


def test_local_sweep_in_chunks(tmp_path):
    m = vnlkit.load("paper-6")
    spec = sw.random_spec(2500, 0.2, 3.0, chunk=1000, seed=7)
    info = sw.sweep(m, spec, tmp_path / "d.parquet", progress=False)
    assert info["rows"] == 2500 and info["chunks"] == 3
    f = pq.ParquetFile(tmp_path / "d.parquet")
    assert f.metadata.num_row_groups == 3
    T = _check_rows(m, f.read())
    assert T.min() >= 0.2 and T.max() <= 3.0


def test_grid_sweep_covers_the_grid(tmp_path):
    m = vnlkit.load("paper-3")
    spec = sw.grid_spec(m.n_tendons, 4, 0.5, 2.0, chunk=10)
    sw.sweep(m, spec, tmp_path / "g.parquet", progress=False)
    T = _check_rows(m, pq.read_table(tmp_path / "g.parquet"))
    assert len(T) == 64 and len({tuple(r) for r in T}) == 64
    np.testing.assert_allclose(np.unique(T), np.linspace(0.5, 2.0, 4))


def test_zero_tension_rows_are_flagged_not_dropped(tmp_path):
    m = vnlkit.load("paper-1")
    spec = sw.grid_spec(m.n_tendons, 3, 0.0, 1.0)
    sw.sweep(m, spec, tmp_path / "z.parquet", progress=False)
    t = pq.read_table(tmp_path / "z.parquet")
    assert t.num_rows == 9
    assert t.column("valid").to_pylist().count(False) == 1  # (0, 0) leaves every joint slack
    assert t.column("status").to_pylist()[0] == vnlkit.Status.SLACK_JOINT


def test_dask_local_cluster_matches_the_local_sweep(tmp_path):
    pytest.importorskip("dask.distributed")
    m = vnlkit.load("paper-4")
    spec = sw.random_spec(3000, 0.1, 2.5, chunk=1000, seed=3)
    info = sw.sweep(m, spec, tmp_path / "parts", workers=2, progress=False)
    assert info["rows"] == 3000 and len(info["files"]) == 3
    dist = pq.read_table(tmp_path / "parts")
    _check_rows(m, dist)
    sw.sweep(m, spec, tmp_path / "local.parquet", progress=False)
    local = pq.read_table(tmp_path / "local.parquet")
    key = "tension_0_N"
    a = dist.sort_by(key).column("joint_angle_1_rad").to_numpy()
    b = local.sort_by(key).column("joint_angle_1_rad").to_numpy()
    np.testing.assert_array_equal(a, b)


def test_cli_sweep(tmp_path, capsys):
    out = tmp_path / "c.parquet"
    assert main(["sweep", "paper-2", "--random", "500", "--tension-range", "0.5,2", "-o", str(out),
                 "--no-progress"]) == 0
    assert "wrote 500 rows" in capsys.readouterr().out
    _check_rows(vnlkit.load("paper-2"), pq.read_table(out))
    assert main(["sweep", "paper-2", "--random", "5", "--tension-range", "2,1", "-o", str(out)]) == 2
    assert "tension range" in capsys.readouterr().err
    assert main(["sweep", "paper-2", "--tension-range", "1,2", "-o", str(out)]) == 2


# --- self-describing data -------------------------------------------------------------------------------


def test_metadata_and_read_sweep(tmp_path, capsys):
    out = tmp_path / "s.parquet"
    assert main(["sweep", "paper-4", "--random", "1200", "--chunk", "500", "--seed", "9", "--tension-range", "0.2,3",
                 "-o", str(out), "--no-progress"]) == 0
    table, m = vnlkit.read_sweep(out)
    ref = vnlkit.load("paper-4")
    assert vnlkit.dumps_toml(m) == vnlkit.dumps_toml(ref) and m.name == "paper-4"
    _check_rows(m, table)
    meta = sw.read_sweep(out).metadata
    from vnlkit._tensions import STATUS_MESSAGES

    assert meta["complete"] is True and meta["version"] == vnlkit.__version__
    assert meta["seed"] == 9 and meta["tension_range_N"] == [0.2, 3.0] and meta["mode"] == "random"
    assert meta["rows"] == 1200 and meta["chunk_rows"] == 500 and meta["chunks"] == 3 and meta["grid_points"] is None
    assert meta["status_codes"] == {str(k): v for k, v in STATUS_MESSAGES.items()}
    assert meta["command"] == (f"vnlkit sweep paper-4 --random 1200 --tension-range 0.2,3 --chunk 500 --seed 9 "
                               f"-o {out}")
    assert set(meta["columns"]) == set(table.schema.names)
    raw = pq.ParquetFile(out).schema_arrow.metadata  # plain pyarrow sees the same keys
    assert raw[b"vnlkit.manipulator_toml"].decode() == vnlkit.dumps_toml(ref)
    # a grid records its points and no seed
    g = tmp_path / "g.parquet"
    sw.sweep("paper-1", sw.grid_spec(2, 3, 0.5, 1.5), g, progress=False)
    mg = vnlkit.read_sweep(g).metadata
    assert mg["mode"] == "grid" and mg["grid_points"] == 3 and mg["seed"] is None and mg["rows"] == 9
    assert mg["command"] == "vnlkit.sweep() (Python API)"


def test_read_sweep_of_a_partitioned_dataset(tmp_path):
    pytest.importorskip("dask.distributed")
    spec = sw.random_spec(2500, 0.1, 2.5, chunk=1000, seed=3)
    sw.sweep("paper-2", spec, tmp_path / "parts", workers=2, progress=False)
    sw.sweep("paper-2", spec, tmp_path / "local.parquet", progress=False)
    names = sorted(p.name for p in (tmp_path / "parts").iterdir())
    assert names == ["_common_metadata", "part-00000.parquet", "part-00001.parquet", "part-00002.parquet"]
    dist, m = vnlkit.read_sweep(tmp_path / "parts")
    local, _ = vnlkit.read_sweep(tmp_path / "local.parquet")
    assert dist.equals(local)  # same rows in the same order
    assert vnlkit.read_sweep(tmp_path / "parts").metadata["complete"] is True
    assert pq.read_table(tmp_path / "parts").num_rows == 2500  # plain pyarrow reads it too


def test_read_sweep_refuses_what_is_not_a_complete_sweep(tmp_path):
    import pyarrow as pa

    pq.write_table(pa.table({"a": [1, 2]}), tmp_path / "x.parquet")
    with pytest.raises(vnlkit.FileFormatError, match="not a vnlkit sweep"):
        vnlkit.read_sweep(tmp_path / "x.parquet")
    (tmp_path / "y.parquet").write_text("not parquet")
    with pytest.raises(vnlkit.FileFormatError, match="not a Parquet"):
        vnlkit.read_sweep(tmp_path / "y.parquet")
    with pytest.raises(FileNotFoundError):
        vnlkit.read_sweep(tmp_path / "none.parquet")
    spec = sw.random_spec(300, 0.5, 2, chunk=100)
    _interrupt_after(2, "paper-1", spec, tmp_path / "z.parquet")
    with pytest.raises(vnlkit.FileFormatError, match="not a complete vnlkit sweep"):
        vnlkit.read_sweep(tmp_path / "z.parquet.partial")


# --- outputs never broken: --overwrite, --resume, interruptions ---------------------------------------------


def _interrupt_after(n_chunks, m, spec, out, **kw):
    """Run a sweep that is interrupted (KeyboardInterrupt) when chunk ``n_chunks`` starts."""
    orig = sw.chunk_table
    calls = []

    def flaky(*a, **k):
        calls.append(1)
        if len(calls) > n_chunks:
            raise KeyboardInterrupt
        return orig(*a, **k)

    sw.chunk_table = flaky
    try:
        with pytest.raises(KeyboardInterrupt):
            sw.sweep(m, spec, out, progress=False, **kw)
    finally:
        sw.chunk_table = orig


def test_existing_dataset_refused_overwritten_or_resumed(tmp_path, capsys):
    out = tmp_path / "d.parquet"
    args = ["sweep", "paper-2", "--random", "500", "--chunk", "200", "--tension-range", "0.5,2", "-o", str(out),
            "--no-progress"]
    assert main(args) == 0
    first = out.read_bytes()
    capsys.readouterr()
    assert main(args + ["--seed", "1"]) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "--overwrite" in err and "--resume" in err
    assert out.read_bytes() == first
    assert main(args + ["--resume"]) == 0  # complete with the same parameters: nothing to do
    assert "already complete" in capsys.readouterr().out and out.read_bytes() == first
    assert main(args + ["--resume", "--seed", "1"]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    assert main(args + ["--overwrite", "--resume"]) == 2
    assert main(args + ["--overwrite", "--seed", "1"]) == 0
    assert out.read_bytes() != first and vnlkit.read_sweep(out).metadata["seed"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.parquet"]


def test_interrupted_sweep_keeps_the_earlier_dataset_and_resumes_exactly(tmp_path, capsys):
    spec = sw.random_spec(1000, 0.2, 3.0, chunk=150, seed=4)  # 7 chunks, the last one short
    ref = tmp_path / "ref.parquet"
    sw.sweep("paper-6", spec, ref, progress=False)
    out = tmp_path / "d.parquet"
    sw.sweep("paper-6", sw.random_spec(100, 0.2, 3.0, seed=99), out, progress=False)
    earlier = out.read_bytes()
    _interrupt_after(3, "paper-6", spec, out, overwrite=True)
    assert out.read_bytes() == earlier
    stage = tmp_path / "d.parquet.partial"
    assert sorted(p.name for p in stage.glob("part-*")) == [f"part-0000{i}.parquet" for i in range(3)]
    with pytest.raises(FileExistsError, match="interrupted sweep.*--resume"):
        sw.sweep("paper-6", spec, out, progress=False)
    with pytest.raises(ValueError, match="differs in seed"):
        sw.sweep("paper-6", sw.random_spec(1000, 0.2, 3.0, chunk=150, seed=5), out, progress=False, resume=True)
    with sw._locked(stage):  # another process still writing it: refused
        with pytest.raises(FileExistsError, match="another sweep is writing"):
            sw.sweep("paper-6", spec, out, progress=False, resume=True)
    _interrupt_after(2, "paper-6", spec, out, resume=True)  # interrupted again: 5 chunks now
    assert len(list(stage.glob("part-*"))) == 5 and out.read_bytes() == earlier
    info = sw.sweep("paper-6", spec, out, progress=False, resume=True)
    assert info["resumed_chunks"] == 5 and info["rows"] == 1000
    assert not stage.exists()
    a, b = pq.read_table(out), pq.read_table(ref)
    assert a.equals(b) and a.schema.metadata == b.schema.metadata  # bit for bit, metadata included
    assert pq.ParquetFile(out).metadata.num_row_groups == 7


def test_sweep_killed_with_sigkill_then_resumed(tmp_path):
    """A sweep killed (SIGKILL) midway over an earlier dataset: the earlier one survives; --resume finishes it."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "d.parquet"
    base = ["sweep", "paper-6", "--random", "3000", "--chunk", "250", "--tension-range", "0.2,3", "--seed", "11",
            "--no-progress"]
    assert main(base + ["-o", str(tmp_path / "ref.parquet")]) == 0
    assert main(["sweep", "paper-6", "--random", "50", "--tension-range", "1,2", "-o", str(out), "--no-progress"]) == 0
    earlier = out.read_bytes()
    slow = ("import sys, time\nimport vnlkit.sweep as sw\norig = sw.chunk_table\n"
            "def slow(*a, **k):\n    time.sleep(0.15)\n    return orig(*a, **k)\n"
            "sw.chunk_table = slow\nfrom vnlkit.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    src = str(__import__("pathlib").Path(vnlkit.__file__).resolve().parent.parent)
    env = dict(os.environ, PYTHONPATH=src, PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.Popen([sys.executable, "-c", slow, *base, "-o", str(out), "--overwrite"], env=env)
    stage = tmp_path / "d.parquet.partial"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(stage.glob("part-*.parquet"))) < 4:
        assert proc.poll() is None, "the sweep ended before it could be killed"
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    done = len(list(stage.glob("part-*.parquet")))
    assert 4 <= done < 12
    assert out.read_bytes() == earlier  # the earlier dataset, byte for byte
    assert main(base + ["-o", str(out)]) == 2  # neither flag: refused
    assert main(base + ["-o", str(out), "--resume"]) == 0
    a, b = vnlkit.read_sweep(out), vnlkit.read_sweep(tmp_path / "ref.parquet")
    assert a.table.equals(b.table)
    ma, mb = a.metadata, b.metadata
    assert ma.pop("command") == mb.pop("command").replace("ref.parquet", "d.parquet")
    assert ma == mb
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.parquet", "ref.parquet"]


def test_failed_write_keeps_chunks_for_resume(tmp_path, capsys):
    """The file-size limit hits while assembling the file: the earlier dataset survives, the chunks are kept."""
    import resource
    import signal
    import subprocess
    import sys

    out = tmp_path / "d.parquet"
    args = ["sweep", "paper-2", "--random", "3000", "--chunk", "1000", "--tension-range", "0.5,2", "-o", str(out),
            "--no-progress"]
    assert main(args) == 0
    earlier = out.read_bytes()
    part_size = 300_000  # a 1000-row part of paper-2 is ~250 kB, the whole file ~630 kB

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (part_size, part_size))

    src = str(__import__("pathlib").Path(vnlkit.__file__).resolve().parent.parent)
    import os

    env = dict(os.environ, PYTHONPATH=src, PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([sys.executable, "-m", "vnlkit.cli", *args, "--seed", "8", "--overwrite"], env=env,
                          capture_output=True, text=True, preexec_fn=limit, timeout=300)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "could not write" in proc.stderr and "3 of 3 chunks are kept" in proc.stderr
    assert out.read_bytes() == earlier
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.parquet", "d.parquet.partial"]
    assert main(args + ["--seed", "8", "--resume"]) == 0
    assert "(3 resumed)" in capsys.readouterr().out
    ref = tmp_path / "ref.parquet"
    assert main([*args[:-3], "-o", str(ref), "--no-progress", "--seed", "8"]) == 0
    assert pq.read_table(out).equals(pq.read_table(ref))


def test_interrupted_local_sweep_resumed_on_dask_and_directory_overwrite(tmp_path):
    pytest.importorskip("dask.distributed")
    spec = sw.random_spec(2000, 0.2, 3.0, chunk=400, seed=2)
    sw.sweep("paper-4", spec, tmp_path / "ref.parquet", progress=False)
    out = tmp_path / "parts"
    _interrupt_after(2, "paper-4", spec, out)  # the chunks are the same files locally and on Dask
    info = sw.sweep("paper-4", spec, out, workers=2, progress=False, resume=True)
    assert info["resumed_chunks"] == 2 and len(info["files"]) == 5
    assert vnlkit.read_sweep(out).table.equals(vnlkit.read_sweep(tmp_path / "ref.parquet").table)
    # --overwrite: a directory dataset replaced by a single file, only once complete
    sw.sweep("paper-4", spec, out, progress=False, overwrite=True)
    assert out.is_file() and vnlkit.read_sweep(out).table.equals(pq.read_table(tmp_path / "ref.parquet"))
    # a directory that is not a dataset is never replaced
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("x")
    with pytest.raises(FileExistsError, match="not a vnlkit dataset directory"):
        sw.sweep("paper-4", spec, mine, progress=False, overwrite=True)
    assert (mine / "thesis.tex").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "parts", "ref.parquet"]


def test_chunk_rows_depend_only_on_seed_and_index():
    """What makes --resume exact: chunk i is the same whatever else the sweep holds or whichever ran first."""
    a = sw.random_spec(1000, 0.2, 3.0, chunk=300, seed=5)
    b = sw.random_spec(1_000_000, 0.2, 3.0, chunk=300, seed=5)
    for i in range(3):
        np.testing.assert_array_equal(sw.chunk_tensions(a, 8, i), sw.chunk_tensions(b, 8, i))
    assert not np.array_equal(sw.chunk_tensions(a, 8, 1), sw.chunk_tensions(a, 8, 2))
    assert not np.array_equal(sw.chunk_tensions(a, 8, 1), sw.chunk_tensions(sw.random_spec(1000, 0.2, 3.0, chunk=300,
                                                                                            seed=6), 8, 1))
    assert sw.chunk_tensions(a, 8, 3).shape == (100, 8)  # the last chunk is short
    assert sw._part_name(b, 3333) == "part-03333.parquet" and sw._part_name(sw.random_spec(10**6, 0, 1, chunk=1),
                                                                          7) == "part-000007.parquet"


def test_motor_space_sweep_and_its_conventions(tmp_path, capsys):
    """`sweep --displacement-range` (mm): every row is vnlkit.solve_displacements' (slack rows flagged, not dropped),
    the metadata says what it is, and an existing dataset is refused, resumed or overwritten as a tension sweep is."""
    from vnlkit import Status

    m = vnlkit.load("paper-2").replace(tendon_stiffnesses=[2e3, 2.5e3, 1.5e3, 2e3], tendon_pretensions=[1.0] * 4)
    path = tmp_path / "e.toml"
    vnlkit.save(m, path)
    out = tmp_path / "d.parquet"
    argv = ["sweep", str(path), "--random", "300", "--displacement-range", "-1.5,1", "--chunk", "120", "--seed", "4",
            "-o", str(out), "--no-progress"]
    assert main(argv) == 0
    assert "wrote 300 rows of actuator displacements" in capsys.readouterr().out
    data = vnlkit.read_sweep(out)
    table, m2 = data
    assert m2 == m and table.schema.names == sw.columns(m, "displacement")
    D = np.stack([table.column(f"displacement_{j}_m").to_numpy() for j in range(4)], axis=-1)
    np.testing.assert_array_equal(D, np.concatenate([sw.chunk_tensions(sw.random_spec(
        300, -1.5e-3, 1e-3, chunk=120, seed=4, quantity="displacement"), 4, i) for i in range(3)]))
    assert D.min() >= -1.5e-3 and D.max() <= 1e-3
    ref = vnlkit.solve_displacements(m, D)
    T = np.stack([table.column(f"tension_{j}_N").to_numpy() for j in range(4)], axis=-1)
    np.testing.assert_allclose(T, ref.tensions, rtol=1e-12, atol=1e-15, equal_nan=True)
    slack = np.stack([table.column(f"slack_{j}").to_numpy(zero_copy_only=False) for j in range(4)], axis=-1)
    np.testing.assert_array_equal(slack, ref.slack)
    phi = np.stack([table.column(f"joint_angle_{k}_rad").to_numpy() for k in range(1, 10)], axis=-1)
    np.testing.assert_allclose(phi, ref.joint_angles, rtol=0, atol=1e-12, equal_nan=True)
    tip = np.stack([table.column(c).to_numpy() for c in ("tip_x_m", "tip_y_m", "tip_z_m")], axis=-1)
    np.testing.assert_allclose(tip, ref.tip_pose[:, :3, 3], rtol=0, atol=1e-12, equal_nan=True)
    status = table.column("status").to_numpy()
    np.testing.assert_array_equal(status, ref.status)
    assert slack.any() and (status == Status.SLACK_JOINT).any() and (status == 0).any()  # both kinds present
    assert np.isnan(phi[status == Status.SLACK_JOINT]).any() and not np.isnan(phi[status == 0]).any()
    meta = data.metadata
    assert meta["quantity"] == "displacement" and meta["displacement_range_m"] == [-1.5e-3, 1e-3]
    assert meta["tension_range_N"] is None and meta["tendon_stiffnesses_N_per_m"] == [2e3, 2.5e3, 1.5e3, 2e3]
    assert "--displacement-range -1.5,1" in meta["command"] and meta["complete"]
    assert "actuator displacement" in meta["columns"]["displacement_0_m"]
    # the conventions of a tension sweep: refused, resumed (nothing to do), overwritten
    assert main(argv) == 2 and "exists: --overwrite replaces it" in capsys.readouterr().err
    assert main(argv + ["--resume"]) == 0 and "nothing to resume" in capsys.readouterr().out
    assert main(argv[:5] + ["-1,1"] + argv[6:] + ["--resume"]) == 2
    assert "is not an interrupted sweep with these parameters" in capsys.readouterr().err
    assert main(argv + ["--overwrite"]) == 0
    capsys.readouterr()
    again = vnlkit.read_sweep(out).table
    for name in table.schema.names:  # the same rows, bit for bit (NaN where a joint is undefined)
        np.testing.assert_array_equal(again.column(name).to_numpy(zero_copy_only=False),
                                      table.column(name).to_numpy(zero_copy_only=False))


def test_cli_sweep_with_friction(tmp_path, capsys):
    # `sweep --friction MU`: every row on its monotone-loading branch, the coefficient in the dataset's manipulator
    out = tmp_path / "f.parquet"
    assert main(["sweep", "paper-1", "--random", "40", "--tension-range", "0.5,2", "--friction", "0.1", "-o",
                 str(out), "--no-progress"]) == 0
    table, m = vnlkit.read_sweep(out)
    assert m.tendon_friction.tolist() == [0.1, 0.1]
    T = np.stack([table.column(f"tension_{j}_N").to_numpy() for j in range(m.n_tendons)], axis=-1)
    phi = np.stack([table.column(f"joint_angle_{k}_rad").to_numpy() for k in range(1, m.n_joints + 1)], axis=-1)
    ref = vnlkit.solve(vnlkit.load("paper-1"), T, friction=0.1)
    np.testing.assert_allclose(phi, ref.joint_angles, rtol=0, atol=1e-12)
    assert np.abs(phi - vnlkit.solve(vnlkit.load("paper-1"), T).joint_angles).max() > 1e-3  # friction matters
    assert main(["sweep", "paper-1", "--random", "4", "--tension-range", "0.5,2", "--friction", "-1", "-o",
                 str(tmp_path / "g.parquet")]) == 2
    assert capsys.readouterr().err.startswith("error: --friction")
