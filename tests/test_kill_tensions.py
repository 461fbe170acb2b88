"""Mutation survivors of ``vnlkit._tensions`` (scripts/mutation), each killed by a small check.

Expected values: the accepted range is docs/conventions.md's "0 or 1e-12 .. 1e12 N" (both ends
included: ``TENSION_MIN`` and ``TENSION_MAX`` are accepted values); messages are the module's own wording.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import Status
from vnlkit._tensions import TENSION_MAX, TENSION_MIN, check_tensions, describe_row


@pytest.fixture
def p6():
    return vnlkit.load("paper-6")  # tendons 0, 2, 4, 6 cross every joint; 1, 3, 5, 7 joints 1-6


def test_both_ends_of_the_range_are_accepted(p6):
    T = np.ones((3, 8))
    T[0, :3] = [0.0, TENSION_MIN, TENSION_MAX]  # 0, 1e-12 and 1e12 N: all valid
    T[1, 2] = 1.0000001 * TENSION_MAX  # just above: out of range
    T[2, 2] = 0.9999999 * TENSION_MIN  # just below: out of range
    _, status = check_tensions(p6, T)
    assert status.tolist() == [Status.OK, Status.TENSION_OUT_OF_RANGE, Status.TENSION_OUT_OF_RANGE]


def test_describe_row_names_the_first_tension_out_of_range(p6):
    # tensions 0, 1e-12 and 1e12 N are valid (0 slack, the two ends of the range): the offender is [4]
    row = [0.0, TENSION_MIN, TENSION_MAX, 1.0, 2e13, 1.0, 1.0, 1.0]
    assert describe_row(p6, row, Status.TENSION_OUT_OF_RANGE) == (
        "tensions[4] is 2e+13 N; a tension must be 0 (slack) or between 1e-12 and 1e+12 N")


def test_a_non_number_is_named_as_the_caller_calls_it(p6):
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be real numbers, got str 'abc'$"):
        check_tensions(p6, "abc")
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `pull` to be real numbers, got booleans$"):
        check_tensions(p6, [True] * 8, name="pull")


def test_describe_row_underflow_message(p6):
    """The guard for a row flagged slack although no joint sum is exactly 0 (the sums underflowed):
    reached by direct call (check_tensions flags subnormal tensions as out of range first)."""
    row = np.full(8, 5e-324)
    assert describe_row(p6, row, Status.SLACK_JOINT) == (
        "the tensions (" + ", ".join(["4.94066e-324"] * 8) + " N) are so small that the joint sums underflow "
        "to 0, so the joint angles are undefined")
