"""Per-stream time facts: rate, gaps, duplicate stamps and times going backwards."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Gap:
    """An interval with no sample, longer than ``gap_factor`` nominal periods.

    Attributes:
        start_ns: Time of the last sample before the gap, integer ns.
        stop_ns: Time of the first sample after it, integer ns.
    """

    start_ns: int
    stop_ns: int

    @property
    def duration_s(self) -> float:
        """Length of the gap in seconds."""
        return (self.stop_ns - self.start_ns) * 1e-9


@dataclass(frozen=True)
class StreamQuality:
    """Time facts of one stream, in row order.

    Attributes:
        count: Number of samples.
        first_ns: Earliest time, integer ns (0 when empty).
        last_ns: Latest time, integer ns (0 when empty).
        rate_hz: Nominal rate: 1 / median positive interval (0 when undefined).
        gaps: Intervals longer than ``gap_factor`` nominal periods.
        duplicate_stamps: Number of samples with the same time as the previous one.
        backwards: Number of samples earlier than the previous one.
        first_backwards_ns: Time of the first backwards sample (``None`` when there is none).
        gap_factor: The factor the gaps were found with.
    """

    count: int
    first_ns: int
    last_ns: int
    rate_hz: float
    gaps: tuple[Gap, ...]
    duplicate_stamps: int
    backwards: int
    first_backwards_ns: int | None
    gap_factor: float

    @property
    def anomalies(self) -> list[str]:
        """The facts worth a warning, in words."""
        out = []
        if self.gaps:
            longest = max(g.duration_s for g in self.gaps)
            out.append(f'{len(self.gaps)} gaps (longest {longest:.3f} s)')
        if self.duplicate_stamps:
            out.append(f'{self.duplicate_stamps} duplicate stamps')
        if self.backwards:
            out.append(
                f'{self.backwards} times going backwards (first at {self.first_backwards_ns} ns)'
            )
        return out


def assess(t_ns: NDArray[np.int64], gap_factor: float = 5.0) -> StreamQuality:
    """Compute the time facts of a series of integer-nanosecond times in row order.

    Args:
        t_ns: Times, int64 ns, shape (N,).
        gap_factor: An interval longer than this many nominal periods is a gap.

    Returns:
        The facts.
    """
    t = np.asarray(t_ns, dtype=np.int64)
    n = int(t.shape[0])
    if n == 0:
        return StreamQuality(0, 0, 0, 0.0, (), 0, 0, None, gap_factor)
    dt = np.diff(t)
    positive = dt[dt > 0]
    median = float(np.median(positive)) if positive.size else 0.0
    rate = 1e9 / median if median > 0 else 0.0
    gaps: tuple[Gap, ...] = ()
    if median > 0:
        idx = np.flatnonzero(dt > gap_factor * median)
        gaps = tuple(Gap(int(t[i]), int(t[i + 1])) for i in idx)
    back = np.flatnonzero(dt < 0)
    return StreamQuality(
        count=n,
        first_ns=int(t.min()),
        last_ns=int(t.max()),
        rate_hz=rate,
        gaps=gaps,
        duplicate_stamps=int(np.count_nonzero(dt == 0)),
        backwards=int(back.size),
        first_backwards_ns=int(t[back[0] + 1]) if back.size else None,
        gap_factor=gap_factor,
    )
