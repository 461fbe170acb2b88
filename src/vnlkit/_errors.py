"""Exception types raised by vnlkit.

Every error is a :class:`ValueError` subclass, so ``except ValueError`` catches
them all; the subclasses tell apart what went wrong.
"""

from __future__ import annotations

__all__ = [
    "VnlkitError",
    "GeometryError",
    "FileFormatError",
    "TensionError",
    "ShapeError",
    "SolveError",
]


class VnlkitError(ValueError):
    """Base class of every error vnlkit raises on bad input or failed solves."""


class GeometryError(VnlkitError):
    """A manipulator's geometry is inconsistent (names the disk, joint or tendon)."""


class FileFormatError(VnlkitError):
    """A manipulator file is missing, unreadable or malformed (names file, field, index)."""


class TensionError(VnlkitError):
    """Tensions that are negative, non-finite, of the wrong count, or leave a joint slack."""


class ShapeError(VnlkitError):
    """An array argument has the wrong shape, e.g. "Expected `tensions` to have shape (..., 4), got (3,)"."""


class SolveError(VnlkitError):
    """A solve that cannot give a trustworthy answer (no convergence, no solution)."""


def as_real_array(value, name: str):
    """``value`` as a float ndarray, or a :class:`ShapeError` naming ``name`` (never numpy's own error).

    Rejects what numpy would coerce silently or with its own message: strings, ``None``, ragged or
    object sequences, booleans, and complex numbers (whose imaginary part numpy drops with a warning).
    """
    import numpy as np

    if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
        return value.astype(float, copy=False)
    if isinstance(value, (float, int)) and not isinstance(value, bool):
        return np.asarray(value, dtype=float)
    arr = None
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        pass
    if arr is None or arr.dtype.kind not in "fiu":
        what = "complex numbers" if arr is not None and arr.dtype.kind == "c" else (
            "booleans" if arr is not None and arr.dtype.kind == "b" else f"{type(value).__name__} {_short(value)}")
        raise ShapeError(f"Expected `{name}` to be real numbers, got {what}")
    return arr.astype(float, copy=False)


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
