"""Sun and Moon positions relative to the Earth's centre, in GCRF, metres (through pyerfa).

The Sun comes from ``erfa.epv00`` (the Earth's heliocentric position, accurate to a few km);
the Moon from ``erfa.moon98`` (Meeus's simplified ELP 2000-82B, about 10" in longitude).
Both are geometric positions: no light time, no aberration (the apparent Sun differs by about
20", the annual aberration). TDB is taken equal to TT (they differ by < 2 ms).

The series cost about 35 µs an epoch, so for many epochs they are evaluated on a grid (the Sun
every hour, the Moon every ten minutes, in TT) and interpolated by cubic splines; the
interpolation error is about 1e-13 (Sun) and 1e-12 (Moon) of the distance.
"""

from __future__ import annotations

from collections.abc import Callable

import erfa
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from sensors.timescales import NS_PER_DAY, UNIX_EPOCH_JD, tt_ns_from_utc_ns

AU_M = 149_597_870_700.0
SUN_RADIUS_M = 695_700_000.0  # IAU 2015 nominal solar radius
MOON_RADIUS_M = 1_737_400.0


def _sun_at_tt(tt1: NDArray[np.float64], tt2: NDArray[np.float64]) -> NDArray[np.float64]:
    pvh, _ = erfa.epv00(tt1, tt2)
    return -np.asarray(pvh['p'], dtype=np.float64).reshape(-1, 3) * AU_M


def _moon_at_tt(tt1: NDArray[np.float64], tt2: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(erfa.moon98(tt1, tt2)['p'], dtype=np.float64).reshape(-1, 3) * AU_M


def _evaluate(
    series: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]],
    t_ns: ArrayLike,
    grid_s: float,
) -> NDArray[np.float64]:
    tt_ns = tt_ns_from_utc_ns(np.atleast_1d(np.asarray(t_ns, dtype=np.int64)))
    step = int(grid_s * 1e9)
    lo = int(tt_ns.min()) // step * step - 2 * step
    hi = -(-int(tt_ns.max()) // step) * step + 2 * step
    count = (hi - lo) // step + 1
    if count >= tt_ns.size:  # fewer epochs than grid points: evaluate directly
        return series(*_jd2(tt_ns))
    knots = lo + np.arange(count, dtype=np.int64) * step
    spline = CubicSpline((knots - lo) * 1e-9, series(*_jd2(knots)), axis=0)
    return spline((tt_ns - lo) * 1e-9)


def _jd2(tt_ns: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    days, rem = np.divmod(tt_ns, NS_PER_DAY)
    return UNIX_EPOCH_JD + days.astype(np.float64), rem.astype(np.float64) / NS_PER_DAY


def sun_position_gcrf(t_ns: ArrayLike) -> NDArray[np.float64]:
    """Earth-centre → Sun vector in GCRF (ICRS axes), metres, shape (N, 3)."""
    return _evaluate(_sun_at_tt, t_ns, 3600.0)


def moon_position_gcrf(t_ns: ArrayLike) -> NDArray[np.float64]:
    """Earth-centre → Moon vector in GCRF, metres, shape (N, 3)."""
    return _evaluate(_moon_at_tt, t_ns, 600.0)


__all__ = ['AU_M', 'MOON_RADIUS_M', 'SUN_RADIUS_M', 'moon_position_gcrf', 'sun_position_gcrf']
