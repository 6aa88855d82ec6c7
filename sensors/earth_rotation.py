"""The rotation between GCRF and ITRF (IAU 2006/2000A, CIO based, through pyerfa).

``itrf_from_gcrf`` is the matrix that takes GCRF coordinates to ITRF coordinates:
``r_itrf = itrf_from_gcrf.apply(r_gcrf)``. It is the product of the polar motion, the Earth
rotation angle (from UT1) and the celestial-to-intermediate matrix (precession–nutation).
The last one varies slowly, so by default it is computed on a one-hour grid and interpolated
(error below 1e-9 rad); the rotation angle is computed at every epoch.
"""

from __future__ import annotations

import erfa
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.timescales import tt_jd2_from_utc_ns, ut1_jd2_from_utc_ns

EARTH_ROTATION_RATE = 7.292115146706979e-5  # rad/s, IERS conventions (mean sidereal rate)


def _c2i(t_ns: NDArray[np.int64], grid_s: float | None) -> NDArray[np.float64]:
    tt1, tt2 = tt_jd2_from_utc_ns(t_ns)
    if grid_s is None or t_ns.size < 64:
        return np.asarray(erfa.c2i06a(tt1, tt2)).reshape(-1, 3, 3)
    step = int(grid_s * 1e9)
    lo = int(t_ns.min()) // step * step
    hi = -(-int(t_ns.max()) // step) * step
    knots = np.arange(lo, hi + step, step, dtype=np.int64)
    k1, k2 = tt_jd2_from_utc_ns(knots)
    mats = np.asarray(erfa.c2i06a(k1, k2)).reshape(-1, 9)
    out = np.empty((t_ns.size, 9))
    x = (t_ns - lo).astype(np.float64)
    xk = (knots - lo).astype(np.float64)
    for j in range(9):
        out[:, j] = np.interp(x, xk, mats[:, j])
    return out.reshape(-1, 3, 3)


def itrf_from_gcrf(
    t_ns: ArrayLike,
    *,
    dut1_s: ArrayLike = 0.0,
    xp_rad: ArrayLike = 0.0,
    yp_rad: ArrayLike = 0.0,
    grid_s: float | None = 3600.0,
) -> Rotation:
    """GCRF → ITRF rotation at each epoch.

    Args:
        t_ns: Recorded UTC epochs, int64 ns, shape (N,).
        dut1_s: UT1 − UTC in seconds (0 without Earth orientation parameters: then the
            rotation angle is off by up to 6.6e-5 rad).
        xp_rad: Polar motion x, radians (0 by default: ≲ 1.5e-6 rad).
        yp_rad: Polar motion y, radians.
        grid_s: Interpolation step of the precession–nutation matrix; ``None`` computes it at
            every epoch.

    Returns:
        ``itrf_from_gcrf``, shape (N,).
    """
    t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
    c2i = _c2i(t, grid_s)
    u1, u2 = ut1_jd2_from_utc_ns(t, dut1_s)
    era = np.asarray(erfa.era00(u1, u2))
    tt1, tt2 = tt_jd2_from_utc_ns(t)
    sp = erfa.sp00(tt1, tt2)
    rpom = np.asarray(
        erfa.pom00(np.broadcast_to(xp_rad, t.shape), np.broadcast_to(yp_rad, t.shape), sp)
    ).reshape(-1, 3, 3)
    c, s = np.cos(era), np.sin(era)
    r3 = np.zeros((t.size, 3, 3))
    r3[:, 0, 0] = c
    r3[:, 0, 1] = s
    r3[:, 1, 0] = -s
    r3[:, 1, 1] = c
    r3[:, 2, 2] = 1.0
    return Rotation.from_matrix(rpom @ r3 @ c2i)


def earth_rotation_vector_gcrf() -> NDArray[np.float64]:
    """The Earth's rotation vector in GCRF (along +z to 1e-6 rad), rad/s."""
    return np.array([0.0, 0.0, EARTH_ROTATION_RATE])


__all__ = ['EARTH_ROTATION_RATE', 'earth_rotation_vector_gcrf', 'itrf_from_gcrf']
