"""The orbit from position/velocity samples (a GNSS stream, an OEM): interpolation, gaps,
extrapolation, and ITRF samples rotated with ERFA's own celestial-to-terrestrial matrix.

Error budgets: a cubic Hermite between 1 Hz LEO samples is off by h⁴|r⁗|/384 ≈ 1.5e-5 m
(|r⁗| ≈ n⁴ r = 9e-6 m/s⁴), its derivative by ~h³|r⁗|/72 ≈ 1e-7 m/s; the issue's bounds
(1 m, 1 mm/s) are far above both. The ITRF route differs from the GCRF route only by the
rounding of two rotations of a 7e6 m vector and of the two-part Julian dates (≲ 1e-7 m).
"""

import erfa
import numpy as np
import pytest

from replay.simulation.pass_simulation import LeoScenario, sample_grid
from sensors.earth_rotation import EARTH_ROTATION_RATE
from sensors.errors import OutOfRangeError
from sensors.orbit import KeplerJ2Orbit
from sensors.sampled_orbit import SampledOrbit


@pytest.fixture(scope='module')
def truth():
    sc = LeoScenario(duration_s=1200.0)
    orbit = sc.orbit()
    t = sample_grid(sc.t0_ns, 1200.0, 1.0)
    r, v = orbit.state_gcrf(t)
    return orbit, t, r, v


def erfa_itrf(t_ns, r, v):
    """GCRF → ITRF with erfa.c2t06a (UT1 = UTC, no polar motion), written here on its own."""
    day, ns = np.divmod(t_ns, 86_400_000_000_000)  # a two-part JD keeps 1e-11 s
    u1, u2 = 2440587.5 + day.astype(float), ns / 86400e9
    a1, a2 = erfa.utctai(u1, u2)
    tt1, tt2 = erfa.taitt(a1, a2)
    m = erfa.c2t06a(tt1, tt2, u1, u2, 0.0, 0.0)
    r_t = np.einsum('nij,nj->ni', m, r)
    w = np.array([0.0, 0.0, EARTH_ROTATION_RATE])
    return r_t, np.einsum('nij,nj->ni', m, v) - np.cross(w, r_t)


def test_interpolation_between_1hz_samples_against_the_simulator_orbit(truth):
    orbit, t, r, v = truth
    sampled = SampledOrbit.from_samples(t, r, v)
    mid = t[:-1] + 500_000_000
    r_i, v_i = sampled.state_gcrf(mid)
    r_t, v_t = orbit.state_gcrf(mid)
    assert np.max(np.linalg.norm(r_i - r_t, axis=1)) < 1.0
    assert np.max(np.linalg.norm(v_i - v_t, axis=1)) < 1e-3


def test_itrf_samples_agree_with_gcrf_samples(truth):
    _, t, r, v = truth
    r_itrf, v_itrf = erfa_itrf(t, r, v)
    from_gcrf = SampledOrbit.from_samples(t, r, v)
    from_itrf = SampledOrbit.from_samples(t, r_itrf, v_itrf, frame='itrf')
    mid = t[:-1] + 250_000_000
    (r_g, v_g), (r_e, v_e) = from_gcrf.state_gcrf(mid), from_itrf.state_gcrf(mid)
    assert np.max(np.linalg.norm(r_g - r_e, axis=1)) < 1e-6
    # sample positions agreeing to δr ≲ 1e-7 m move the interpolant's slope by ~δr/h
    assert np.max(np.linalg.norm(v_g - v_e, axis=1)) < 1e-7


def test_extrapolation_is_two_body_j2_for_extrapolate_s_then_refused(truth):
    orbit, t, r, v = truth
    sampled = SampledOrbit.from_samples(t, r, v, extrapolate_s=60.0)
    after = np.array([t[-1] + 30_000_000_000, t[-1] + 60_000_000_000])
    before = np.array([t[0] - 60_000_000_000])
    for epochs in (after, before):
        r_x, _ = sampled.state_gcrf(epochs)
        r_t, _ = orbit.state_gcrf(epochs)  # the same force model: integration error only
        assert np.max(np.linalg.norm(r_x - r_t, axis=1)) < 1e-2
    with pytest.raises(OutOfRangeError) as err:
        sampled.state_gcrf(np.array([t[-1], t[-1] + 61_000_000_000]))
    assert err.value.mask.tolist() == [False, True]


def test_a_long_gap_has_no_orbit_and_is_listed(truth):
    _, t, r, v = truth
    keep = (t < t[300]) | (t > t[600])
    sampled = SampledOrbit.from_samples(t[keep], r[keep], v[keep], max_gap_s=120.0)
    assert sampled.gaps_ns == [(int(t[299]), int(t[601]))]
    r_x, _ = sampled.state_gcrf(np.array([t[200], t[450], t[700]]))
    assert np.isfinite(r_x[[0, 2]]).all() and np.isnan(r_x[1]).all()


def test_nan_rows_and_repeated_epochs_are_dropped(truth):
    _, t, r, v = truth
    r2 = r[:10].copy()
    r2[3] = np.nan
    tt = t[:10].copy()
    tt[6] = tt[5]
    sampled = SampledOrbit.from_samples(tt, r2, v[:10])
    assert sampled.t_ns.size == 8
    with pytest.raises(ValueError, match='at least two'):
        SampledOrbit.from_samples(t[:1], r[:1], v[:1])


def test_kepler_from_the_last_sample_is_what_extrapolation_uses(truth):
    _, t, r, v = truth
    sampled = SampledOrbit.from_samples(t, r, v)
    epoch = np.array([t[-1] + 45_000_000_000])
    direct = KeplerJ2Orbit.from_state(int(t[-1]), r[-1], v[-1]).state_gcrf(epoch)
    np.testing.assert_allclose(sampled.state_gcrf(epoch)[0], direct[0], atol=1e-9)


def test_position_and_velocity_from_two_streams(truth):
    """``[orbit] stream`` + ``velocity_stream`` (PoseStamped and TwistStamped, or two
    Vector3Stamped): paired by epoch, a fix whose other half is missing left out."""
    from sensors.orbit_config import orbit_from_table

    orbit, t, r, v = truth
    streams = {'pos': (t, r / 1e3), 'vel': (np.delete(t, 5), np.delete(v, 5, axis=0) / 1e3)}
    got = orbit_from_table(
        {'stream': 'pos', 'velocity_stream': 'vel'},
        None,
        lambda n: (streams[n][0], streams[n][1] * 1e3),
    )
    assert got.t_ns.size == t.size - 1
    mid = t[10:20] + 500_000_000
    assert np.max(np.linalg.norm(got.state_gcrf(mid)[0] - orbit.state_gcrf(mid)[0], axis=1)) < 1.0
    from sensors.errors import SensorConfigError

    with pytest.raises(
        SensorConfigError, match=r'\[orbit\] stream: expected position and velocity'
    ):
        orbit_from_table({'stream': 'pos'}, None, lambda n: streams[n])
