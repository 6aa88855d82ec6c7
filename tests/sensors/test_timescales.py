"""Time scales through erfa, checked against the leap-second table and the definitions."""

from __future__ import annotations

import erfa
import numpy as np

from sensors.timescales import (
    gps_ns_from_utc_ns,
    tai_minus_utc_s,
    tai_ns_from_utc_ns,
    tt_jd2_from_utc_ns,
    tt_ns_from_utc_ns,
    utc_ns_from_gps_ns,
    utc_ns_from_iso,
    utc_ns_from_tai_ns,
)

# Leap seconds after 1972: the dates TAI − UTC stepped, and the new value (IERS Bulletin C).
LEAPS = [
    ('1972-07-01', 11),
    ('1973-01-01', 12),
    ('1974-01-01', 13),
    ('1975-01-01', 14),
    ('1976-01-01', 15),
    ('1977-01-01', 16),
    ('1978-01-01', 17),
    ('1979-01-01', 18),
    ('1980-01-01', 19),
    ('1981-07-01', 20),
    ('1982-07-01', 21),
    ('1983-07-01', 22),
    ('1985-07-01', 23),
    ('1988-01-01', 24),
    ('1990-01-01', 25),
    ('1991-01-01', 26),
    ('1992-07-01', 27),
    ('1993-07-01', 28),
    ('1994-07-01', 29),
    ('1996-01-01', 30),
    ('1997-07-01', 31),
    ('1999-01-01', 32),
    ('2006-01-01', 33),
    ('2009-01-01', 34),
    ('2012-07-01', 35),
    ('2015-07-01', 36),
    ('2017-01-01', 37),
]


def test_leap_seconds_step_at_midnight():
    for date, value in LEAPS:
        t = utc_ns_from_iso(f'{date}T00:00:00')
        got = tai_minus_utc_s(np.array([t - 1, t, t + 86_400 * 10**9 * 100]))
        assert got.tolist() == [value - 1, value, value]


def test_tt_minus_utc_matches_erfa_table():
    t = np.array([utc_ns_from_iso(f'{y}-03-15T06:00:00') for y in range(1975, 2026)])
    jd1, jd2 = tt_jd2_from_utc_ns(t)
    utc_days = t / 86_400e9 + 2440587.5
    tt_minus_utc = ((jd1 - 2440587.5) * 86_400 + jd2 * 86_400) - (utc_days - 2440587.5) * 86_400
    dat = np.array([erfa.dat(y, 3, 15, 0.25) for y in range(1975, 2026)])
    np.testing.assert_allclose(tt_minus_utc, dat + 32.184, atol=2e-6)
    assert (tt_ns_from_utc_ns(t) - t).tolist() == [round((d + 32.184) * 1e9) for d in dat]


def test_gps_is_tai_minus_19s_and_18s_ahead_of_utc_in_2025():
    t = utc_ns_from_iso('2025-06-01T00:00:00')
    assert gps_ns_from_utc_ns(t) - t == 18 * 10**9
    assert int(utc_ns_from_gps_ns(gps_ns_from_utc_ns(t))) == t


def test_tai_to_utc_inverts_across_a_leap_second():
    t0 = utc_ns_from_iso('2016-12-31T23:59:58')
    t = t0 + np.arange(0, 4 * 10**9, 250_000_000)
    assert (utc_ns_from_tai_ns(tai_ns_from_utc_ns(t)) == t).all()


def test_utc_text_truncates_like_a_clock_against_numpy() -> None:
    """``utc_text`` agrees with numpy's datetime64 text (which truncates) at every precision."""
    from sensors.timescales import utc_text

    for t_ns in (0, 1_782_021_599_999_999_999, 1_700_000_000_960_000_000, -1):
        text = str(np.datetime64(t_ns, 'ns'))
        assert utc_text(t_ns, 9) == text + 'Z'
        assert utc_text(t_ns, 3) == str(np.datetime64(t_ns, 'ns').astype('datetime64[ms]')) + 'Z'
        assert utc_text(t_ns) == str(np.datetime64(t_ns, 'ns').astype('datetime64[s]')) + 'Z'
