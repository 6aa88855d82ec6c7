"""The main job on the simulated leo scenario: planted anomalies found, clean pass quiet.

Truth is the simulator's own channel; the planted epochs come from its ``.planted.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.ccsds.aem import read_aem
from replay.prediction.attitude_provider import AemAttitude
from replay.simulation.pass_writer import write_pass
from tests.replay.analysis.scenario_checks import (
    assert_inside_3sigma,
    assert_planted_events_within_one_second,
)

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def clean(tmp_path_factory):
    d = tmp_path_factory.mktemp('clean')
    path, mission, _ = write_pass('leo', d / 'clean.mcap', planted=())
    return run_replay(load_replay_inputs(path, mission))


def test_every_planted_anomaly_is_an_event_within_one_second(planted, capsys):
    res, truth, _ = planted
    where = {
        'bias_step': ('bias_step', truth.anomalies['bias_step']['t_ns']),
        'stuck_mag': ('stuck_sensor', truth.anomalies['stuck_mag']['start_ns']),
        'star_tracker_dropout': (
            'sensor_dropout',
            truth.anomalies['star_tracker_dropout']['start_ns'],
        ),
        'time_jump': ('time_jump', truth.anomalies['time_jump']['t_ns']),
    }
    assert_planted_events_within_one_second(res, where, capsys)
    step = next(e for e in res.events if e.kind == 'bias_step')
    np.testing.assert_allclose(
        step.values['step_rad_s'], truth.anomalies['bias_step']['step_rad_s'], atol=3e-5
    )
    # one fault, one event: the frozen magnetometer's rejections are counted in its event
    stuck = next(e for e in res.events if e.kind == 'stuck_sensor')
    assert stuck.values['rejected'] > 0 and 'rejected' in stuck.message
    assert not [e for e in res.events if e.kind == 'outlier_burst']


def test_clean_pass_reports_no_event(clean):
    assert clean.events == []
    reasons = {o['reason'] for o in clean.expected_outages}
    assert reasons == {'eclipse', 'sun in exclusion cone'}


@pytest.mark.parametrize('which', ['planted', 'clean'])
def test_error_against_truth_inside_the_smoother_3sigma(which, planted, clean, capsys):
    res = planted[0] if which == 'planted' else clean
    assert_inside_3sigma(res, which, capsys, every_axis=True)
    c = res.comparisons['truth']
    assert np.degrees(c.angle.max()) < 0.05


def test_outputs_read_back(planted):
    res, _, written = planted
    doc = json.loads(Path(written['summary']).read_text())
    assert doc['pass']['filter_steps'] == res.fi.t_ns.size
    assert {e['kind'] for e in doc['events']} >= {
        'bias_step',
        'stuck_sensor',
        'sensor_dropout',
        'time_jump',
    }
    assert doc['sensors']['star_tracker']['count'] > 0
    # the AEM is the smoothed attitude, interpolated by the AEM reader at its own epochs
    aem = AemAttitude(read_aem(written['aem']))
    t = res.fi.t_ns[::10]
    got = aem.attitude(t).body_from_gcrf_xyzw
    dots = np.abs(np.einsum('ij,ij->i', got, res.smoothed.q[::10]))
    assert np.all(dots > 1 - 1e-12)
    page = Path(written['report']).read_text()
    from replay.outputs.linked_plots import plotly_js

    assert plotly_js() in page  # the library inlined, from the installed package
    ours = page.replace(plotly_js(), '')
    assert 'http://' not in ours and 'https://' not in ours  # nothing fetched
    figures = json.loads(ours.split('id="figures">', 1)[1].split('</script>', 1)[0])
    assert len(figures) >= 5 and all(f['data'] for f in figures)


def test_mcap_ros1_and_ros2_bags_give_identical_statistics(tmp_path):
    from replay.outputs.replay_outputs import summary

    stats = {}
    for fmt, name in (('mcap', 'p.mcap'), ('rosbag2', 'p2'), ('rosbag1', 'p1.bag')):
        path, mission, _ = write_pass('leo', tmp_path / name, fmt=fmt, duration_s=900.0, planted=())
        doc = summary(run_replay(load_replay_inputs(path, mission)))
        stats[fmt] = (doc['comparisons'], doc['sensors'], doc['gyro_bias'], doc['events'])
    for fmt in ('rosbag2', 'rosbag1'):
        comparisons, sensors, bias, events = stats[fmt]
        assert comparisons == stats['mcap'][0]
        assert bias == stats['mcap'][2] and events == stats['mcap'][3]
        strip = {k: {kk: vv for kk, vv in v.items() if kk != 'topic'} for k, v in sensors.items()}
        assert strip == {
            k: {kk: vv for kk, vv in v.items() if kk != 'topic'}
            for k, v in stats['mcap'][1].items()
        }
