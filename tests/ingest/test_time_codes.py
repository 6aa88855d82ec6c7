"""Time scales of telemetry: TAI and GPS counts to UTC, against skyfield's own leap seconds."""

from __future__ import annotations

import numpy as np
import pytest

from ingest.time_codes import TimeCode, count_ns_from_iso, utc_ns_from_count, utc_ns_from_tai_count
from sensors.timescales import utc_ns_from_tai_ns

NS = 1_000_000_000


def test_tai_minus_utc_matches_bulletin_c_values():
    # IERS Bulletin C: TAI − UTC = 10 s from 1972-01-01, 36 s in 2016, 37 s from 2017-01-01
    for utc_iso, offset_s in (('1972-03-01', 10), ('2016-06-01', 36), ('2026-01-01', 37)):
        utc = count_ns_from_iso(utc_iso)
        assert int(utc_ns_from_tai_count(np.array([utc + offset_s * NS]))[0]) == utc


def test_tai_to_utc_agrees_with_skyfield_to_the_ns():
    skyfield_api = pytest.importorskip('skyfield.api')
    ts = skyfield_api.load.timescale(builtin=True)
    rng = np.random.default_rng(5)
    utc_s = rng.integers(80_000_000, 1_780_000_000, 40)  # 1972-07 to 2026-05
    for s in utc_s.tolist():
        cal = np.datetime64(s, 's').item()  # the UTC calendar date of the Unix count
        t = ts.utc(cal.year, cal.month, cal.day, cal.hour, cal.minute, cal.second)
        y, mo, d, h, mi, sec = t.tai_calendar()  # skyfield's own leap-second table
        tai_s = count_ns_from_iso(f'{y:04d}-{mo:02d}-{d:02d}') // NS + h * 3600 + mi * 60 + sec
        offset = round(tai_s - s)
        tai = s * NS + offset * NS + 123_456_789
        assert int(utc_ns_from_tai_count(np.array([tai]))[0]) == s * NS + 123_456_789


def test_day_wise_offsets_equal_second_by_second_conversion():
    rng = np.random.default_rng(2)
    tai = rng.integers(100_000_000 * NS, 1_800_000_000 * NS, 100_000)
    # across the 2016-12-31 leap second, second by second
    tai = np.concatenate([tai, 1_483_228_836 * NS + np.arange(-3 * NS, 3 * NS, NS // 4)])
    assert np.array_equal(utc_ns_from_tai_count(tai), utc_ns_from_tai_ns(tai))


def test_gps_is_tai_minus_19_s():
    gps = np.array([count_ns_from_iso('2026-01-01T00:00:18')])
    assert int(utc_ns_from_count(gps, 'GPS')[0]) == count_ns_from_iso('2026-01-01')


@pytest.mark.parametrize(
    ('code', 'key'),
    [
        (TimeCode(code='cud'), 'code'),
        (TimeCode(coarse_octets=5), 'coarse_octets'),
        (TimeCode(code='cds', day_octets=4), 'day_octets'),
        (TimeCode(code='cds', submillisecond_octets=3), 'submillisecond_octets'),
        (TimeCode(scale='TT'), 'scale'),
    ],
)
def test_declaration_problems_name_the_key(code, key):
    assert code.problems()[0][0] == key
