"""Checking tensions at the boundary: shape, finiteness, sign, and slack joints.

A batch of tensions is ``(..., n_tendons)``.  A bad row never stops the batch:
it gets a non-zero status code, its outputs are NaN, and the other rows are
computed.  A single row (1-D input) that is bad raises :class:`TensionError`.
"""

from __future__ import annotations

import numpy as np

from ._errors import ShapeError, TensionError, as_real_array

__all__ = ["Status", "STATUS_MESSAGES", "TENSION_MIN", "TENSION_MAX", "check_tensions", "raise_for_single"]


class Status:
    """Per-row status codes carried by every result (``result.status``)."""

    OK = 0
    NONFINITE_TENSION = 1
    NEGATIVE_TENSION = 2
    SLACK_JOINT = 3
    OUT_OF_CONTACT_RANGE = 4
    NOT_SOLVABLE = 5
    NOT_CONVERGED = 6
    TENSION_OUT_OF_RANGE = 7
    NONFINITE_DISPLACEMENT = 8


#: Tensions vnlkit accepts, N: 0 (a slack tendon) or between these.  Outside, the numbers mean nothing
#: physically and double precision starts to fail (a subnormal tension underflows the joint sums to 0, a
#: tension near 1e308 N overflows them): such rows are flagged rather than computed.
TENSION_MIN = 1e-12
TENSION_MAX = 1e12


STATUS_MESSAGES = {
    Status.OK: "ok",
    Status.NONFINITE_TENSION: "a tension is not finite",
    Status.NEGATIVE_TENSION: "a tension is negative",
    Status.SLACK_JOINT: "a joint is crossed by no tendon under tension",
    Status.OUT_OF_CONTACT_RANGE: "a joint angle is beyond its contact-range bound",
    Status.NOT_SOLVABLE: "the paper's solvability condition |delta| <= sqrt(alpha^2 + beta^2) fails",
    Status.NOT_CONVERGED: "the coupled solver did not converge",
    Status.TENSION_OUT_OF_RANGE: "a tension is outside 0 or 1e-12 .. 1e12 N",
    Status.NONFINITE_DISPLACEMENT: "a displacement is not finite",
}


def check_tensions(manipulator, tensions, name: str = "tensions"):
    """Return ``(T, status)``: tensions as float ``(..., m)`` and an int8 status ``(...)``.

    Raises :class:`ShapeError` when the last axis is not ``n_tendons`` long.
    Rows with a bad tension get a status code; their tensions are replaced by
    NaN so nothing downstream mistakes them for numbers.
    """
    T = as_real_array(tensions, name)
    m = manipulator.n_tendons
    if T.ndim == 0 or T.shape[-1] != m:
        raise ShapeError(
            f"Expected `{name}` to have shape (..., {m}) (one per tendon of {manipulator.name or 'the manipulator'}), "
            f"got {T.shape}")
    status = np.zeros(T.shape[:-1], dtype=np.int8)
    finite = np.isfinite(T)
    bad_finite = ~finite.all(axis=-1)
    with np.errstate(invalid="ignore"):
        bad_sign = (T < 0).any(axis=-1) & ~bad_finite
        bad_range = (((T > 0) & (T < TENSION_MIN)) | (T > TENSION_MAX)).any(axis=-1) & ~bad_finite & ~bad_sign
    # a joint is slack when every tendon crossing it carries zero tension
    # (clipped: a row out of range is flagged anyway, and its sum must not overflow)
    load_at_joint = np.where(finite, np.minimum(np.abs(T), 2 * TENSION_MAX), 0.0) @ manipulator.crossing.astype(float)
    slack = (load_at_joint <= 0).any(axis=-1) & ~bad_finite & ~bad_sign & ~bad_range
    status[slack] = Status.SLACK_JOINT
    status[bad_range] = Status.TENSION_OUT_OF_RANGE
    status[bad_sign] = Status.NEGATIVE_TENSION
    status[bad_finite] = Status.NONFINITE_TENSION
    if status.any():
        T = T.copy()
        T[status != 0] = np.nan
    return T, status


def describe_row(manipulator, tensions_row, code: int) -> str:
    """A one-line explanation of why one row of tensions was rejected."""
    T = np.asarray(tensions_row, dtype=float)
    if code == Status.NONFINITE_TENSION:
        j = int(np.flatnonzero(~np.isfinite(T))[0])
        return f"tensions[{j}] is {T[j]}; tensions must be finite"
    if code == Status.NEGATIVE_TENSION:
        j = int(np.flatnonzero(T < 0)[0])
        return f"tensions[{j}] is {T[j]:g} N; tensions must be >= 0"
    if code == Status.TENSION_OUT_OF_RANGE:
        j = int(np.flatnonzero(((T > 0) & (T < TENSION_MIN)) | (T > TENSION_MAX))[0])
        return (f"tensions[{j}] is {T[j]:g} N; a tension must be 0 (slack) or between {TENSION_MIN:g} and "
                f"{TENSION_MAX:g} N")
    if code == Status.SLACK_JOINT:
        load = np.abs(T) @ manipulator.crossing.astype(float)
        if not (load <= 0).any():  # subnormal tensions: the closed form's sums underflow to 0
            return (f"the tensions ({', '.join(f'{t:g}' for t in T)} N) are so small that the joint sums underflow "
                    f"to 0, so the joint angles are undefined")
        k = int(np.flatnonzero(load <= 0)[0]) + 1
        crossing = np.flatnonzero(manipulator.crossing[:, k - 1]).tolist()
        return (f"joint {k} is left with no tension: every tendon crossing it ({crossing}) has zero tension, "
                f"so its angle is undefined")
    return STATUS_MESSAGES.get(int(code), f"status {code}")


def raise_for_single(manipulator, tensions_raw, T, status) -> None:
    """For 1-D input, turn a bad row into a :class:`TensionError`."""
    if np.ndim(status) == 0 and int(status) in (Status.NONFINITE_TENSION, Status.NEGATIVE_TENSION,
                                                 Status.SLACK_JOINT, Status.TENSION_OUT_OF_RANGE):
        raise TensionError(describe_row(manipulator, tensions_raw, int(status)))
