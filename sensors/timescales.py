"""Time scales for int64-nanosecond epochs through pyerfa: UTC (leap seconds), TAI, TT, GPS, UT1.

A bare ``t_ns`` is the time as recorded: nanoseconds since 1970-01-01 UTC, counted as Unix
time counts them (86,400 s a day; a leap second repeats). Julian dates appear only at the erfa
boundary, always in two parts ``(jd1, jd2)``: one float64 Julian date resolves only about
40 µs near 2.46e6.
"""

from __future__ import annotations

import warnings
from datetime import UTC, datetime

import erfa
import numpy as np
from numpy.typing import ArrayLike, NDArray

NS_PER_DAY = 86_400 * 1_000_000_000
UNIX_EPOCH_JD = 2440587.5
#: GPS time is defined as TAI − 19 s (constant since the GPS epoch, 1980-01-06).
GPS_MINUS_TAI_NS = -19_000_000_000
#: TT is defined as TAI + 32.184 s; the value erfa.taitt applies.
TT_MINUS_TAI_NS = 32_184_000_000


def utc_text(t_ns: int, digits: int = 0) -> str:
    """A UTC ns epoch as ISO-8601, ``2026-06-21T06:00:00.123Z``: ``digits`` decimals, truncated.

    Truncated like a clock, never rounded, so a time never reads as the next second.
    """
    sec, ns = divmod(int(t_ns), 10**9)
    whole = datetime.fromtimestamp(sec, UTC).strftime('%Y-%m-%dT%H:%M:%S')
    return whole + ('.' + f'{ns:09d}'[:digits] if digits > 0 else '') + 'Z'


def _ns(t_ns: ArrayLike) -> NDArray[np.int64]:
    return np.asarray(t_ns, dtype=np.int64)


def utc_jd2_from_utc_ns(t_ns: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """UTC as erfa's two-part quasi Julian date (whole days, fraction of the day)."""
    t = _ns(t_ns)
    days, rem = np.divmod(t, NS_PER_DAY)
    return UNIX_EPOCH_JD + days.astype(np.float64), rem.astype(np.float64) / NS_PER_DAY


def tai_minus_utc_s(t_ns: ArrayLike) -> NDArray[np.float64]:
    """TAI − UTC in seconds at each epoch (leap seconds; erfa's table, ``erfa.dat``).

    Unix-style recorded times cannot name a leap second itself: on a day that ends with one,
    every recorded time still carries that day's offset, and the next day's begins at 00:00:00.
    """
    jd1, jd2 = utc_jd2_from_utc_ns(t_ns)
    iy, im, iday, fd = erfa.jd2cal(jd1, jd2)
    with warnings.catch_warnings():
        # erfa flags dates past its table's horizon as "dubious": leap seconds not yet
        # announced cannot be known, and the last value is the best there is.
        warnings.simplefilter('ignore', erfa.ErfaWarning)
        return np.asarray(erfa.dat(iy, im, iday, fd), dtype=np.float64)


def tai_ns_from_utc_ns(t_ns: ArrayLike) -> NDArray[np.int64]:
    """TAI in ns since 1970-01-01 TAI (Unix-style count) from recorded UTC ns."""
    t = _ns(t_ns)
    return t + np.round(tai_minus_utc_s(t) * 1e9).astype(np.int64)


def tt_ns_from_utc_ns(t_ns: ArrayLike) -> NDArray[np.int64]:
    """TT in ns on the same count as ``tai_ns_from_utc_ns``."""
    return tai_ns_from_utc_ns(t_ns) + TT_MINUS_TAI_NS


def gps_ns_from_utc_ns(t_ns: ArrayLike) -> NDArray[np.int64]:
    """GPS time in ns on the same count as ``tai_ns_from_utc_ns`` (TAI − 19 s)."""
    return tai_ns_from_utc_ns(t_ns) + GPS_MINUS_TAI_NS


def utc_ns_from_tai_ns(t_tai_ns: ArrayLike) -> NDArray[np.int64]:
    """Recorded-style UTC ns from TAI ns (the inverse of ``tai_ns_from_utc_ns``).

    A TAI instant inside a leap second has no Unix-style UTC name; it maps to the last
    recorded-style instant of that day plus the fraction, as Unix clocks that repeat do.
    """
    t = _ns(t_tai_ns)
    utc = t - np.round(tai_minus_utc_s(t) * 1e9).astype(np.int64)
    for _ in range(2):  # the offset is piecewise constant: two passes settle on its side
        utc = t - np.round(tai_minus_utc_s(utc) * 1e9).astype(np.int64)
    return utc


def utc_ns_from_gps_ns(t_gps_ns: ArrayLike) -> NDArray[np.int64]:
    """Recorded-style UTC ns from GPS ns."""
    return utc_ns_from_tai_ns(_ns(t_gps_ns) - GPS_MINUS_TAI_NS)


def tt_jd2_from_utc_ns(t_ns: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """TT as a two-part Julian date, through ``erfa.utctai`` and ``erfa.taitt``."""
    t_tai = tai_ns_from_utc_ns(t_ns)
    days, rem = np.divmod(t_tai, NS_PER_DAY)
    return erfa.taitt(UNIX_EPOCH_JD + days.astype(np.float64), rem.astype(np.float64) / NS_PER_DAY)


def ut1_jd2_from_utc_ns(
    t_ns: ArrayLike, dut1_s: ArrayLike = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """UT1 as a two-part Julian date, from UT1 − UTC (seconds; 0 without Earth orientation data).

    Without Earth orientation parameters UT1 is taken equal to UTC: |UT1 − UTC| < 0.9 s, so the
    Earth's rotation angle is then off by at most 6.6e-5 rad (14").
    """
    jd1, jd2 = utc_jd2_from_utc_ns(t_ns)
    return erfa.utcut1(
        jd1, jd2, np.broadcast_to(np.asarray(dut1_s, dtype=np.float64), np.shape(jd1))
    )


def decimal_year_from_utc_ns(t_ns: ArrayLike) -> NDArray[np.float64]:
    """Calendar year plus the elapsed fraction of it (as the World Magnetic Model counts dates)."""
    t = _ns(t_ns).astype('datetime64[ns]')
    year = t.astype('datetime64[Y]')
    start = year.astype('datetime64[ns]')
    end = (year + 1).astype('datetime64[ns]')
    frac = (t - start).astype(np.float64) / (end - start).astype(np.float64)
    return year.astype(np.int64) + 1970 + frac


def utc_ns_from_iso(text: str) -> int:
    """Recorded-style UTC ns from an ISO-8601 string (``2025-01-01T00:00:00Z``)."""
    return int(np.datetime64(text.rstrip('Z'), 'ns').astype(np.int64))


__all__ = [
    'decimal_year_from_utc_ns',
    'gps_ns_from_utc_ns',
    'tai_minus_utc_s',
    'tai_ns_from_utc_ns',
    'tt_jd2_from_utc_ns',
    'tt_ns_from_utc_ns',
    'ut1_jd2_from_utc_ns',
    'utc_jd2_from_utc_ns',
    'utc_ns_from_gps_ns',
    'utc_ns_from_iso',
    'utc_ns_from_tai_ns',
]
