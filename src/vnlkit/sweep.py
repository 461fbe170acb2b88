"""Datasets: sweeps of tensions to Parquet, in chunks (flat memory), locally or on a Dask cluster.

Optional extras: ``data`` (pyarrow, tqdm) for :func:`sweep`, ``dist`` (dask,
distributed) for the cluster.  Every chunk is computed from its own index --
random rows from ``seed`` and the chunk index, grid rows from their position
in the grid -- so a dataset is the same however it is split across workers.

Columns: ``tension_{j}_N``, ``joint_angle_{k}_rad``, ``tip_{x,y,z}_m``,
``tip_R{ij}`` (the tip rotation, row-major), ``status`` (0 = valid, see
:class:`vnlkit.Status`) and ``valid``.  A *motor-space* sweep
(``quantity="displacement"``: actuator displacements of elastic tendons,
:func:`vnlkit.solve_displacements`) has ``displacement_{j}_m`` first, then the
solved ``tension_{j}_N`` and ``slack_{j}`` (bool), then the same columns; a row
with a slack joint has status ``SLACK_JOINT`` and NaN at its undefined angles
and tip.

A dataset describes itself: its Parquet key-value metadata (keys ``vnlkit.*``)
holds the manipulator (name and explicit TOML), the vnlkit version, the mode,
seed, tension range and grid, the rows and chunks, the command, the meaning of
every status code and column, and ``vnlkit.complete = true`` once every chunk
is written.  A partitioned dataset keeps it in every part and, with
``complete``, in ``_common_metadata``.  :func:`read_sweep` returns the table and
the manipulator.

Outputs are never half-written: chunks go to ``OUTPUT.partial/`` (each file
renamed into place when complete), and the dataset replaces ``OUTPUT`` only
when every chunk is there; ``resume`` continues from the completed chunks.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ._atomic import WriteError, _failed, _fsync, atomic_path, check_parent, replace_path
from ._errors import FileFormatError
from ._io import load

__all__ = ["SweepSpec", "SweepData", "sweep", "read_sweep", "sweep_metadata", "chunk_tensions", "chunk_table",
           "columns"]


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes
    ----------
    n_rows : int
        Rows in all.
    low, high : float
        The range of every tendon's input: N for tensions, m for displacements.
    mode : str
        ``"random"`` (uniform, independent per tendon) or ``"grid"``.
    grid : int
        Points per tendon for ``"grid"`` (``n_rows = grid ** n_tendons``).
    chunk : int
        Rows per chunk (and per Parquet row group / partition).
    seed : int
        Random seed.
    quantity : str
        ``"tension"`` (the rows are tensions, :func:`vnlkit.solve`) or
        ``"displacement"`` (actuator displacements of elastic tendons,
        :func:`vnlkit.solve_displacements`, with the manipulator's stiffnesses
        and pretensions).
    """

    n_rows: int
    low: float
    high: float
    mode: str = "random"
    grid: int = 0
    chunk: int = 100_000
    seed: int = 0
    quantity: str = "tension"

    @property
    def n_chunks(self) -> int:
        return max(1, math.ceil(self.n_rows / self.chunk))


def random_spec(n_rows, low, high, chunk=100_000, seed=0, quantity="tension") -> SweepSpec:
    """``n_rows`` uniform random rows in ``[low, high]`` per tendon (N, or m for ``quantity="displacement"``)."""
    _check_range(low, high, quantity)
    if n_rows < 1:
        raise ValueError(f"Expected at least 1 row, got {n_rows}")
    return SweepSpec(int(n_rows), float(low), float(high), "random", 0, int(chunk), int(seed), quantity)


def grid_spec(n_tendons, points, low, high, chunk=100_000, quantity="tension") -> SweepSpec:
    """A full grid, ``points`` levels per tendon in ``[low, high]`` (N, or m for ``quantity="displacement"``)."""
    _check_range(low, high, quantity)
    if points < 1:
        raise ValueError(f"Expected at least 1 grid point per tendon, got {points}")
    return SweepSpec(int(points) ** n_tendons, float(low), float(high), "grid", int(points), int(chunk), 0, quantity)


def _check_range(low, high, quantity="tension"):
    if quantity == "displacement":
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(f"Expected a displacement range LO <= HI, both finite (m), got {low:g},{high:g}")
        return
    if quantity != "tension":
        raise ValueError(f"Expected `quantity` 'tension' or 'displacement', got {quantity!r}")
    if not (math.isfinite(low) and math.isfinite(high) and 0 <= low <= high):
        raise ValueError(f"Expected a tension range 0 <= LO <= HI (N), got {low:g},{high:g}")


