"""Time series made ready to plot: gaps kept as breaks, thinned only as far as a screen needs.

A plotting library joins consecutive points with a line; across an eclipse or an exclusion
cone that line would invent data. :func:`with_breaks` puts a NaN (a break in plotly's lines)
wherever consecutive samples lie more than ``GAP_FACTOR`` nominal periods apart. A 90-minute
pass at 10 Hz has 54,000 samples per series where a plot is at most 1,500 pixels wide:
:func:`thin` keeps, in each pixel column, the minimum and the maximum sample (in time order),
so a one-sample spike stays visible while the series shrinks to what can be drawn.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: A gap longer than this many nominal periods (the median step) is drawn as a break.
GAP_FACTOR = 5.0
#: Time buckets the thinning keeps a minimum and a maximum for: each at most 1.5 px wide on
#: the widest plot (about 1,500 px on the report's 1,600-px page), finer than a line shows.
COLUMNS = 1000


def with_breaks(
    t: NDArray[np.float64], y: NDArray[np.float64], gap_factor: float = GAP_FACTOR
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The finite samples of ``y(t)``, with a NaN sample inside every gap (see the module).

    Args:
        t: Sample times, increasing (any unit).
        y: Values, NaN where there is no sample.
        gap_factor: A gap is longer than this many median steps.

    Returns:
        Times and values; each break is a NaN value at the gap's middle.
    """
    t = np.asarray(t, np.float64)
    y = np.asarray(y, np.float64)
    keep = np.isfinite(y) & np.isfinite(t)
    t, y = t[keep], y[keep]
    if t.size < 3:
        return t, y
    dt = np.diff(t)
    gaps = np.flatnonzero(dt > gap_factor * np.median(dt))
    if gaps.size == 0:
        return t, y
    mid = t[gaps] + 0.5 * dt[gaps]
    return np.insert(t, gaps + 1, mid), np.insert(y, gaps + 1, np.nan)


def thin(
    t: NDArray[np.float64], y: NDArray[np.float64], columns: int = COLUMNS
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The minimum and maximum of each of ``columns`` equal time buckets, breaks kept.

    Args:
        t: Times, increasing, as :func:`with_breaks` returns them.
        y: Values, NaN at the breaks.
        columns: Buckets across the span.

    Returns:
        At most two samples per bucket and run between breaks, in time order, and the breaks.
    """
    t = np.asarray(t, np.float64)
    y = np.asarray(y, np.float64)
    if t.size <= 2 * columns:
        return t, y
    brk = ~np.isfinite(y)
    run = np.cumsum(brk)  # samples between two breaks share a run number
    span = max(float(t[-1] - t[0]), 1e-300)
    col = np.minimum(((t - t[0]) / span * columns).astype(np.int64), columns - 1)
    key = run * columns + col
    ok = np.flatnonzero(~brk)
    # t increases, so each (run, column) bucket is a contiguous stretch of ``ok``: per stretch,
    # the first sample at its minimum and the last at its maximum (no sort needed)
    k, v = key[ok], y[ok]
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    seg = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, v.size]))
    at_min = np.flatnonzero(v == np.minimum.reduceat(v, starts)[seg])
    at_max = np.flatnonzero(v == np.maximum.reduceat(v, starts)[seg])
    firsts = at_min[np.r_[True, seg[at_min][1:] != seg[at_min][:-1]]]
    lasts = at_max[np.r_[seg[at_max][1:] != seg[at_max][:-1], True]]
    picked = brk.copy()  # the breaks, the extremes, in time order
    picked[ok[firsts]] = True
    picked[ok[lasts]] = True
    return t[picked], y[picked]


def plot_ready(
    t: NDArray[np.float64],
    y: NDArray[np.float64],
    columns: int = COLUMNS,
    gap_factor: float = GAP_FACTOR,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`with_breaks` then :func:`thin`."""
    return thin(*with_breaks(t, y, gap_factor), columns)


__all__ = ['COLUMNS', 'GAP_FACTOR', 'plot_ready', 'thin', 'with_breaks']
