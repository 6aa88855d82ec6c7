"""Attitude streams read as declared or as detected, on the replay's own scenarios.

(The detection itself is shown on motions generated apart from the simulator in
``tests/reconstruct/test_attitude_conventions.py``.)
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from reconstruct.attitude_conventions import detect_convention
from replay.analysis.attitude_streams import direction_witness
from replay.analysis.pass_replay import load_replay_inputs, run_replay, vector_readings
from replay.analysis.replay_types import sorted_values
from replay.simulation.pass_simulation import LeoScenario
from replay.simulation.pass_writer import write_pass, write_scenario
from tests.reconstruct.test_attitude_conventions import READINGS, written_as

ATTITUDE = ('star_tracker', 'onboard', 'truth')


@pytest.fixture(scope='module')
def scenarios(tmp_path_factory):
    d = tmp_path_factory.mktemp('scenarios')
    out = {}
    for name in ('leo', 'hipparcos', 'rendezvous'):
        path, mission, _ = write_pass(name, d / f'{name}.mcap', planted=(), duration_s=2400.0)
        out[name] = load_replay_inputs(path, mission)
    return out


@pytest.mark.parametrize('scenario', ['leo', 'hipparcos', 'rendezvous'])
def test_every_attitude_stream_of_every_scenario_in_every_reading(scenarios, scenario):
    inputs = scenarios[scenario]
    t_g, w_g = inputs.values(inputs.gyro)
    witness = direction_witness(list(vector_readings(inputs)))
    streams = [s for s in ATTITUDE if s in inputs.recorded]
    assert 'star_tracker' in streams and 'truth' in streams
    for name in streams:
        t, q = sorted_values(inputs.recorded[name])  # as the simulator wrote it: body_from_gcrf
        assert inputs.conventions[name].direction == 'body_from_gcrf'
        for scalar, direction in READINGS:
            rows = written_as(q[:, :4], scalar, direction)
            d = detect_convention(t_g, w_g, t, rows)
            if not d.decided:  # a spin about an axis fixed in body and GCRF: ask the sensors
                d = witness(t, rows, d)
            assert d.decided and (d.scalar, d.direction) == (scalar, direction), (name, d.reason)


@pytest.fixture(scope='module')
def ros_pass(tmp_path_factory):
    """The leo pass with its attitude topics written as ROS does: gcrf_from_body in "gcrf"."""
    d = tmp_path_factory.mktemp('ros')
    sc = LeoScenario(attitude_reading='ros', planted=('bias_step',))
    path, mission, truth = write_scenario(sc, d / 'ros.mcap')
    return path, mission, truth


def test_a_ros_reading_pass_is_read_right_without_a_declaration(ros_pass):
    path, mission, truth = ros_pass
    res = run_replay(load_replay_inputs(path, mission))
    for name in ATTITUDE:
        conv = res.inputs.conventions[name]
        assert (conv.direction, conv.scalar, conv.source) == ('gcrf_from_body', 'last', 'detected')
        # nadir pointing turns about an axis fixed in body and GCRF: both directions explain
        # the increments, the conjugate only with a gyro bias of the orbital rate's size
        assert conv.detection.decided, conv.detection.reason
    err = np.degrees(res.comparisons['truth'].angle)
    assert np.sqrt(np.mean(err**2)) < 0.01
    planted = truth.anomalies['bias_step']['t_ns']
    steps = [e for e in res.events if e.kind == 'bias_step']
    assert steps and abs(steps[0].start_ns - planted) < 5e9
    assert not [e for e in res.events if e.kind == 'convention_mismatch']


def test_a_wrong_declaration_is_kept_and_raises_the_warning(ros_pass, tmp_path):
    path, mission, _ = ros_pass
    text = mission.read_text()
    text = re.sub(r'(\[streams\.onboard\]\n)', r'\1convention = "body_from_gcrf"\n', text)
    wrong = tmp_path / 'wrong.mission.toml'
    wrong.write_text(text)
    inputs = load_replay_inputs(path, wrong)
    conv = inputs.conventions['onboard']
    assert (conv.direction, conv.source, conv.contradicted) == ('body_from_gcrf', 'declared', True)
    res = run_replay(inputs)
    (event,) = [e for e in res.events if e.kind == 'convention_mismatch']
    assert event.severity.name == 'WARNING' and 'gcrf_from_body' in event.message