def chunk_tensions(spec: SweepSpec, n_tendons: int, index: int) -> np.ndarray:
    """The inputs of chunk ``index``, ``(rows, n_tendons)``: tensions N (displacements m for a motor-space sweep)."""
    start = index * spec.chunk
    stop = min(spec.n_rows, start + spec.chunk)
    if spec.mode == "random":
        rng = np.random.default_rng([spec.seed, index])
        return rng.uniform(spec.low, spec.high, (stop - start, n_tendons))
    levels = np.linspace(spec.low, spec.high, spec.grid) if spec.grid > 1 else np.array([spec.low])
    idx = np.unravel_index(np.arange(start, stop), (spec.grid,) * n_tendons)
    return np.stack([levels[i] for i in idx], axis=-1)


def columns(manipulator, quantity: str = "tension") -> list[str]:
    m = manipulator
    head = [f"tension_{j}_N" for j in range(m.n_tendons)]
    if quantity == "displacement":
        head = [f"displacement_{j}_m" for j in range(m.n_tendons)] + head + [f"slack_{j}" for j in range(m.n_tendons)]
    return (head + [f"joint_angle_{k}_rad" for k in range(1, m.n_joints + 1)]
            + ["tip_x_m", "tip_y_m", "tip_z_m"] + [f"tip_R{i}{j}" for i in range(3) for j in range(3)]
            + ["status", "valid"])


def chunk_table(manipulator, spec: SweepSpec, index: int):
    """The pyarrow Table of chunk ``index`` (solved with :func:`vnlkit.solve`)."""
    import pyarrow as pa

    from ._solve import solve

    m = load(manipulator)
    X = chunk_tensions(spec, m.n_tendons, index)
    nt = m.n_tendons
    if spec.quantity == "displacement":
        from ._actuation import solve_displacements

        res = solve_displacements(m, X)
        arrays = [X[:, j] for j in range(nt)] + [res.tensions[:, j] for j in range(nt)] + \
            [res.slack[:, j] for j in range(nt)]
    else:
        res = solve(m, X)
        arrays = [X[:, j] for j in range(nt)]
    pose = res.tip_pose
    arrays += [res.joint_angles[:, k] for k in range(m.n_joints)]
    arrays += [pose[:, 0, 3], pose[:, 1, 3], pose[:, 2, 3]] + [pose[:, i, j] for i in range(3) for j in range(3)]
    arrays += [res.status.astype(np.int8), res.valid]
    return pa.table([pa.array(np.ascontiguousarray(a)) for a in arrays], names=columns(m, spec.quantity))


STAGE_SUFFIX = ".partial"
STATE_FILE = "_vnlkit_sweep.json"
LOCK_FILE = "_vnlkit_sweep.lock"
COMMON_METADATA = "_common_metadata"
_PART = re.compile(r"^part-(\d+)\.parquet$")


def _part_name(spec: SweepSpec, index: int) -> str:
    return f"part-{index:0{max(5, len(str(spec.n_chunks - 1)))}d}.parquet"


def _chunk_rows(spec: SweepSpec, index: int) -> int:
    return min(spec.n_rows, (index + 1) * spec.chunk) - index * spec.chunk


def _params(m, spec: SweepSpec) -> dict:
    """What fixes a sweep's rows: an interrupted sweep resumes only with the same."""
    from ._io import dumps_toml

    if spec.quantity == "displacement":
        return {"manipulator_toml": dumps_toml(m), "quantity": "displacement", "mode": spec.mode,
                "rows": spec.n_rows, "low_m": spec.low, "high_m": spec.high, "grid": spec.grid, "chunk": spec.chunk,
                "seed": spec.seed}
    return {"manipulator_toml": dumps_toml(m), "mode": spec.mode, "rows": spec.n_rows, "low_N": spec.low,
            "high_N": spec.high, "grid": spec.grid, "chunk": spec.chunk, "seed": spec.seed}


