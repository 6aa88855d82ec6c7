"""Time as telemetry carries it: CCSDS time codes and counts of a declared scale, to UTC ns.

Every stream is indexed by recorded-style UTC ns (the Unix count, which names no leap second).
Spacecraft count TAI or GPS seconds from an epoch instead; CCSDS 301.0-B-4 gives the codes:

- **CUC** (unsegmented): ``coarse_octets`` (1–4) of whole seconds then ``fine_octets`` (0–3) of
  binary fraction, from the epoch (the CCSDS level-1 epoch is 1958-01-01T00:00:00 TAI).
- **CDS** (day segmented): ``day_octets`` (2 or 3) of days from the epoch, 4 octets of
  milliseconds of the day, then 0, 2 (microseconds) or 4 (picoseconds) octets.

A count in TAI or GPS becomes UTC through pyerfa (``erfa.taiutc``, ``erfa.d2dtf``): the
leap-second table is erfa's. A TAI instant inside a leap second is named 23:59:60, which the
Unix count cannot hold: it takes the name of the second before (23:59:59 and its fraction),
as ``sensors.timescales`` does, so the two agree on every instant.
Leap seconds are applied as whole seconds (the fractional offsets of 1961–1971 are not
modelled). GPS is TAI − 19 s. A count in ``UTC`` is taken as Unix-style (no leap seconds).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import erfa
import numpy as np
from numpy.typing import NDArray

NS_PER_S = 1_000_000_000
NS_PER_DAY = 86_400 * NS_PER_S
UNIX_EPOCH_JD = 2440587.5
#: TAI − GPS, s.
TAI_MINUS_GPS_S = 19
SCALES = ('TAI', 'GPS', 'UTC')
CCSDS_EPOCH = '1958-01-01T00:00:00'


def count_ns_from_iso(text: str) -> int:
    """The Unix-style count (ns since 1970-01-01T00:00:00 of the same scale) of a calendar date.

    Raises:
        ValueError: If ``text`` is not an ISO-8601 date or date and time.
    """
    return int(np.datetime64(text.strip().rstrip('Z'), 'ns').astype(np.int64))


def _utc_s_from_tai_s(whole_s: NDArray[np.int64]) -> NDArray[np.int64]:
    """UTC whole seconds (Unix count) from TAI whole seconds, each through erfa."""
    days, sec_of_day = np.divmod(whole_s, 86_400)
    with warnings.catch_warnings():
        # erfa calls dates beyond its leap-second table "dubious": the last offset stands.
        warnings.simplefilter('ignore', erfa.ErfaWarning)
        u1, u2 = erfa.taiutc(UNIX_EPOCH_JD + days.astype(np.float64), sec_of_day / 86_400.0)
        iy, im, iday, hmsf = erfa.d2dtf('UTC', 0, u1, u2)
        djm0, djm = erfa.cal2jd(iy, im, iday)
    date = np.round(djm0 + djm - UNIX_EPOCH_JD).astype(np.int64)
    # d2dtf rounds to whole seconds; inside a leap second it says 60, named 59 here.
    seconds = hmsf['h'].astype(np.int64) * 3600 + hmsf['m'] * 60 + np.minimum(hmsf['s'], 59)
    return date * 86_400 + seconds


def utc_ns_from_tai_count(tai_ns: NDArray[np.int64]) -> NDArray[np.int64]:
    """Recorded-style UTC ns from TAI ns counted from 1970-01-01T00:00:00 TAI.

    TAI − UTC is constant but across leap seconds: it is asked of erfa at the first and last
    second of each TAI day met, and only the days where the two differ go second by second.
    """
    tai = np.asarray(tai_ns, dtype=np.int64)
    whole_s, frac_ns = np.divmod(tai, NS_PER_S)
    days = whole_s // 86_400
    if days.size == 0:
        return tai.copy()
    uniq, which = np.unique(days, return_inverse=True)
    first = uniq * 86_400
    offset_first = first - _utc_s_from_tai_s(first)
    offset_last = first + 86_399 - _utc_s_from_tai_s(first + 86_399)
    utc_s = whole_s - offset_first[which]
    changing = np.flatnonzero(offset_first != offset_last)
    if changing.size:
        rows = np.flatnonzero(np.isin(which, changing))
        utc_s[rows] = _utc_s_from_tai_s(whole_s[rows])
    return utc_s * NS_PER_S + frac_ns


def utc_ns_from_count(count_ns: NDArray[np.int64], scale: str) -> NDArray[np.int64]:
    """Recorded-style UTC ns from a Unix-style count of ``scale`` (TAI, GPS or UTC).

    Raises:
        ValueError: For another scale.
    """
    count = np.asarray(count_ns, dtype=np.int64)
    if scale == 'UTC':
        return count
    if scale == 'TAI':
        return utc_ns_from_tai_count(count)
    if scale == 'GPS':
        return utc_ns_from_tai_count(count + TAI_MINUS_GPS_S * NS_PER_S)
    msg = f'expected a time scale among {", ".join(SCALES)}, found {scale!r}'
    raise ValueError(msg)


def _octets(buf: NDArray[np.uint8], at: NDArray[np.int64], n: int) -> NDArray[np.int64]:
    """Big-endian unsigned integers of ``n`` octets starting at each of ``at``."""
    value = np.zeros(at.shape[0], np.int64)
    for j in range(n):
        value = (value << 8) | buf[at + j].astype(np.int64)
    return value


@dataclass(frozen=True)
class TimeCode:
    """Where and how a packet carries its time (the secondary header's time code).

    Attributes:
        code: ``cuc`` or ``cds``.
        offset: Octets from the end of the primary header to the time code.
        coarse_octets: CUC whole-second octets, 1–4.
        fine_octets: CUC fraction octets, 0–3.
        day_octets: CDS day octets, 2 or 3.
        submillisecond_octets: CDS octets after the milliseconds: 0, 2 (µs) or 4 (ps).
        epoch: The epoch, ISO-8601, in ``scale``.
        scale: ``TAI``, ``GPS`` or ``UTC``.
    """

    code: str = 'cuc'
    offset: int = 0
    coarse_octets: int = 4
    fine_octets: int = 2
    day_octets: int = 2
    submillisecond_octets: int = 0
    epoch: str = CCSDS_EPOCH
    scale: str = 'TAI'

    @property
    def octets(self) -> int:
        """The time code's length."""
        if self.code == 'cuc':
            return self.coarse_octets + self.fine_octets
        return self.day_octets + 4 + self.submillisecond_octets

    def problems(self) -> list[tuple[str, str, str]]:
        """What is wrong with the declaration: (key, expected, found) triples."""
        out: list[tuple[str, str, str]] = []
        if self.code not in ('cuc', 'cds'):
            out.append(('code', '"cuc" or "cds"', repr(self.code)))
        if self.scale not in SCALES:
            out.append(('scale', ' or '.join(SCALES), repr(self.scale)))
        checks = {
            'offset': (self.offset >= 0, 'an octet count ≥ 0'),
            'coarse_octets': (1 <= self.coarse_octets <= 4, '1 to 4'),
            'fine_octets': (0 <= self.fine_octets <= 3, '0 to 3'),
            'day_octets': (self.day_octets in (2, 3), '2 or 3'),
            'submillisecond_octets': (self.submillisecond_octets in (0, 2, 4), '0, 2 or 4'),
        }
        out += [(k, want, str(getattr(self, k))) for k, (ok, want) in checks.items() if not ok]
        try:
            count_ns_from_iso(self.epoch)
        except ValueError:
            out.append(('epoch', 'an ISO-8601 date and time', repr(self.epoch)))
        return out

    def elapsed_ns(self, buf: NDArray[np.uint8], at: NDArray[np.int64]) -> NDArray[np.int64]:
        """Time since the epoch, ns, of the codes that start at offsets ``at`` of ``buf``."""
        if self.code == 'cuc':
            coarse = _octets(buf, at, self.coarse_octets)
            bits = 8 * self.fine_octets
            fine = _octets(buf, at + self.coarse_octets, self.fine_octets)
            sub = (fine * NS_PER_S + ((1 << bits) >> 1)) >> bits if bits else 0
            return coarse * NS_PER_S + sub
        days = _octets(buf, at, self.day_octets)
        ms = _octets(buf, at + self.day_octets, 4)
        sub = _octets(buf, at + self.day_octets + 4, self.submillisecond_octets)
        sub_ns = sub * 1000 if self.submillisecond_octets == 2 else sub // 1000
        of_day = np.minimum(ms * 1_000_000 + sub_ns, NS_PER_DAY - 1)  # a leap second's ms
        return days * NS_PER_DAY + of_day

    def utc_ns(self, buf: NDArray[np.uint8], at: NDArray[np.int64]) -> NDArray[np.int64]:
        """Recorded-style UTC ns of the codes that start at offsets ``at`` of ``buf``."""
        count = count_ns_from_iso(self.epoch) + self.elapsed_ns(buf, at)
        return utc_ns_from_count(count, self.scale)


__all__ = [
    'CCSDS_EPOCH',
    'SCALES',
    'TimeCode',
    'count_ns_from_iso',
    'utc_ns_from_count',
    'utc_ns_from_tai_count',
]
