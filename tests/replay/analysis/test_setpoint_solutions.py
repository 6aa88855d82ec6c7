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