def _column_meanings(m, quantity="tension") -> dict:
    out = {}
    if quantity == "displacement":
        out.update({f"displacement_{j}_m": f"m, actuator displacement of tendon {j} (+ = pulled in)"
                    for j in range(m.n_tendons)})
        out.update({f"tension_{j}_N": f"N, tendon {j}'s solved tension (0 when slack)" for j in range(m.n_tendons)})
        out.update({f"slack_{j}": f"bool, tendon {j} is slack (carries 0 N)" for j in range(m.n_tendons)})
    else:
        out.update({f"tension_{j}_N": f"N, tendon {j} (the file's tendon order)" for j in range(m.n_tendons)})
    out.update({f"joint_angle_{k}_rad": f"rad, joint {k} (between disks {k - 1} and {k})"
                for k in range(1, m.n_joints + 1)})
    out.update({f"tip_{a}_m": f"m, tip position {a}, world frame" for a in "xyz"})
    out.update({f"tip_R{i}{j}": f"tip rotation matrix entry ({i}, {j}), world_R_tip" for i in range(3) for j in range(3)})
    out.update(status="int8 status code (see vnlkit.status_codes)", valid="bool, status == 0")
    return out


def sweep_metadata(m, spec: SweepSpec, command: str | None = None, complete: bool = False) -> dict[str, str]:
    """The Parquet key-value metadata of a sweep (keys ``vnlkit.*``, values text or JSON text)."""
    from . import __version__
    from ._io import dumps_toml
    from ._tensions import STATUS_MESSAGES

    meta = {
        "vnlkit.version": __version__,
        "vnlkit.manipulator": m.name or "",
        "vnlkit.manipulator_toml": dumps_toml(m),
        "vnlkit.mode": spec.mode,
        "vnlkit.rows": json.dumps(spec.n_rows),
        "vnlkit.chunk_rows": json.dumps(spec.chunk),
        "vnlkit.chunks": json.dumps(spec.n_chunks),
        "vnlkit.seed": json.dumps(spec.seed if spec.mode == "random" else None),
        "vnlkit.tension_range_N": json.dumps([spec.low, spec.high] if spec.quantity == "tension" else None),
        "vnlkit.grid_points": json.dumps(spec.grid if spec.mode == "grid" else None),
        "vnlkit.command": command or "vnlkit.sweep() (Python API)",
        "vnlkit.status_codes": json.dumps({str(k): v for k, v in STATUS_MESSAGES.items()}),
        "vnlkit.columns": json.dumps(_column_meanings(m, spec.quantity)),
    }
    meta["vnlkit.quantity"] = spec.quantity
    if spec.quantity == "displacement":
        meta["vnlkit.displacement_range_m"] = json.dumps([spec.low, spec.high])
        k = m.tendon_stiffnesses
        meta["vnlkit.tendon_stiffnesses_N_per_m"] = json.dumps(None if k is None else k.tolist())
        T0 = m.tendon_pretensions
        meta["vnlkit.tendon_pretensions_N"] = json.dumps(None if T0 is None else T0.tolist())
    if complete:
        meta["vnlkit.complete"] = "true"
    return meta


def _with_meta(table, meta: dict):
    return table.replace_schema_metadata({**(table.schema.metadata or {}), **{k.encode(): v.encode()
                                                                            for k, v in meta.items()}})


def _write_part(manipulator, spec, index, directory, meta=None):
    """Worker task: compute chunk ``index`` and write it (atomically) as one partition file.

    Returns (path, rows, bad rows).
    """
    import pyarrow.parquet as pq

    table = chunk_table(manipulator, spec, index)
    if meta:
        table = _with_meta(table, meta)
    path = Path(directory) / _part_name(spec, index)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    valid = table.column("valid").to_numpy(zero_copy_only=False)
    return str(path), table.num_rows, int((~valid).sum())


def _done_chunks(spec: SweepSpec, stage: Path) -> dict[int, tuple[int, int]]:
    """Completed chunks in a staging directory: {index: (rows, bad rows)}; broken ones are deleted."""
    import pyarrow.parquet as pq

    done = {}
    for p in stage.iterdir():
        mt = _PART.match(p.name)
        if not mt:
            continue
        i = int(mt.group(1))
        try:
            ok = p.name == _part_name(spec, i) and i < spec.n_chunks and pq.read_metadata(p).num_rows == _chunk_rows(spec, i)
            valid = pq.read_table(p, columns=["valid"]).column("valid").to_numpy(zero_copy_only=False) if ok else None
        except Exception:  # unreadable: computed again
            ok = False
        if ok:
            done[i] = (len(valid), int((~valid).sum()))
        else:
            p.unlink()
    return done


