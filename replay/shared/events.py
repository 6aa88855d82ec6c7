"""Events: intervals of a pass where something departs from what was expected.

An event has a start and an end (UTC int64 ns), a kind, a severity, the channels involved and a
human-readable message with the numbers behind it. Detectors across the replay (plan deviation,
sensor dropouts, residual bursts, time anomalies) emit them; the report, the console and
``summary.json`` read them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray


class Severity(IntEnum):
    """How much an operator should care."""

    INFO = 0
    WARNING = 1
    ALARM = 2


@dataclass(frozen=True)
class Event:
    """One event.

    Attributes:
        kind: What happened (``plan_deviation``, ``impulse_misexecuted`` …).
        start_ns: First epoch, UTC int64 ns.
        end_ns: Last epoch, UTC int64 ns.
        severity: ``Severity``.
        channels: The streams involved.
        message: What happened, with the numbers.
        values: Machine-readable figures behind the message.
    """

    kind: str
    start_ns: int
    end_ns: int
    severity: Severity
    channels: tuple[str, ...]
    message: str
    values: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (severity by name)."""
        out = asdict(self)
        out['severity'] = self.severity.name.lower()
        out['channels'] = list(self.channels)
        return out


def intervals(flag: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """(first, last) index of each run of True in ``flag``."""
    f = np.asarray(flag, dtype=bool)
    if not f.any():
        return []
    edges = np.diff(np.concatenate([[0], f.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


__all__ = ['Event', 'Severity', 'intervals']
