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
