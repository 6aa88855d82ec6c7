"""Misaligned sensors on a pass whose star tracker is away for 1100 s (blinded by the Sun,
then a 600 s outage), without an Earth sensor: the misalignments are estimated against the
tracker, within 3σ of what was planted; taken out, the smoother stays inside its 3σ; left
in, the filter drifts with them, its gate locks the tracker out after the outage, the
lock-out recovery says so (a dated ``filter_lockout``), and the smoother stays inside its 3σ
too, the misalignments' share being in its covariance where the tracker is away."""

import numpy as np
import pytest

from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.simulation.pass_simulation import LeoScenario
from replay.simulation.pass_writer import write_scenario

SUN = np.radians([0.0, 0.4, 0.0])
MAG = np.radians([0.3, 0.0, -0.5])
OUTAGE = (1200.0, 1800.0)
CHI2_3_9973 = 14.156


def _scenario(sun=SUN, mag=MAG):
    sensors = tuple(x for x in LeoScenario().sensors if x != 'earth')
    return LeoScenario(
        duration_s=3000.0, sensors=sensors, sun_misalignment_rad=tuple(sun),
        mag_misalignment_rad=tuple(mag), planted=('star_tracker_dropout',), star_dropout_s=OUTAGE,
    )  # fmt: skip


@pytest.fixture(scope='module')
def misaligned(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('misaligned')
    log, mission, _ = write_scenario(_scenario(), tmp / 'p.mcap')
    applied = tmp / 'applied.toml'
    applied.write_text(
        mission.read_text().replace('[filter]\n', '[filter]\nestimate_misalignment = true\n')
    )
    return run_replay(load_replay_inputs(log, mission)), run_replay(
        load_replay_inputs(log, applied)
    )


def _inside(res) -> float:
    c = res.comparisons['truth']
    nees = np.einsum('ni,nij,nj->n', c.error, np.linalg.inv(c.cov), c.error)
    return float(np.mean(nees <= CHI2_3_9973))


def test_the_estimates_are_within_3_sigma_of_the_planted(misaligned):
    res, _ = misaligned
    for name, planted in (('sun', SUN), ('mag', MAG)):
        est = res.misalignments[name]
        z = (est.rotvec_rad - planted) / est.sigma_rad
        print(
            f'\n{name}: {np.degrees(est.rotvec_rad).round(4)} ± {np.degrees(est.sigma_rad).round(4)} deg, planted {np.degrees(planted)}'
        )
        assert np.all(np.abs(z) < 3), (name, z)
    assert np.all(np.degrees(res.misalignments['sun'].sigma_rad) < 0.02)


def test_taken_out_the_smoother_stays_inside_its_3_sigma(misaligned):
    left_in, taken_out = misaligned
    print(
        f'\ninside 3σ: misalignment left in {_inside(left_in):.4f}, taken out {_inside(taken_out):.4f}'
    )
    assert taken_out.misalignment_applied and _inside(taken_out) >= 0.99
    assert not any(e.kind == 'filter_lockout' for e in taken_out.events)
    # left in, the misalignments' share of the attitude error is in the covariance where the
    # tracker is away (replay.analysis.misalignment_budget)
    assert _inside(left_in) >= 0.99


def test_left_in_the_lockout_is_dated_and_the_tracker_accepted_again(misaligned):
    res, _ = misaligned
    t0 = res.fi.t_ns[0]
    locks = [e for e in res.events if e.kind == 'filter_lockout']
    assert locks, sorted({e.kind for e in res.events})
    lockout_s = res.inputs.settings.lockout_s
    assert OUTAGE[1] <= (locks[0].end_ns - t0) * 1e-9 <= OUTAGE[1] + lockout_s + 2
    d = res.record.decision['star_tracker']
    after = ((res.fi.t_ns - t0) * 1e-9 > OUTAGE[1] + lockout_s) & (d >= 0)
    assert np.mean(d[after] == 0) > 0.99


def test_aligned_sensors_no_lockout(tmp_path):
    log, mission, _ = write_scenario(
        _scenario(sun=np.zeros(3), mag=np.zeros(3)), tmp_path / 'p.mcap'
    )
    res = run_replay(load_replay_inputs(log, mission))
    assert not any(e.kind == 'filter_lockout' for e in res.events)
    assert all(
        np.degrees(m.rotvec_rad) @ np.degrees(m.rotvec_rad) < 0.05**2
        for m in res.misalignments.values()
    )


def test_earth_sensor_and_the_range_of_misalignments(tmp_path):
    """An Earth sensor (two angles) 1° off, the Sun sensor 0.05°, the magnetometer 0.5°, on a
    pass with the star tracker throughout: each estimate within 3σ of what was planted (the
    Earth sensor's rotation about its boresight, nadir, is not observed in nadir pointing:
    its σ says so), and taken out the smoother stays inside its 3σ."""
    earth = np.radians([0.6, -0.8, 0.0])
    sun = np.radians([0.05, 0.0, 0.0])
    mag = np.radians([0.0, 0.3, 0.4])
    sc = LeoScenario(
        duration_s=3000.0, sun_misalignment_rad=tuple(sun), mag_misalignment_rad=tuple(mag),
        earth_misalignment_rad=tuple(earth),
    )  # fmt: skip
    log, mission, _ = write_scenario(sc, tmp_path / 'p.mcap')
    res = run_replay(load_replay_inputs(log, mission))
    for name, planted in (('earth', earth), ('sun', sun), ('mag', mag)):
        est = res.misalignments[name]
        z = (est.rotvec_rad - planted) / est.sigma_rad
        print(
            f'\n{name}: {np.degrees(est.rotvec_rad).round(4)} ± {np.degrees(est.sigma_rad).round(4)} deg, planted {np.degrees(planted)}'
        )
        assert np.all(np.abs(z) < 3), (name, z)
    across = np.degrees(res.misalignments['earth'].sigma_rad[:2])
    assert np.all(across < 0.02), across
    applied = tmp_path / 'applied.toml'
    applied.write_text(
        mission.read_text().replace('[filter]\n', '[filter]\nestimate_misalignment = true\n')
    )
    taken_out = run_replay(load_replay_inputs(log, applied))
    assert taken_out.misalignment_applied and _inside(taken_out) >= 0.99
