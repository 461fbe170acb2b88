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
