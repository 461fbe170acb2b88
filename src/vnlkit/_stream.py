"""Batches larger than memory: :func:`solve_chunks` solves a long batch a chunk of rows at a time.

A 10^7-row batch of paper-6 holds 2.5 GB of inputs and outputs (tensions 0.6 GB, angles 0.7 GB, tip poses
1.3 GB) however it is computed; streamed, only one chunk's are alive at a time.  Rows are independent, so
the chunks' results are the whole batch's (bit for bit on the compiled kernel).
"""

from __future__ import annotations

import numpy as np

from ._errors import ShapeError

__all__ = ["solve_chunks"]


def solve_chunks(manipulator, tensions, *, chunk_rows: int = 1_000_000, **options):
    """Solve a long batch in chunks of rows; yields ``(start, Equilibrium)`` per chunk.

    Parameters
    ----------
    manipulator : Manipulator or str
    tensions : array_like, shape (B, n_tendons), or an iterable of such arrays
        N.  An array (a ``numpy.memmap`` for data on disk) is cut into chunks of
        ``chunk_rows`` rows; an iterable (a generator making the rows) is solved
        one array at a time, each cut the same way.
    chunk_rows : int
        Rows solved at once.
    **options
        As :func:`vnlkit.solve` (``loads``, ``kernel``, ...).

    Yields
    ------
    start : int
        Index of the chunk's first row in the whole stream.
    result : Equilibrium
        :func:`vnlkit.solve` of the chunk's rows.

    Examples
    --------
    >>> import vnlkit
    >>> T = np.random.default_rng(0).uniform(0.2, 3.0, (2500, 8))
    >>> worst = max(np.abs(r.tip_pose[:, :3, 3]).max() for _, r in vnlkit.solve_chunks("paper-6", T, chunk_rows=1000))
    >>> bool(worst == np.abs(vnlkit.solve("paper-6", T).tip_pose[:, :3, 3]).max())
    True
    """
    from ._io import load
    from ._solve import solve

    if isinstance(chunk_rows, bool) or not isinstance(chunk_rows, (int, np.integer)) or chunk_rows < 1:
        raise ValueError(f"Expected `chunk_rows` to be a whole number >= 1, got {chunk_rows!r}")
    m = load(manipulator)
    arrays = [tensions] if hasattr(tensions, "shape") or _is_nested_rows(tensions) else tensions
    start = 0
    for block in arrays:
        block = block if hasattr(block, "shape") else np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape[1] != m.n_tendons:
            raise ShapeError(f"Expected chunks of tensions with shape (rows, {m.n_tendons}), got {block.shape}")
        for a in range(0, block.shape[0], chunk_rows):
            rows = np.asarray(block[a:a + chunk_rows], dtype=float)  # (reads a memmap's rows from disk)
            yield start, solve(m, rows, **options)
            start += rows.shape[0]


def _is_nested_rows(x) -> bool:
    """A list of rows (numbers), not a list of arrays."""
    return isinstance(x, (list, tuple)) and len(x) > 0 and np.ndim(x[0]) == 1 and np.isscalar(x[0][0])
