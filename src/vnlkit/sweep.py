"""Datasets: sweeps of tensions to Parquet, in chunks (flat memory), locally or on a Dask cluster.

Optional extras: ``data`` (pyarrow, tqdm) for :func:`sweep`, ``dist`` (dask,
distributed) for the cluster.  Every chunk is computed from its own index --
random rows from ``seed`` and the chunk index, grid rows from their position
in the grid -- so a dataset is the same however it is split across workers.

Columns: ``tension_{j}_N``, ``joint_angle_{k}_rad``, ``tip_{x,y,z}_m``,
``tip_R{ij}`` (the tip rotation, row-major), ``status`` (0 = valid, see
:class:`vnlkit.Status`) and ``valid``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._io import load

__all__ = ["SweepSpec", "sweep", "chunk_tensions", "chunk_table", "columns"]


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes
    ----------
    n_rows : int
        Rows in all.
    low, high : float
        N, the tension range of every tendon.
    mode : str
        ``"random"`` (uniform, independent per tendon) or ``"grid"``.
    grid : int
        Points per tendon for ``"grid"`` (``n_rows = grid ** n_tendons``).
    chunk : int
        Rows per chunk (and per Parquet row group / partition).
    seed : int
        Random seed.
    """

    n_rows: int
    low: float
    high: float
    mode: str = "random"
    grid: int = 0
    chunk: int = 100_000
    seed: int = 0

    @property
    def n_chunks(self) -> int:
        return max(1, math.ceil(self.n_rows / self.chunk))


def random_spec(n_rows, low, high, chunk=100_000, seed=0) -> SweepSpec:
    _check_range(low, high)
    if n_rows < 1:
        raise ValueError(f"Expected at least 1 row, got {n_rows}")
    return SweepSpec(int(n_rows), float(low), float(high), "random", 0, int(chunk), int(seed))


def grid_spec(n_tendons, points, low, high, chunk=100_000) -> SweepSpec:
    _check_range(low, high)
    if points < 1:
        raise ValueError(f"Expected at least 1 grid point per tendon, got {points}")
    return SweepSpec(int(points) ** n_tendons, float(low), float(high), "grid", int(points), int(chunk), 0)


def _check_range(low, high):
    if not (math.isfinite(low) and math.isfinite(high) and 0 <= low <= high):
        raise ValueError(f"Expected a tension range 0 <= LO <= HI (N), got {low:g},{high:g}")


def chunk_tensions(spec: SweepSpec, n_tendons: int, index: int) -> np.ndarray:
    """The tensions of chunk ``index``, ``(rows, n_tendons)`` N."""
    start = index * spec.chunk
    stop = min(spec.n_rows, start + spec.chunk)
    if spec.mode == "random":
        rng = np.random.default_rng([spec.seed, index])
        return rng.uniform(spec.low, spec.high, (stop - start, n_tendons))
    levels = np.linspace(spec.low, spec.high, spec.grid) if spec.grid > 1 else np.array([spec.low])
    idx = np.unravel_index(np.arange(start, stop), (spec.grid,) * n_tendons)
    return np.stack([levels[i] for i in idx], axis=-1)


def columns(manipulator) -> list[str]:
    m = manipulator
    return ([f"tension_{j}_N" for j in range(m.n_tendons)] + [f"joint_angle_{k}_rad" for k in range(1, m.n_joints + 1)]
            + ["tip_x_m", "tip_y_m", "tip_z_m"] + [f"tip_R{i}{j}" for i in range(3) for j in range(3)]
            + ["status", "valid"])


def chunk_table(manipulator, spec: SweepSpec, index: int):
    """The pyarrow Table of chunk ``index`` (solved with :func:`vnlkit.solve`)."""
    import pyarrow as pa

    from ._statics import solve

    m = load(manipulator)
    T = chunk_tensions(spec, m.n_tendons, index)
    res = solve(m, T)
    pose = res.tip_pose
    arrays = [T[:, j] for j in range(m.n_tendons)] + [res.joint_angles[:, k] for k in range(m.n_joints)]
    arrays += [pose[:, 0, 3], pose[:, 1, 3], pose[:, 2, 3]] + [pose[:, i, j] for i in range(3) for j in range(3)]
    arrays += [res.status.astype(np.int8), res.valid]
    return pa.table([pa.array(np.ascontiguousarray(a)) for a in arrays], names=columns(m))


def _write_part(manipulator, spec, index, directory):
    """Worker task: compute chunk ``index`` and write it as one partition file; returns (path, rows, bad rows)."""
    import pyarrow.parquet as pq

    table = chunk_table(manipulator, spec, index)
    path = Path(directory) / f"part-{index:05d}.parquet"
    pq.write_table(table, path)
    valid = table.column("valid").to_numpy(zero_copy_only=False)
    return str(path), table.num_rows, int((~valid).sum())


def sweep(manipulator, spec: SweepSpec, output, *, dask_address: str | None = None, workers: int | None = None,
          progress: bool = True) -> dict:
    """Solve every row of ``spec`` and write a Parquet file (or, on Dask, a partitioned dataset).

    Locally, chunks are appended as row groups of one file, so memory stays at
    one chunk.  With ``dask_address`` (an existing scheduler) or ``workers``
    (a local cluster of that many single-threaded worker processes) each chunk
    is a task that writes ``output/part-NNNNN.parquet``.

    Returns
    -------
    dict
        ``rows``, ``invalid_rows``, ``chunks``, ``path`` and ``files``.
    """
    m = load(manipulator)
    out = Path(output)
    if dask_address is None and workers is None:
        import pyarrow.parquet as pq

        bar = _progress(spec.n_chunks, progress)
        writer = None
        rows = bad = 0
        try:
            for i in range(spec.n_chunks):
                table = chunk_table(m, spec, i)
                if writer is None:
                    out.parent.mkdir(parents=True, exist_ok=True)
                    writer = pq.ParquetWriter(out, table.schema)
                writer.write_table(table)
                rows += table.num_rows
                bad += int((~table.column("valid").to_numpy(zero_copy_only=False)).sum())
                bar.update(1)
        finally:
            if writer is not None:
                writer.close()
            bar.close()
        return {"rows": rows, "invalid_rows": bad, "chunks": spec.n_chunks, "path": str(out), "files": [str(out)]}

    from dask.distributed import Client, LocalCluster, as_completed

    out.mkdir(parents=True, exist_ok=True)
    cluster = None
    if dask_address is not None:
        client = Client(dask_address)
    else:
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(_write_part, m, spec, i, str(out.resolve()), pure=False) for i in range(spec.n_chunks)]
        bar = _progress(len(futures), progress)
        files, rows, bad = [], 0, 0
        for fut in as_completed(futures):
            path, n, b = fut.result()
            files.append(path)
            rows += n
            bad += b
            bar.update(1)
        bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return {"rows": rows, "invalid_rows": bad, "chunks": spec.n_chunks, "path": str(out), "files": sorted(files)}


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress(total, enabled):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, unit="chunk", desc="sweep")
