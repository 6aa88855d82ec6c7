"""The leo pass with every anomaly planted, replayed once for the whole directory."""

from __future__ import annotations

import pytest

from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.outputs.replay_outputs import write_outputs
from replay.simulation.pass_simulation import ANOMALIES
from replay.simulation.pass_writer import write_pass


@pytest.fixture(scope='session')
def planted(tmp_path_factory):
    """(replay result, planted truth, written outputs) of the 90-minute leo pass."""
    d = tmp_path_factory.mktemp('leo')
    path, mission, truth = write_pass('leo', d / 'leo.mcap', planted=ANOMALIES)
    res = run_replay(load_replay_inputs(path, mission))
    return res, truth, write_outputs(res, d / 'out')
