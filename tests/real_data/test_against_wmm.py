"""World Magnetic Model: NOAA's published test values for WMM2025 and WMM2020."""

from __future__ import annotations

import numpy as np
import pytest

from sensors.magnetic_field import MagneticModel, declination_inclination_deg
from tests.conftest import data_path

WMM = data_path('magnetic-field-wmm')


def test_wmm2025_reproduces_the_12_noaa_values():
    model = MagneticModel.from_cof(WMM / 'WMM2025.COF')
    rows = np.loadtxt(WMM / 'WMM2025_TEST_VALUES.txt', comments='#')
    assert rows.shape[0] == 12
    b = model.field_geodetic_nT(
        np.radians(rows[:, 2]), np.radians(rows[:, 3]), rows[:, 1] * 1e3, rows[:, 0]
    )
    # X, Y, Z to the table's 0.1 nT rounding
    np.testing.assert_array_equal(np.round(b, 1), rows[:, 4:7])
    d, i = declination_inclination_deg(b)
    np.testing.assert_array_equal(np.round(i, 2), rows[:, 9])
    np.testing.assert_array_equal(np.round(d, 2), rows[:, 10])


def test_wmm2020_reproduces_the_noaa_values():
    model = MagneticModel.from_cof(WMM / 'WMM2020.COF')
    rows = np.loadtxt(WMM / 'WMM2020_TEST_VALUES.txt', comments='#')
    # columns: date, height km, lat, lon, D, I, H, X, Y, Z, F, ...
    b = model.field_geodetic_nT(
        np.radians(rows[:, 2]), np.radians(rows[:, 3]), rows[:, 1] * 1e3, rows[:, 0]
    )
    np.testing.assert_allclose(b, rows[:, 7:10], atol=0.05 + 1e-9)
    d, i = declination_inclination_deg(b)
    np.testing.assert_allclose(d, rows[:, 4], atol=0.005 + 1e-9)
    np.testing.assert_allclose(i, rows[:, 5], atol=0.005 + 1e-9)


def test_outside_the_model_span_is_refused_with_a_mask():
    from sensors.errors import OutOfRangeError

    model = MagneticModel.from_cof(WMM / 'WMM2025.COF')
    with pytest.raises(OutOfRangeError, match='1 of 2 epochs outside'):
        model.field_geodetic_nT(np.zeros(2), np.zeros(2), np.zeros(2), np.array([2026.0, 2031.0]))


def test_itrf_vector_agrees_with_the_geodetic_components():
    import erfa

    model = MagneticModel.from_cof(WMM / 'WMM2025.COF')
    lat, lon, h = np.radians(43.6), np.radians(1.44), 500e3
    ned = model.field_geodetic_nT(lat, lon, h, 2026.0)[0] * 1e-9
    r = np.asarray(erfa.gd2gc(1, lon, lat, h))
    b = model.field_itrf(r[None, :], 2026.0)[0]
    north = np.array([-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)])
    east = np.array([-np.sin(lon), np.cos(lon), 0.0])
    down = -np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    np.testing.assert_allclose([b @ north, b @ east, b @ down], ned, atol=1e-13)
