"""Earth rotation, orbits, orbital frames and eclipses against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sensors.earth_rotation import itrf_from_gcrf
from sensors.frames import lvlh_ccsds_from_gcrf, qsw_from_gcrf, tnw_from_gcrf
from sensors.orbit import (
    J2_EARTH,
    MU_EARTH,
    R_EARTH,
    InterpolatedOrbit,
    KeplerJ2Orbit,
    TleOrbit,
    read_oem,
)
from sensors.scene import Scene
from sensors.targets import in_eclipse
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2025-06-01T00:00:00')
ISS_1 = '1 25544U 98067A   24001.50000000  .00016717  00000-0  10270-3 0  9005'
ISS_2 = '2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537'


def _leo(e: float = 0.001) -> KeplerJ2Orbit:
    return KeplerJ2Orbit.from_elements(T0, 7_000e3, e, np.radians(98.0), 0.3, 0.2, 0.1)


def test_itrf_rotation_agrees_with_skyfield():
    skyfield = pytest.importorskip('skyfield.api')
    from skyfield.framelib import itrs

    ts = skyfield.load.timescale(builtin=True)
    t = T0 + np.arange(0, 86400 * 2, 3600 * 7).astype(np.int64) * 10**9
    st = ts.utc(2025, 6, 1, 0, 0, (t - T0) / 1e9)
    ours = itrf_from_gcrf(t, dut1_s=st.dut1).as_matrix()
    ref = np.moveaxis(itrs.rotation_at(st), -1, 0)
    angle = Rotation.from_matrix(ours @ np.transpose(ref, (0, 2, 1))).magnitude()
    print(f'ITRF vs Skyfield: max {np.degrees(angle.max()) * 3600 * 1000:.2f} mas')
    assert angle.max() < 5e-8  # 10 mas: Skyfield's own nutation/UT1 handling


def test_tle_orbit_agrees_with_skyfield_sgp4():
    skyfield = pytest.importorskip('skyfield.api')
    ts = skyfield.load.timescale(builtin=True)
    sat = skyfield.EarthSatellite(ISS_1, ISS_2, 'ISS', ts)
    t = utc_ns_from_iso('2024-01-01T12:00:00') + np.arange(0, 6000, 300) * 10**9
    r, _ = TleOrbit(ISS_1, ISS_2).state_gcrf(t)
    ref = sat.at(ts.utc(2024, 1, 1, 12, 0, np.arange(0, 6000, 300))).position.m.T
    assert np.linalg.norm(r - ref, axis=1).max() < 5.0  # metres


def test_j2_regresses_the_node_at_the_analytic_rate():
    orbit = _leo(e=0.0)
    day = T0 + np.array([0, 86400 * 10**9])
    r, v = orbit.state_gcrf(day)
    h = np.cross(r, v)
    node = np.arctan2(h[:, 0], -h[:, 1])
    n = np.sqrt(MU_EARTH / 7_000e3**3)
    rate = -1.5 * n * J2_EARTH * (R_EARTH / 7_000e3) ** 2 * np.cos(np.radians(98.0))
    drift = np.angle(np.exp(1j * (node[1] - node[0])))
    assert drift == pytest.approx(rate * 86400, rel=0.02)


def test_two_body_orbit_closes_after_one_period():
    orbit = KeplerJ2Orbit.from_elements(T0, 7_000e3, 0.01, 1.0, 0.3, 0.2, 0.1, j2=0.0)
    period = 2 * np.pi * np.sqrt(7_000e3**3 / MU_EARTH)
    r, _ = orbit.state_gcrf(np.array([T0, T0 + round(period * 1e9)]))
    assert np.linalg.norm(r[1] - r[0]) < 1e-3


def test_an_integration_is_reused_for_the_epochs_it_covers(monkeypatch):
    """A later request inside a span already integrated (either direction) does not integrate
    again, and agrees with a fresh integration over its own span within the integrator's atol
    (1e-6 m) plus its relative tolerance on 7,000 km (1e-11: 7e-5 m)."""
    import sensors.orbit as orbit_module

    calls = []
    real = orbit_module.solve_ivp
    monkeypatch.setattr(
        orbit_module, 'solve_ivp', lambda *a, **k: calls.append(a[1]) or real(*a, **k)
    )
    hour = 3600 * 10**9
    short = T0 + np.linspace(-0.5 * hour, 0.7 * hour, 2000).astype(np.int64)
    fresh_r, fresh_v = _leo().state_gcrf(short)
    assert len(calls) == 2  # forward and backward
    orbit = _leo()
    orbit.state_gcrf(T0 + np.array([-hour, 2 * hour]))
    r, v = orbit.state_gcrf(short)
    assert len(calls) == 4  # the second request was inside the first's spans
    assert np.abs(r - fresh_r).max() < 1e-6 + 7e-5
    assert np.abs(v - fresh_v).max() < 1e-6
    orbit.state_gcrf(T0 + np.array([3 * hour]))  # beyond: integrated again, further
    assert len(calls) == 5 and calls[-1][1] == pytest.approx(3 * 3600.0)


def test_hermite_interpolation_of_telemetry_states():
    orbit = _leo()
    t = T0 + np.arange(0, 5400, 60) * 10**9
    r, v = orbit.state_gcrf(t)
    interp = InterpolatedOrbit(t, r, v)
    mid = t[:-1] + 30 * 10**9
    ri, _ = interp.state_gcrf(mid)
    rr, _ = orbit.state_gcrf(mid)
    assert np.linalg.norm(ri - rr, axis=1).max() < 1.0


def test_oem_segments_read_and_interpolate(tmp_path):
    orbit = _leo()
    t = T0 + np.arange(0, 3600, 60) * 10**9
    r, v = orbit.state_gcrf(t)
    lines = [
        'CCSDS_OEM_VERS = 2.0',
        'CREATION_DATE = 2025-06-01T00:00:00',
        'ORIGINATOR = TEST',
        'META_START',
        'OBJECT_NAME = SAT',
        'OBJECT_ID = 2025-001A',
        'CENTER_NAME = EARTH',
        'REF_FRAME = GCRF',
        'TIME_SYSTEM = UTC',
        'START_TIME = 2025-06-01T00:00:00',
        'STOP_TIME = 2025-06-01T00:59:00',
        'META_STOP',
    ]
    for ti, ri, vi in zip(t, r / 1e3, v / 1e3, strict=True):
        stamp = np.datetime64(int(ti), 'ns').astype(str)
        lines.append(f'{stamp} ' + ' '.join(f'{x:.9f}' for x in (*ri, *vi)))
    path = tmp_path / 'x.oem'
    path.write_text('\n'.join(lines) + '\n')
    (seg,) = read_oem(path)
    got, _ = seg.state_gcrf(t[5:7] + 17 * 10**9)
    ref, _ = orbit.state_gcrf(t[5:7] + 17 * 10**9)
    assert np.linalg.norm(got - ref, axis=1).max() < 1.0
    bad = tmp_path / 'bad.oem'
    bad.write_text(path.read_text().replace('REF_FRAME = GCRF', 'REF_FRAME = ITRF'))
    from sensors.errors import SensorConfigError

    with pytest.raises(SensorConfigError, match=r'line 12: REF_FRAME: expected one of'):
        read_oem(bad)


def test_orbital_frames_from_plain_numpy():
    r, v = _leo().state_gcrf(T0 + np.arange(5) * 10**11)
    q = r / np.linalg.norm(r, axis=1, keepdims=True)
    w = np.cross(r, v)
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    s = np.cross(w, q)
    x_gcrf = np.array([1.0, 2.0, -0.5])
    np.testing.assert_allclose(
        qsw_from_gcrf(r, v).apply(x_gcrf),
        np.column_stack([q @ x_gcrf, s @ x_gcrf, w @ x_gcrf]),
        atol=1e-12,
    )
    # Yamanaka–Ankersen / CCSDS LVLH: x_lvlh = y_qsw, y = −z_qsw, z = −x_qsw
    qsw = qsw_from_gcrf(r, v).apply(x_gcrf)
    np.testing.assert_allclose(
        lvlh_ccsds_from_gcrf(r, v).apply(x_gcrf),
        np.column_stack([qsw[:, 1], -qsw[:, 2], -qsw[:, 0]]),
        atol=1e-12,
    )
    t_hat = v / np.linalg.norm(v, axis=1, keepdims=True)
    np.testing.assert_allclose(tnw_from_gcrf(r, v).apply(t_hat)[:, 0], 1.0, atol=1e-12)


def _shadow_point_source(r: np.ndarray, sun: np.ndarray) -> np.ndarray:
    """Independent shadow test: does the segment spacecraft → Sun centre cross the Earth's sphere?"""
    d = sun - r
    t = np.clip(-(np.einsum('ij,ij->i', r, d)) / np.einsum('ij,ij->i', d, d), 0.0, 1.0)
    closest = r + t[:, None] * d
    return np.linalg.norm(closest, axis=1) < R_EARTH


def _transitions(t_s: np.ndarray, flag: np.ndarray) -> np.ndarray:
    idx = np.flatnonzero(np.diff(flag.astype(int)) != 0)
    return t_s[idx]


def test_eclipse_entry_and_exit_agree_with_an_independent_shadow_model_within_1_s():
    orbit = _leo()
    t = T0 + np.arange(0, 3 * 5900 * 10, 1) * 100_000_000  # 0.1 s steps over three orbits
    scene = Scene.from_orbit(orbit, t)
    ours = in_eclipse(scene)
    ref = _shadow_point_source(scene.r_gcrf, scene.sun_gcrf)
    t_s = (t - T0) * 1e-9
    a, b = _transitions(t_s, ours), _transitions(t_s, ref)
    assert len(a) == len(b) >= 4
    print(f'eclipse transitions: {len(a)}, max difference {np.abs(a - b).max():.2f} s')
    assert np.abs(a - b).max() <= 1.0
