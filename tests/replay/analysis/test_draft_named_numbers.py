"""``draft-mission`` on a parameter table named as mission control systems name parameters.

The table is the leo pass's streams exported here with pyarrow under names of the kind a
mission database uses (``AOCS_GYRO_RATE_X`` in deg/s with a unit column, ``STR_Q_ECI2BODY_W``,
``MAG_FIELD_Y`` in nT without a unit), each axis sampled a few µs apart: the draft must find
the gyro, its unit, the star tracker's reading, the pairing tolerance, and replay to the truth.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from ingest.mission import load_mission, read_mission_pass
from replay.analysis.mission_draft import draft_mission
from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.simulation.pass_writer import write_pass

pytestmark = pytest.mark.slow

#: stream of the leo mission → (parameter stem, axis names, scale, unit column)
EXPORT = {
    'gyro': ('AOCS_GYRO_RATE_', 'XYZ', 180 / np.pi, 'deg/s'),
    'mag': ('MAG_FIELD_', 'XYZ', 1e9, None),
    'star_tracker': ('STR_Q_ECI2BODY_', 'XYZW', 1.0, None),
    'truth': ('TRUTH_Q_ECI2BODY_', 'XYZW', 1.0, None),
}


def _export(mcap, mission_path, out):
    recorded = read_mission_pass(mcap, load_mission(mission_path))
    t, names, values, units = [], [], [], []
    for stream, (stem, axes, scale, unit) in EXPORT.items():
        s = recorded[stream]
        for k, (axis, col) in enumerate(zip(axes, s.columns.values(), strict=True)):
            t.append(s.t_ns + 3_000 * k)  # each axis 3 µs after the previous, as exports are
            names += [stem + axis] * len(s)
            values.append(np.asarray(col, np.float64) * scale)
            units += [unit] * len(s)
    order = np.argsort(np.concatenate(t), kind='stable')
    table = pa.table(
        {
            'time': pa.array(np.concatenate(t)[order], pa.timestamp('ns', tz='UTC')),
            'parameter': pa.array(np.asarray(names, dtype=object)[order]),
            'engineering': pa.array(np.concatenate(values)[order]),
            'unit': pa.array(np.asarray(units, dtype=object)[order]),
        }
    )
    pq.write_table(table, out)
    return out


def test_a_drafted_mission_for_a_named_table_replays_to_the_truth(tmp_path):
    mcap, mission, _ = write_pass(
        'leo', tmp_path / 'leo.mcap', duration_s=1800.0, planted=(), seed=5
    )
    table = _export(mcap, mission, tmp_path / 'tm.parquet')
    draft = draft_mission(table)
    doc = tomllib.loads(draft.text)
    gyro = doc['streams'][doc['filter']['gyro']]
    assert gyro['topic'] == ['AOCS_GYRO_RATE_X', 'AOCS_GYRO_RATE_Y', 'AOCS_GYRO_RATE_Z']
    assert gyro['unit'] == 'deg/s' and 0 < gyro['pair_within_s'] < 1e-4
    tracker = doc['streams']['star_tracker']
    assert tracker['scalar'] == 'last' and tracker['convention'] == 'body_from_gcrf'
    assert doc['streams']['magnetometer']['unit'] == 'nT'
    assert doc['compare']['truth'] == 'truth'
    # the table has no orbit: the user adds the one the draft asks for (the pass's elements)
    leo = mission.read_text()
    orbit = leo[leo.index('[orbit.elements]') : leo.index('[filter]')]
    path = tmp_path / 'drafted.toml'
    path.write_text(draft.text + '\n' + orbit)
    res = run_replay(load_replay_inputs(table, path))
    err = res.comparisons['truth']
    rms = float(np.degrees(np.sqrt(np.mean(err.angle**2))))
    print(f'drafted table replay: truth RMS {rms:.4f}°, {100 * err.inside_3sigma:.2f} % inside 3σ')
    # the smoother's own covariance is the budget: the truth inside 3σ (chi-square, 3 dof: 97 %)
    assert err.inside_3sigma > 0.97


def test_an_error_in_the_first_draft_names_the_log_not_its_temporary_file(tmp_path, monkeypatch):
    """The first draft is a temporary file: a key it cannot settle is reported on the log."""
    from ingest.errors import MissionConfigError
    from replay.analysis import mission_draft

    mcap, _, _ = write_pass('leo', tmp_path / 'leo.mcap', duration_s=120.0, planted=(), seed=3)

    def undecided(log, doc, workdir):
        raise MissionConfigError(
            workdir / 'first-draft.toml', 'streams.star_tracker convention',
            'a declared convention (body_from_gcrf or gcrf_from_body)', "'auto'",
        )  # fmt: skip

    monkeypatch.setattr(mission_draft, '_load_first', undecided)
    with pytest.raises(MissionConfigError) as err:
        draft_mission(mcap)
    assert str(err.value).startswith('leo.mcap: the draft mission key streams.star_tracker')
    assert 'first-draft' not in str(err.value) and err.value.path == mcap