@contextlib.contextmanager
def _locked(stage: Path):
    """An exclusive lock on a staging directory (released when the process ends, even by a kill)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    fd = os.open(stage / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise FileExistsError(f"{stage}: another sweep is writing it right now") from None
        yield
    finally:
        os.close(fd)


def _read_state(stage: Path) -> dict:
    try:
        state = json.loads((stage / STATE_FILE).read_text())
        if not isinstance(state, dict) or "params" not in state:
            raise ValueError
    except (OSError, ValueError):
        raise FileExistsError(f"{stage}: exists and is not an interrupted vnlkit sweep; move it "
                              f"away") from None
    return state


def _check_replaceable(out: Path) -> None:
    """A directory is replaced only if it is a vnlkit dataset (nothing but its parts and metadata)."""
    if not out.is_dir():
        return
    for p in out.iterdir():
        if not (p.is_file() and (_PART.match(p.name) or p.name in (COMMON_METADATA, STATE_FILE, LOCK_FILE)
                                 or p.name.startswith(".part-"))):
            raise FileExistsError(f"{out}: not a vnlkit dataset directory (it holds {p.name!r}); "
                                  f"refusing to replace it")


def _first_difference(a: dict, b: dict) -> str:
    for k in a:
        if a.get(k) != b.get(k):
            return "the manipulator" if k == "manipulator_toml" else f"{k} ({b.get(k)!r} then, {a.get(k)!r} now)"
    return ""


def sweep(manipulator, spec: SweepSpec, output, *, dask_address: str | None = None, workers: int | None = None,
          progress: bool = True, overwrite: bool = False, resume: bool = False, command: str | None = None) -> dict:
    """Solve every row of ``spec`` and write a Parquet file (or, on Dask, a partitioned dataset).

    Chunks are written, each atomically, to a staging directory
    ``OUTPUT.partial/`` next to ``output``; only when every chunk is there is
    the dataset put in place (one rename): locally the chunks become the row
    groups of one file ``output`` (memory stays at one chunk); with
    ``dask_address`` (an existing scheduler) or ``workers`` (a local cluster of
    that many single-threaded worker processes) each chunk is a task and the
    directory of ``part-NNNNN.parquet`` files becomes ``output/``.  A killed or
    failed sweep leaves the earlier ``output`` untouched and keeps its
    completed chunks for ``resume``.

    Parameters
    ----------
    overwrite : bool
        Replace an existing ``output`` (only once the new dataset is complete).
        Without it (or ``resume``) an existing ``output`` is an error.
    resume : bool
        Continue an interrupted sweep from its completed chunks (it must have the
        same manipulator, rows, range, chunk and seed); the result is the same,
        bit for bit, as an uninterrupted run.  With nothing to resume it runs
        from the start; a complete ``output`` with the same parameters is left
        as it is.
    command : str, optional
        Recorded in the metadata (the CLI passes its command line).

    Returns
    -------
    dict
        ``rows``, ``invalid_rows``, ``chunks``, ``resumed_chunks``, ``path`` and ``files``.

    Raises
    ------
    FileExistsError
        ``output`` (or an interrupted sweep of it) exists and neither flag says what to do.
    FileNotFoundError
        ``output``'s parent directory does not exist.
    """
    m = load(manipulator)
    if overwrite and resume:
        raise ValueError("give overwrite or resume, not both")
    if spec.quantity == "displacement":  # every tendon's stiffness, before anything is written
        from ._actuation import _elastic

        _elastic(m)
    out = check_parent(output)
    if out.name in ("", ".", ".."):
        raise ValueError(f"{output}: give the dataset a name (a file, or a directory of its own)")
    stage = out.with_name(out.name + STAGE_SUFFIX)
    params = _params(m, spec)
    distributed = dask_address is not None or workers is not None
    if (stage.exists() or stage.is_symlink()) and not (overwrite or resume):
        raise FileExistsError(f"{stage}: an interrupted sweep of {out}: --resume continues it, --overwrite starts "
                              f"again")
    if out.exists() or out.is_symlink():
        if resume and not stage.exists():
            try:
                meta = read_sweep(out).metadata
            except (ValueError, OSError):
                meta = {}
            if meta.get("complete") and _params(m, spec) == _params_of_meta(meta, spec):
                import pyarrow.parquet as pq

                valid = pq.read_table(out, columns=["valid"]).column("valid").to_numpy(zero_copy_only=False)
                return {"rows": len(valid), "invalid_rows": int((~valid).sum()), "chunks": spec.n_chunks,
                        "resumed_chunks": spec.n_chunks, "path": str(out), "files": [str(out)],
                        "already_complete": True}
            raise FileExistsError(f"{out}: exists and is not an interrupted sweep with these "
                                  f"parameters (nothing to resume); --overwrite replaces it")
        if not (overwrite or resume):
            raise FileExistsError(f"{out}: exists: --overwrite replaces it (once the new dataset is "
                                  f"complete), --resume continues an interrupted sweep")
        _check_replaceable(out)
    with contextlib.ExitStack() as locks:  # held while this process writes the staging directory
        state = None
        if stage.exists() or stage.is_symlink():
            locks.enter_context(_locked(stage))
            state = _read_state(stage)
            if resume:
                diff = _first_difference(params, state["params"])
                if diff:
                    raise ValueError(f"{stage}: the interrupted sweep differs in {diff}; --overwrite starts again")
            else:  # overwrite
                shutil.rmtree(stage)
                state = None
        if state is None:
            state = {"params": params, "command": command or "vnlkit.sweep() (Python API)",
                     "overwrite": bool(overwrite)}
            stage.mkdir()
            try:
                locks.enter_context(_locked(stage))
                with atomic_path(stage / STATE_FILE) as tmp:
                    tmp.write_text(json.dumps(state, indent=1))
            except BaseException as e:
                shutil.rmtree(stage, ignore_errors=True)
                if isinstance(e, OSError):
                    raise _failed(out, e, out.exists(), "dataset is") from e
                raise
        meta = sweep_metadata(m, spec, state["command"])
        try:
            done = _done_chunks(spec, stage)
            resumed = len(done)
            todo = [i for i in range(spec.n_chunks) if i not in done]
            if not distributed:
                bar = _progress(spec.n_chunks, progress, initial=len(done))
                try:
                    for i in todo:
                        _, n, b = _write_part(m, spec, i, stage, meta)
                        done[i] = (n, b)
                        bar.update(1)
                finally:
                    bar.close()
            else:
                _run_on_dask(m, spec, stage, meta, todo, done, dask_address, workers, progress)
            if out.exists() and not state.get("overwrite") and not overwrite:
                raise FileExistsError(f"{out}: appeared while sweeping; --overwrite replaces it")
            _check_replaceable(out)
            complete = sweep_metadata(m, spec, state["command"], complete=True)
            if distributed:
                import pyarrow.parquet as pq

                schema = pq.read_schema(stage / _part_name(spec, 0))
                with atomic_path(stage / COMMON_METADATA) as tmp:
                    pq.write_metadata(_with_meta(schema.empty_table(), complete).schema, tmp)
                replace_path(stage, out)
                for name in (STATE_FILE, LOCK_FILE):
                    (out / name).unlink(missing_ok=True)
                files = [str(out / _part_name(spec, i)) for i in range(spec.n_chunks)]
            else:
                final = stage / ("_final" + out.suffix)
                _assemble(spec, stage, final, complete)
                replace_path(final, out)
                shutil.rmtree(stage)
                files = [str(out)]
        except BaseException as e:
            kept = sum(1 for p in stage.iterdir() if _PART.match(p.name)) if stage.is_dir() else 0
            if stage.is_dir() and not kept:
                shutil.rmtree(stage, ignore_errors=True)  # nothing worth resuming: no empty directory behind
            if isinstance(e, OSError) and not isinstance(e, (FileExistsError, FileNotFoundError)):
                first = _failed(out, e, out.exists(), "dataset is")
                more = f"; {kept} of {spec.n_chunks} chunks are kept in {stage} for --resume" if kept else ""
                raise WriteError(e.errno, f"{first}{more}") from e
            raise
    rows = sum(n for n, _ in done.values())
    bad = sum(b for _, b in done.values())
    return {"rows": rows, "invalid_rows": bad, "chunks": spec.n_chunks, "resumed_chunks": resumed, "path": str(out),
            "files": files}


def _params_of_meta(meta: dict, spec: SweepSpec) -> dict:
    if meta.get("quantity") == "displacement":
        lo, hi = meta["displacement_range_m"]
        return {"manipulator_toml": meta["manipulator_toml"], "quantity": "displacement", "mode": meta["mode"],
                "rows": meta["rows"], "low_m": lo, "high_m": hi, "grid": meta["grid_points"] or 0,
                "chunk": meta["chunk_rows"], "seed": meta["seed"] if meta["seed"] is not None else 0}
    if meta.get("tension_range_N") is None:
        return {}
    lo, hi = meta["tension_range_N"]
    return {"manipulator_toml": meta["manipulator_toml"], "mode": meta["mode"], "rows": meta["rows"], "low_N": lo,
            "high_N": hi, "grid": meta["grid_points"] or 0, "chunk": meta["chunk_rows"],
            "seed": meta["seed"] if meta["seed"] is not None else 0}


def _assemble(spec: SweepSpec, stage: Path, final: Path, meta: dict) -> None:
    """The chunk files, in order, as the row groups of one file (one chunk in memory at a time)."""
    import pyarrow.parquet as pq

    writer = None
    try:
        for i in range(spec.n_chunks):
            table = pq.read_table(stage / _part_name(spec, i))
            table = table.replace_schema_metadata(None)
            table = _with_meta(table, meta)
            if writer is None:
                writer = pq.ParquetWriter(final, table.schema)
            writer.write_table(table)
        writer.close()
        writer = None
        _fsync(final)
    except BaseException:
        if writer is not None:
            with contextlib.suppress(Exception):
                writer.close()
        with contextlib.suppress(OSError):
            final.unlink()
        raise


def _run_on_dask(m, spec, stage, meta, todo, done, dask_address, workers, progress):
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if dask_address is not None:
        client = Client(dask_address)
    else:
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = {client.submit(_write_part, m, spec, i, str(stage.resolve()), meta, pure=False): i for i in todo}
        bar = _progress(spec.n_chunks, progress, initial=len(done))
        try:
            for fut in as_completed(futures):
                _, n, b = fut.result()
                done[futures[fut]] = (n, b)
                bar.update(1)
        finally:
            bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


class SweepData(NamedTuple):
    """What :func:`read_sweep` returns: unpacks as ``table, manipulator``."""

    table: "pyarrow.Table"  # noqa: F821
    manipulator: object

    @property
    def metadata(self) -> dict:
        """The ``vnlkit.*`` metadata, decoded (JSON values parsed, ``complete`` a bool)."""
        return decode_metadata(self.table.schema.metadata)


_TEXT_KEYS = ("version", "manipulator", "manipulator_toml", "mode", "command", "quantity")


def decode_metadata(raw) -> dict:
    """``vnlkit.*`` Parquet key-value metadata as a dict without the prefix (JSON values parsed)."""
    out = {}
    for k, v in (raw or {}).items():
        k, v = k.decode(), v.decode()
        if not k.startswith("vnlkit."):
            continue
        k = k[len("vnlkit."):]
        out[k] = v if k in _TEXT_KEYS else (v == "true" if k == "complete" else json.loads(v))
    out.setdefault("complete", False)
    return out


def read_sweep(path) -> SweepData:
    """Read a dataset written by :func:`sweep` (a file, or a directory of parts).

    Returns
    -------
    SweepData
        ``(table, manipulator)``: the pyarrow Table (its schema carries the
        metadata; ``.metadata`` decodes it) and the :class:`vnlkit.Manipulator`
        the sweep was made with, from the explicit TOML in the metadata.

    Raises
    ------
    FileFormatError
        Not a vnlkit sweep, or one that is not complete.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ._io import loads_toml

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or directory")
    try:
        if p.is_dir():
            if not (p / COMMON_METADATA).is_file():
                raise FileFormatError(f"{p}: not a complete vnlkit sweep (no {COMMON_METADATA})")
            raw = pq.read_schema(p / COMMON_METADATA).metadata
            parts = sorted((int(mt.group(1)), q) for q in p.iterdir() if (mt := _PART.match(q.name)))
            meta = decode_metadata(raw)
            if "chunks" in meta and [i for i, _ in parts] != list(range(meta["chunks"])):
                raise FileFormatError(f"{p}: expected {meta['chunks']} part files, found {len(parts)}")
            tables = [pq.read_table(q).replace_schema_metadata(None) for _, q in parts]
            table = pa.concat_tables(tables).replace_schema_metadata(raw)
        else:
            table = pq.read_table(p)
            raw = table.schema.metadata
    except pa.ArrowInvalid as e:
        raise FileFormatError(f"{p}: not a Parquet dataset ({str(e).splitlines()[0]})") from None
    meta = decode_metadata(raw)
    if "manipulator_toml" not in meta:
        raise FileFormatError(f"{p}: not a vnlkit sweep (no vnlkit.* metadata)")
    if not meta["complete"]:
        raise FileFormatError(f"{p}: an incomplete vnlkit sweep (no vnlkit.complete in its metadata)")
    return SweepData(table, loads_toml(meta["manipulator_toml"], source=f"{p}: vnlkit.manipulator_toml"))


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress(total, enabled, initial=0):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="chunk", desc="sweep")
