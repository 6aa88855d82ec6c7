"""Solution statuses of the three-setpoint resolution."""

from __future__ import annotations

from enum import IntEnum


class SolutionStatus(IntEnum):
    """What the resolution found at one epoch."""

    SOLVED = 0  # exactly one accepted solution (or the extrapolated attitude)
    AMBIGUOUS = 1  # several accepted solutions; the one closest to the extrapolation is given
    NO_SOLUTION = 2  # no attitude meets the three setpoints
    ILL_POSED = 3  # the setpoints leave more than one degree of freedom (equal cones, …)
    NOT_CONTROLLABLE = 4  # solutions exist but every one is outside a field of view or half-plane


__all__ = ['SolutionStatus']
