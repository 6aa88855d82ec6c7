"""The leo pass written as CCSDS space packets, and as a long-form parameter table, replays as
its MCAP does.

The packets are laid out by ``tests/ingest/packet_builder.py`` (struct, from the standard; its
own TAI − UTC), with the streams' SI values as float64 and a CDS time code with picoseconds;
the table is written here with pyarrow, one row per value (``time, parameter, engineering``).
Every time and value is carried exactly, so the replays must agree to rounding.
"""

from __future__ import annotations

import re

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from ingest.mission import load_mission, read_mission_pass
from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.simulation.pass_writer import write_pass
from tests.ingest.packet_builder import streams_as_packets

pytestmark = pytest.mark.slow


def _streams(mcap, mission_path):
    recorded = read_mission_pass(mcap, load_mission(mission_path))
    streams = {}
    for name, s in recorded.streams.items():
        names = list(s.columns)
        rows = np.column_stack([np.asarray(s.columns[c], np.float64) for c in names])
        streams[name] = (s.t_ns, names, rows)
    return streams


def _as_packets(mcap, mission_path, out_dir):
    streams = {
        k: (t.tolist(), n, r.tolist()) for k, (t, n, r) in _streams(mcap, mission_path).items()
    }
    data, layout = streams_as_packets(streams)
    (out_dir / 'pass.bin').write_bytes(data)
    (out_dir / 'pass.layout.toml').write_text(layout)
    text = mission_path.read_text()
    # each stream now comes from the APID named after it; its fields keep their names
    for name in streams:
        text = re.sub(rf'(\[streams\.{name}\]\ntopic = )"[^"]*"', rf'\1"{name}"', text)
    text = text.replace('[streams.gyro]', '[log]\nlayout = "pass.layout.toml"\n\n[streams.gyro]', 1)
    (out_dir / 'pass.mission.toml').write_text(text)
    return out_dir / 'pass.bin', out_dir / 'pass.mission.toml'


def _same_replay(mcap, mission, other, other_mission, fmt):
    """The two passes replay to the same smoothed attitude (to 1e-9 rad) and the same events."""
    a = run_replay(load_replay_inputs(mcap, mission))
    b = run_replay(load_replay_inputs(other, other_mission))
    assert b.inputs.recorded.format == fmt
    assert np.array_equal(a.smoothed.t_ns, b.smoothed.t_ns)
    angle = (Rotation.from_quat(a.smoothed.q).inv() * Rotation.from_quat(b.smoothed.q)).magnitude()
    print(f'{fmt}: largest attitude difference {angle.max():.3e} rad')
    assert angle.max() <= 1e-9
    events = [(e.kind, e.start_ns, e.end_ns, e.message) for e in a.events]
    assert events == [(e.kind, e.start_ns, e.end_ns, e.message) for e in b.events]
    assert any(e.kind == 'bias_step' for e in b.events)


def test_the_leo_pass_as_packets_replays_to_the_same_attitude_and_events(tmp_path):
    mcap, mission, _ = write_pass('leo', tmp_path / 'leo.mcap', duration_s=2700.0, seed=3)
    _same_replay(mcap, mission, *_as_packets(mcap, mission, tmp_path), 'ccsds')


def _as_table(mcap, mission_path, out_dir):
    streams = _streams(mcap, mission_path)
    times, names, values = [], [], []
    for stream, (t, cols, rows) in streams.items():
        for j, c in enumerate(cols):
            times.append(t)
            names += [f'{stream}.{c}'] * t.shape[0]
            values.append(rows[:, j])
    t = np.concatenate(times)
    order = np.argsort(t, kind='stable')
    table = pa.table(
        {
            'time': pa.array(t[order], pa.timestamp('ns', tz='UTC')),
            'parameter': pa.array(np.asarray(names, dtype=object)[order]),
            'engineering': pa.array(np.concatenate(values)[order]),
        }
    )
    pq.write_table(table, out_dir / 'pass.parquet')
    text = mission_path.read_text()
    for name, (_, cols, _) in streams.items():
        topics = ', '.join(f'"{name}.{c}"' for c in cols)
        text = re.sub(
            rf'(\[streams\.{name}\]\ntopic = )"[^"]*"\nfield = [^\n]*\n',
            rf'\1[{topics}]\nfield = "value"\n' + ('scalar = "last"\n' if len(cols) == 4 else ''),
            text,
        )
    (out_dir / 'table.mission.toml').write_text(text)
    return out_dir / 'pass.parquet', out_dir / 'table.mission.toml'


def test_the_leo_pass_as_a_long_table_replays_to_the_same_attitude_and_events(tmp_path):
    mcap, mission, _ = write_pass('leo', tmp_path / 'leo.mcap', duration_s=2700.0, seed=3)
    _same_replay(mcap, mission, *_as_table(mcap, mission, tmp_path), 'table')
