"""The replay's filter recovers at the star tracker's return after an outage hid a gyro bias step."""

from __future__ import annotations

import numpy as np
import pytest

from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.outputs.replay_outputs import summary
from replay.simulation.pass_simulation import LeoScenario
from replay.simulation.pass_writer import write_scenario


@pytest.fixture(scope='module')
def replayed(tmp_path_factory):
    d = tmp_path_factory.mktemp('reinit')
    sc = LeoScenario(
        duration_s=900.0,
        sensors=('gyro', 'star_tracker'),
        planted=('star_tracker_dropout', 'bias_step'),
        star_dropout_s=(300.0, 420.0),
        bias_step_s=320.0,  # unseen: 1.8e-4 rad/s for 100 s turn into about 1°
        reinit_after_s=60.0,
    )
    path, mission, truth = write_scenario(sc, d / 'gap.mcap')
    return run_replay(load_replay_inputs(path, mission)), truth, sc


def test_the_filter_recovers_at_the_first_reading_after_the_outage(replayed, capsys):
    res, truth, sc = replayed
    t0 = res.fi.t_ns[0]
    events = [e for e in res.events if e.kind == 'filter_reinitialized']
    assert len(events) == 1
    (event,) = events
    back = truth.anomalies['star_tracker_dropout']['end_ns']
    assert 0 <= event.start_ns - back <= 0.5e9  # the tracker's first reading after it
    assert event.channels == ('/star_tracker',)
    # the drift is the step's, integrated over the 100 s it went unseen
    unseen = (back - truth.anomalies['bias_step']['t_ns']) * 1e-9
    expected = np.degrees(np.linalg.norm(sc.bias_step) * unseen)
    assert event.values['jump_deg'] == pytest.approx(expected, rel=0.1)
    # recovered, not restarted: the gap was filtered again and the reading was a measurement
    assert event.values['restarted'] is False
    doc = summary(res)
    assert doc['sensors']['star_tracker']['used_to_reinitialize'] == 0
    assert doc['sensors']['star_tracker']['rejected_gate'] == 0
    cmp = res.comparisons['truth']
    with capsys.disabled():
        print(
            f'\nrecovered {(event.start_ns - t0) * 1e-9:.1f} s after the start '
            f'(outage end {(back - t0) * 1e-9:.1f} s), drift {event.values["jump_deg"]:.3f}° '
            f'(expected {expected:.3f}°); truth inside the 3σ ellipsoid {cmp.inside_3sigma * 100:.2f} %'
        )
    assert cmp.inside_3sigma > 0.99
