"""The replay's MARMOTTES three-setpoint cross-check (Earth roll, Earth pitch, yaw gyro).

The deterministic solutions are compared with the smoothed attitude and with the truth; the
yaw gyro's bias, removed with the smoother's estimate, would otherwise turn into a yaw drift,
which the branch-change event then reports.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from replay.analysis.attitude_comparison import attitude_error
from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.outputs.replay_outputs import summary
from replay.simulation.pass_simulation import LeoScenario
from replay.simulation.pass_writer import write_pass
from replay.simulation.scenario_mission import leo_setpoint_tables

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def short_pass(tmp_path_factory):
    d = tmp_path_factory.mktemp('setpoints')
    path, mission, _ = write_pass('leo', d / 'p.mcap', duration_s=60.0, planted=())
    mission.write_text(mission.read_text() + '\n' + leo_setpoint_tables(LeoScenario()))
    return path, mission


@pytest.fixture(scope='module')
def corrected(short_pass):
    return run_replay(load_replay_inputs(*short_pass))


def test_solutions_follow_the_truth_to_the_earth_sensor_noise(corrected, capsys):
    res = corrected
    series = res.setpoints.series
    assert series.sensors == ('earth_roll', 'earth_pitch', 'yaw_gyro')
    assert np.all(series.solved)
    assert res.setpoints.bias_removed == ('yaw_gyro',)
    t_q, q = res.inputs.values('truth')
    k = np.searchsorted(t_q, series.t_ns)
    err = np.degrees(np.linalg.norm(attitude_error(q[k, :4], series.body_from_gcrf_xyzw), axis=1))
    noise = np.degrees(LeoScenario().earth_noise)
    with capsys.disabled():
        print(
            f'\nthree-setpoint vs truth: RMS {np.sqrt(np.mean(err**2)):.4f} deg (Earth sensor σ {noise:.4f} deg)'
        )
    assert np.sqrt(np.mean(err**2)) < 3 * noise
    # the solutions' own covariance (Earth angles, the yaw gyro's random walk) against truth
    e = attitude_error(q[k, :4], series.body_from_gcrf_xyzw)
    cov = res.setpoints.covariance
    nees = np.einsum('ni,nij,nj->n', e, np.linalg.inv(cov), e)
    yaw = np.degrees(np.sqrt(cov[:, 2, 2]))
    with capsys.disabled():
        print(
            f'three-setpoint covariance against truth: mean NEES {nees.mean():.2f} over '
            f'{nees.size} epochs; yaw 1σ {yaw[0]:.4f}° at the start, {yaw[-1]:.4f}° after a '
            f'minute; cross-check with the smoother: mean NEES '
            f'{np.mean(res.setpoints.comparison.nees):.2f}'
        )
    assert 1.5 < nees.mean() < 4.5
    assert yaw[-1] > 2 * yaw[0]  # the gyro's axis drifts: its σ grows
    assert 1.5 < np.mean(res.setpoints.comparison.nees) < 4.5
    assert res.events == []  # the solutions stay on the filter's branch
    doc = summary(res)
    assert doc['setpoint_solutions']['status_counts']['solved'] == series.t_ns.size
    assert doc['comparisons']['three_setpoint']['count'] == series.t_ns.size
    jsonschema = pytest.importorskip('jsonschema')
    from pathlib import Path

    schema = Path(__file__).resolve().parents[3] / 'docs' / 'summary.schema.json'
    jsonschema.validate(json.loads(json.dumps(doc)), json.loads(schema.read_text()))


def test_the_smoothed_bias_is_what_keeps_yaw_from_drifting(short_pass, corrected, tmp_path):
    path, mission = short_pass
    raw = tmp_path / 'raw_gyro.mission.toml'
    raw.write_text(
        mission.read_text().replace('remove_filter_bias = true', 'remove_filter_bias = false')
    )
    uncorrected = run_replay(load_replay_inputs(path, raw))
    assert uncorrected.setpoints.bias_removed == ()
    # same readings, so the two resolutions differ by the integrated bias alone, about z
    a, b = corrected.setpoints.series, uncorrected.setpoints.series
    diff = attitude_error(b.body_from_gcrf_xyzw, a.body_from_gcrf_xyzw)
    s = (a.t_ns - a.t_ns[0]) * 1e-9
    bias_z = corrected.smoothed.bias[np.searchsorted(corrected.fi.t_ns, a.t_ns), 2]
    expected = -np.cumsum(np.r_[0.0, bias_z[1:] * np.diff(s)])
    np.testing.assert_allclose(diff[:, 2] - diff[0, 2], expected, atol=2e-5)
    assert abs(expected[-1]) > 5e-4  # the drift is there to see: 0.03° in a minute


def _synthetic(res, status, angles_deg):
    from reconstruct.pass_resolution import AttitudeSeries
    from replay.analysis.attitude_comparison import Comparison
    from replay.analysis.setpoint_solutions import SetpointSolutions

    n = status.size
    t = res.fi.t_ns[:n]
    series = AttitudeSeries(
        t, np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), np.zeros((n, 3)), status.astype(np.uint8),
        np.where(status == 1, 2, 1), np.zeros((n, 3)), ('a', 'b', 'c'),
    )  # fmt: skip
    err = np.zeros((n, 3))
    err[:, 0] = np.radians(angles_deg)
    cov = np.broadcast_to(np.eye(3) * 1e-8, (n, 3, 3))
    return SetpointSolutions(series, Comparison('three_setpoint', t, err, cov))


def test_ambiguity_runs_and_branch_departures_become_events(corrected):
    import copy

    from replay.analysis.pass_events import DEFAULTS, solution_events

    res = copy.copy(corrected)
    status = np.zeros(40, dtype=int)
    status[5:7] = 1  # two ambiguous epochs: under the 3-epoch threshold
    status[20:26] = 1
    angles = np.zeros(40)
    angles[30:35] = 12.0
    res.setpoints = _synthetic(res, status, angles)
    events = solution_events(res, DEFAULTS)
    kinds = [(e.kind, e.start_ns, e.end_ns) for e in events]
    t = res.fi.t_ns
    assert kinds == [
        ('solution_ambiguity', int(t[20]), int(t[25])),
        ('branch_change', int(t[30]), int(t[34])),
    ]
    assert events[0].values == {'epochs': 6, 'max_candidates': 2}


def test_a_90_minute_pass_at_10_hz_is_resolved_whole_by_both_commands(tmp_path, capsys):
    """The mixed law (Earth roll, pitch, yaw gyro) over 54,000 epochs: every epoch solved
    through the chained shortcut, none off the truth's branch, by ``marmotte reconstruct``
    (from the truth's first attitude, as a user would give a star tracker's) and the replay."""
    import dataclasses
    import time

    import pyarrow.parquet as pq

    from replay.cli import main
    from replay.simulation.pass_writer import write_scenario

    sc = dataclasses.replace(LeoScenario(planted=()), earth_rate_hz=10.0)
    path, mission, _ = write_scenario(sc, tmp_path / 'p.mcap')
    mission.write_text(mission.read_text() + '\n' + leo_setpoint_tables(sc))
    marks: list[tuple[str, float]] = []
    t0 = time.perf_counter()
    res = run_replay(
        load_replay_inputs(path, mission), progress=lambda m: marks.append((m, time.perf_counter()))
    )
    replay_s = time.perf_counter() - t0
    names = [m for m, _ in marks]
    k = names.index('three-setpoint solutions')
    resolution_s = marks[k + 1][1] - marks[k][1]
    series = res.setpoints.series
    assert len(series) == 54_000 and series.solved.all()
    assert not [e for e in res.events if e.kind in ('solution_ambiguity', 'branch_change')]
    t_q, q = res.inputs.values('truth')
    truth = q[np.searchsorted(t_q, series.t_ns), :4]
    err = np.degrees(np.linalg.norm(attitude_error(truth, series.body_from_gcrf_xyzw), axis=1))
    # a branch jump is a step of degrees; the Earth sensor's noise (0.086°) and the yaw gyro's
    # drift between bias estimates keep every epoch within a few tenths
    assert err.max() < 1.0
    # every epoch well observed: the Earth angles and the yaw rate are orthogonal constraints
    obs = summary(res)['setpoint_solutions']['observability']
    assert obs['condition_max'] < 1.1 and obs['weak_epochs'] == 0
    # a rate law without its starting attitude is refused, naming the key
    out = tmp_path / 'r'
    assert main(['reconstruct', str(path), '--config', str(mission), '-o', str(out)]) == 1
    assert '[reconstruct] initial_attitude_xyzw' in capsys.readouterr().err
    first = ', '.join(repr(float(x)) for x in truth[0])
    text = mission.read_text().replace(
        'remove_filter_bias = true', f'remove_filter_bias = true\ninitial_attitude_xyzw = [{first}]'
    )
    mission.write_text(text)
    assert (
        main(['reconstruct', str(path), '--config', str(mission), '-o', str(tmp_path / 'r')]) == 0
    )
    table = pq.read_table(tmp_path / 'r' / 'attitude.parquet')
    status = table.column('status').to_numpy()
    with capsys.disabled():
        print(
            f'\nmixed law, 54,000 epochs at 10 Hz: three-setpoint step {resolution_s:.2f} s of the '
            f"replay's {replay_s:.1f} s, max error "
            f'{err.max():.3f}°; marmotte reconstruct: {int((status == 0).sum()):,} solved'
        )
    assert (status == 0).all()


def test_the_hipparcos_scanner_resolved_by_its_sun_angles_and_spin_gyro(tmp_path, capsys):
    """A mixed law on a spinning spacecraft: the two-axis sun sensor on the spin axis and the
    gyro about it (GGK), 30 minutes, against the smoother each solution is independent of."""
    from replay.simulation.hipparcos_scenario import HipparcosScenario
    from replay.simulation.scenario_mission import hipparcos_setpoint_tables

    path, mission, _ = write_pass('hipparcos', tmp_path / 'h.mcap', duration_s=1800.0, planted=())
    mission.write_text(mission.read_text() + '\n' + hipparcos_setpoint_tables(HipparcosScenario()))
    res = run_replay(load_replay_inputs(path, mission))
    series = res.setpoints.series
    cmp = res.setpoints.comparison
    with capsys.disabled():
        print(
            f'\nhipparcos GGK: {int(series.solved.sum())} of {len(series)} solved, '
            f'{100 * cmp.inside_3sigma:.2f} % inside the combined 3σ, mean NEES {np.mean(cmp.nees):.2f}'
        )
    assert series.solved.all()
    assert not [e for e in res.events if e.kind in ('solution_ambiguity', 'branch_change')]
    assert cmp.inside_3sigma > 0.99
    assert 1.5 < np.mean(cmp.nees) < 4.5
