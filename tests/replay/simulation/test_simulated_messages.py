"""The simulator's custom messages: embedded definitions, and values against closed forms.

Roll and pitch of an Earth sensor and the two angles of a sun sensor are recomputed from the
truth channel and the orbit with plain atan2, not with the sensor models that wrote them.
"""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader

from replay.analysis.pass_replay import load_replay_inputs
from replay.simulation.pass_writer import write_pass
from sensors.ephemerides import sun_position_gcrf
from sensors.quaternions import rotate_xyzw


def _truth_at(inputs, t):
    t_q, q = inputs.values('truth')
    k = np.searchsorted(t_q, t)
    assert np.array_equal(t_q[k], t)
    return q[k, :4]


def test_earth_sensor_roll_and_pitch(tmp_path):
    path, mission, _ = write_pass('leo', tmp_path / 'p.mcap', duration_s=600.0, planted=())
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    schema = next(s for s in summary.schemas.values() if s.name.endswith('EarthSensorAngles'))
    assert b'float64 roll' in schema.data and b'float64 pitch' in schema.data
    inputs = load_replay_inputs(path, mission)
    t, angles = inputs.values('earth')
    r, _ = inputs.orbit.state_gcrf(t)
    e = rotate_xyzw(_truth_at(inputs, t), -r / np.linalg.norm(r, axis=1, keepdims=True))
    roll, pitch = np.arctan2(-e[:, 1], e[:, 2]), np.arctan2(e[:, 0], e[:, 2])
    err = angles[:, :2] - np.column_stack([roll, pitch])
    sigma = next(s.sigma for s in inputs.sensors if s.name == 'earth')
    assert np.abs(err.mean(axis=0)).max() < 4 * sigma / np.sqrt(t.size)
    assert err.std(axis=0) == pytest.approx([sigma, sigma], rel=0.1)


@pytest.mark.slow
def test_sun_sensor_dihedral_angles(tmp_path):
    path, mission, _ = write_pass('hipparcos', tmp_path / 'h.mcap', duration_s=900.0, planted=())
    inputs = load_replay_inputs(path, mission)
    t, angles = inputs.values('sun')
    r, _ = inputs.orbit.state_gcrf(t)
    s = rotate_xyzw(_truth_at(inputs, t), sun_position_gcrf(t) - r)
    alpha, beta = np.arctan2(-s[:, 1], s[:, 2]), np.arctan2(s[:, 0], s[:, 2])
    err = angles[:, :2] - np.column_stack([alpha, beta])
    sigma = next(x.sigma for x in inputs.sensors if x.name == 'sun')
    assert err.std(axis=0) == pytest.approx([sigma, sigma], rel=0.1)
    assert next(x for x in inputs.sensors if x.name == 'sun').kind == 'dihedral_pair'
