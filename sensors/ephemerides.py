"""Sun and Moon positions relative to the Earth's centre, in GCRF, metres (through pyerfa).

The Sun comes from ``erfa.epv00`` (the Earth's heliocentric position, accurate to a few km);
the Moon from ``erfa.moon98`` (Meeus's simplified ELP 2000-82B, about 10" in longitude).
Both are geometric positions: no light time, no aberration (the apparent Sun differs by about
20", the annual aberration). TDB is taken equal to TT (they differ by < 2 ms).
"""

from __future__ import annotations

import erfa
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sensors.timescales import tt_jd2_from_utc_ns

AU_M = 149_597_870_700.0
SUN_RADIUS_M = 695_700_000.0  # IAU 2015 nominal solar radius
MOON_RADIUS_M = 1_737_400.0


def sun_position_gcrf(t_ns: ArrayLike) -> NDArray[np.float64]:
    """Earth-centre → Sun vector in GCRF (ICRS axes), metres, shape (N, 3)."""
    tt1, tt2 = tt_jd2_from_utc_ns(np.atleast_1d(t_ns))
    pvh, _ = erfa.epv00(tt1, tt2)
    return -np.asarray(pvh['p'], dtype=np.float64).reshape(-1, 3) * AU_M


def moon_position_gcrf(t_ns: ArrayLike) -> NDArray[np.float64]:
    """Earth-centre → Moon vector in GCRF, metres, shape (N, 3)."""
    tt1, tt2 = tt_jd2_from_utc_ns(np.atleast_1d(t_ns))
    pv = erfa.moon98(tt1, tt2)
    return np.asarray(pv['p'], dtype=np.float64).reshape(-1, 3) * AU_M


__all__ = ['AU_M', 'MOON_RADIUS_M', 'SUN_RADIUS_M', 'moon_position_gcrf', 'sun_position_gcrf']
