"""The main job on the simulated rendezvous scenario: the plan, its mis-executed impulse, and
the chaser's attitude, through every log format.

The relative navigation is a custom message (``marmotte_msgs/msg/RelativeNavigation``) whose
definition the simulator embeds in the log; the replay reads it like any other.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.outputs.replay_outputs import summary, write_outputs
from replay.simulation.pass_writer import write_pass
from replay.simulation.rendezvous_scenario import RendezvousScenario
from tests.replay.analysis.scenario_checks import (
    assert_inside_3sigma,
    assert_planted_events_within_one_second,
)

pytestmark = pytest.mark.slow

SCHEMA = Path(__file__).resolve().parents[3] / 'docs' / 'summary.schema.json'


@pytest.fixture(scope='module')
def planted(tmp_path_factory):
    d = tmp_path_factory.mktemp('rendezvous')
    path, mission, truth = write_pass(
        'rendezvous', d / 'rv.mcap', planted=RendezvousScenario.anomalies
    )
    res = run_replay(load_replay_inputs(path, mission))
    return res, truth, write_outputs(res, d / 'out')


@pytest.fixture(scope='module')
def clean(tmp_path_factory):
    d = tmp_path_factory.mktemp('rendezvous_clean')
    path, mission, _ = write_pass('rendezvous', d / 'rv.mcap', planted=())
    return run_replay(load_replay_inputs(path, mission))


def test_every_planted_anomaly_is_an_event_within_one_second(planted, capsys):
    res, truth, _ = planted
    where = {
        'misexecuted_impulse': ('impulse_misexecuted', truth.anomalies['misexecuted_impulse']['t_ns']),
        'bias_step': ('bias_step', truth.anomalies['bias_step']['t_ns']),
        'star_tracker_dropout': ('sensor_dropout', truth.anomalies['star_tracker_dropout']['start_ns']),
    }  # fmt: skip
    assert_planted_events_within_one_second(res, where, capsys)
    # the under-burn is measured, not only flagged: 90 % of the planned Δv
    second = res.plan.executed[1]
    assert second.magnitude_ratio == pytest.approx(0.9, abs=0.009)
    assert second.direction_error_rad < np.radians(0.5)
    kinds = {e.kind for e in res.events}
    assert 'predicted_miss' in kinds  # an under-burn of 0.2 m/s misses the 40 m box


def test_clean_rendezvous_reports_no_event(clean):
    assert clean.events == []
    assert all(abs(ex.magnitude_ratio - 1) < 0.01 for ex in clean.plan.executed if ex.observed)


@pytest.mark.parametrize('which', ['planted', 'clean'])
def test_error_against_truth_inside_the_smoother_3sigma(which, planted, clean, capsys):
    res = planted[0] if which == 'planted' else clean
    assert_inside_3sigma(res, f'rendezvous {which}', capsys)


def test_summary_has_the_plan_and_validates(planted):
    jsonschema = pytest.importorskip('jsonschema')
    doc = json.loads(Path(planted[2]['summary']).read_text())
    jsonschema.validate(doc, json.loads(SCHEMA.read_text()))
    impulses = doc['plan']['impulses']
    assert [i['observed'] for i in impulses] == [True, True, False]
    assert impulses[1]['magnitude_ratio'] == pytest.approx(0.9, abs=0.009)
    page = Path(planted[2]['report']).read_text()
    assert '<h2>Plan</h2>' in page
    figures = json.loads(page.split('id="figures">', 1)[1].split('</script>', 1)[0])
    plan = next(f for f in figures if f['layout']['meta']['id'] == 'plan')
    assert 'flown − planned' in plan['layout']['title']['text']
    assert plan['layout']['yaxis']['title']['text'] == 'deviation (m)'


def test_plan_deviation_channel_in_replay_mcap(planted):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    res = planted[0]
    with open(planted[2]['mcap'], 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        got = [m for _, ch, _, m in reader.iter_decoded_messages(topics=['/plan/deviation'])]
    assert len(got) == res.plan.t_utc_ns.size
    np.testing.assert_allclose([m.x for m in got], res.plan.deviation_lvlh[:, 0], rtol=0, atol=0)


def test_mcap_ros1_and_ros2_bags_give_identical_statistics(tmp_path):
    stats = {}
    for fmt, name in (('mcap', 'p.mcap'), ('rosbag2', 'p2'), ('rosbag1', 'p1.bag')):
        path, mission, _ = write_pass('rendezvous', tmp_path / name, fmt=fmt, duration_s=1200.0)
        doc = summary(run_replay(load_replay_inputs(path, mission)))
        for s in doc['sensors'].values():
            s.pop('topic')
        stats[fmt] = (
            doc['comparisons'],
            doc['sensors'],
            doc['gyro_bias'],
            doc['events'],
            doc['plan']['impulses'],
        )
    assert stats['rosbag2'] == stats['mcap']
    assert stats['rosbag1'] == stats['mcap']
    assert any(e['kind'] == 'impulse_misexecuted' for e in stats['mcap'][3])
