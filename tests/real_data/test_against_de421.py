"""Sun and Moon directions against JPL DE421 (the ``de421`` package read by ``jplephem``)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from sensors.cones import angle_between
from sensors.ephemerides import moon_position_gcrf, sun_position_gcrf
from sensors.timescales import tt_jd2_from_utc_ns, utc_ns_from_iso
from tests.tolerances import DEG

de421 = pytest.importorskip('de421')
ephem = pytest.importorskip('jplephem.ephem')


@pytest.fixture(scope='module')
def jpl():
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return ephem.Ephemeris(de421)


def _epochs() -> np.ndarray:
    start = utc_ns_from_iso('2000-01-01T00:00:00')
    stop = utc_ns_from_iso('2049-12-31T00:00:00')
    return np.linspace(start, stop, 1500).astype(np.int64)


def _jpl_geocentric(jpl, name: str, t_ns: np.ndarray) -> np.ndarray:
    tt1, tt2 = tt_jd2_from_utc_ns(t_ns)
    moon = jpl.position('moon', tt1, tt2)  # geocentric Moon, km
    if name == 'moon':
        return moon.T
    earth = jpl.position('earthmoon', tt1, tt2) - moon * jpl.earth_share
    return (jpl.position('sun', tt1, tt2) - earth).T


def test_sun_direction_within_0_01_deg_over_2000_2050(jpl):
    t = _epochs()
    ours = sun_position_gcrf(t)
    ref = _jpl_geocentric(jpl, 'sun', t)
    err = angle_between(ours, ref)
    print(
        f'Sun direction vs DE421: max {np.degrees(err.max()) * 3600:.3f} arcsec over {t.size} epochs'
    )
    assert err.max() < 0.01 * DEG
    np.testing.assert_allclose(
        np.linalg.norm(ours, axis=1), np.linalg.norm(ref, axis=1) * 1e3, rtol=1e-6
    )


def test_moon_direction_within_0_01_deg(jpl):
    t = _epochs()
    err = angle_between(moon_position_gcrf(t), _jpl_geocentric(jpl, 'moon', t))
    print(f'Moon direction vs DE421: max {np.degrees(err.max()) * 3600:.1f} arcsec')
    assert err.max() < 0.01 * DEG
