"""The onboard mode channel against a timeline's modes, on channels written here by hand.

The flown channels are step functions built in the tests (and, end to end, a ROS 2
``std_msgs/String`` channel serialized here with ``struct`` and added to a pass with the
``mcap`` library), not by the simulator: what is late, missing or unplanned is known by
construction.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from ingest.errors import MissionConfigError
from ingest.stream import Stream, StreamSource
from replay.analysis.mode_comparison import (
    ModeRun,
    flown_runs,
    mode_labels,
    mode_transitions,
    planned_runs,
    unplanned_runs,
)
from replay.prediction.attitude_laws import InertialLaw
from replay.prediction.attitude_timeline import AttitudeTimeline, Leg, SlewRule

S = 1_000_000_000
T0 = 1_782_021_600 * S
M = Path('mission.toml')


def _timeline(slew_mode=None) -> AttitudeTimeline:
    """NADIR at 0, STARE at 600 s (a 20° slew), NADIR at 1200 s: inertial legs, eigenaxis slews."""
    from scipy.spatial.transform import Rotation

    a, b = Rotation.identity(), Rotation.from_rotvec(np.radians([20.0, 0.0, 0.0]))
    legs = [
        Leg('nadir', T0, InertialLaw(a), 'NADIR'),
        Leg('stare', T0 + 600 * S, InertialLaw(b), 'STARE'),
        Leg('back', T0 + 1200 * S, InertialLaw(a), 'NADIR'),
    ]
    return AttitudeTimeline(
        legs, SlewRule('eigenaxis', np.radians(0.5), np.radians(0.05), None, slew_mode)
    )


def _stream(t_s, values, name='mode') -> Stream:
    t = T0 + np.round(np.asarray(t_s) * S).astype(np.int64)
    src = StreamSource(Path('x.mcap'), 'mcap', '/aocs/mode', 'std_msgs/msg/UInt8', 'cdr')
    return Stream.from_columns(name, t, {'data': np.asarray(values)}, src)


def _steps(spans, rate_hz=1.0):
    """A channel sampled at ``rate_hz`` from (mode, start s, end s) spans."""
    t = np.arange(spans[0][1], spans[-1][2], 1.0 / rate_hz)
    v = np.empty(t.size, dtype=object)
    for mode, a, b in spans:
        v[(t >= a) & (t < b)] = mode
    return t, v


def _compare(spans, slew_mode=None, late_s=5.0):
    tl = _timeline(slew_mode)
    t, v = _steps(spans)
    tt, labels = mode_labels(_stream(t, v.astype(str)), {}, M)
    planned = planned_runs(tl, int(tt[-1]))
    flown, res = flown_runs(tt, labels)
    late = round(late_s * S)
    return mode_transitions(planned, flown, res, late), unplanned_runs(planned, flown, late)


def test_codes_become_names_and_bad_codes_are_refused():
    _t, labels = mode_labels(
        _stream([0, 1, 2, 3], [1.0, 1.0, 2.0, 7.0]), {'NADIR': 1, 'STARE': 2}, M
    )
    assert labels.tolist() == ['NADIR', 'NADIR', 'STARE', '7']  # an unnamed code stays a number
    assert mode_labels(_stream([0, 1], np.array([' SAFE ', 'NADIR'])), {}, M)[1].tolist() == [
        'SAFE',
        'NADIR',
    ]
    with pytest.raises(MissionConfigError, match=r'integer mode codes.*1\.5 at sample 1'):
        mode_labels(_stream([0, 1], [1.0, 1.5]), {}, M)


def test_planned_runs_merge_equal_modes_and_give_slews_their_mode():
    tl = _timeline()
    runs = planned_runs(tl, T0 + 1800 * S)
    assert [(r.mode, (r.start_ns - T0) // S) for r in runs] == [
        ('NADIR', 0),
        ('STARE', 600),
        ('NADIR', 1200),
    ]
    slews = planned_runs(_timeline('SLEW'), T0 + 1800 * S)
    assert [r.mode for r in slews] == ['NADIR', 'SLEW', 'STARE', 'SLEW', 'NADIR']
    # the slew's planned span is the eigenaxis profile's: 20° at 0.5°/s, 0.05°/s² is 50 s
    assert (slews[2].start_ns - slews[1].start_ns) * 1e-9 == pytest.approx(50.0, abs=1e-3)


def test_on_time_late_and_early_changes():
    rows, extra = _compare([('NADIR', 0, 603), ('STARE', 603, 1170), ('NADIR', 1170, 1800)])
    assert [(r['mode'], r['status'], r['delay_s']) for r in rows] == [
        ('STARE', 'on time', 3.0),
        ('NADIR', 'early', -30.0),
    ]
    assert extra == []
    rows, _ = _compare([('NADIR', 0, 630), ('STARE', 630, 1230), ('NADIR', 1230, 1800)])
    # the late STARE does not stand for the NADIR change after it: searched from 630 s on
    assert [(r['status'], r['delay_s']) for r in rows] == [('late', 30.0), ('late', 30.0)]


def test_a_mode_never_reached_is_missing_and_the_next_already_flown():
    rows, extra = _compare([('NADIR', 0, 1800)])
    assert [(r['mode'], r['status']) for r in rows] == [('STARE', 'missing'), ('NADIR', 'already')]
    assert extra == []


def test_a_safe_mode_entry_is_unplanned_however_short():
    rows, extra = _compare(
        [
            ('NADIR', 0, 600),
            ('STARE', 600, 900),
            ('SAFE', 900, 903),
            ('STARE', 903, 1200),
            ('NADIR', 1200, 1800),
        ]
    )
    assert [(r.mode, (r.start_ns - T0) / S, (r.end_ns - r.start_ns) / S) for r in extra] == [
        ('SAFE', 900.0, 3.0)
    ]
    assert all(r['status'] == 'on time' for r in rows)


def test_a_late_change_within_its_sampling_is_not_late():
    # a 1 Hz channel that changes 5.6 s after the plan: the threshold (5 s) + one sample (1 s)
    rows, _ = _compare([('NADIR', 0, 605.6), ('STARE', 605.6, 1200), ('NADIR', 1200, 1800)])
    assert rows[0]['status'] == 'on time' and rows[0]['resolution_s'] == 1.0
    rows, _ = _compare([('NADIR', 0, 607), ('STARE', 607, 1200), ('NADIR', 1200, 1800)])
    assert rows[0]['status'] == 'late'


def test_unplanned_runs_ignore_legs_without_a_mode():
    planned = [ModeRun('NADIR', 0, 100), ModeRun(None, 100, 200)]
    assert unplanned_runs(planned, [ModeRun('SAFE', 150, 160)], 5) == []
    assert unplanned_runs(planned, [ModeRun('SAFE', 50, 60)], 5) == [ModeRun('SAFE', 50, 60)]


def _cdr_string(text: str) -> bytes:
    """A ``std_msgs/msg/String`` in CDR (little endian): header, length with the NUL, bytes."""
    raw = text.encode() + b'\0'
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(raw)) + raw


def _with_text_modes(src: Path, dst: Path, spans) -> None:
    """``src`` with a ``/aocs/mode_text`` String channel at 2 Hz from (mode, start s, end s)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with src.open('rb') as fin, dst.open('wb') as fout:
        reader = make_reader(fin)
        writer = Writer(fout)
        writer.start('ros2', 'test')
        ids: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages():
            if channel.id not in ids:
                sid = writer.register_schema(schema.name, schema.encoding, schema.data)
                ids[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, sid
                )
            writer.add_message(
                ids[channel.id], message.log_time, message.data, message.publish_time
            )
        sid = writer.register_schema('std_msgs/msg/String', 'ros2msg', b'string data')
        cid = writer.register_channel('/aocs/mode_text', 'cdr', sid)
        t, v = _steps(spans, rate_hz=2.0)
        for ts, mode in zip(t, v, strict=True):
            ns = T0 + round(ts * S)
            writer.add_message(cid, ns, _cdr_string(mode), ns)
        writer.finish()


def _flown_on_plan(tmp_path, seed: int):
    """A 30-minute pass flying the three-leg plan on time: (pass, mission, stare attitude)."""
    import dataclasses

    from replay.simulation.pass_simulation import LeoScenario
    from replay.simulation.pass_writer import write_scenario
    from tests.replay.analysis.test_attitude_timeline_plan import _three_legs

    base = LeoScenario(duration_s=1800.0, planted=(), seed=seed)
    flown, stare = _three_legs(base.orbit(), base.t0_ns, 0.0)
    mcap, mission, _ = write_scenario(dataclasses.replace(base, flown=flown), tmp_path / 'sim.mcap')
    return mcap, mission, stare


@pytest.mark.slow
def test_the_replay_reads_a_text_mode_channel_and_reports_a_safe_entry(tmp_path):
    """A pass flown on plan, its text mode channel in SAFE for 4 s and in STARE 12 s late."""
    import json

    from replay.outputs.replay_outputs import summary, write_outputs
    from tests.replay.analysis.test_attitude_timeline_plan import _replay_against_the_plan

    mcap, mission, stare = _flown_on_plan(tmp_path, 5)
    spans = [
        ('NADIR', 0, 612),
        ('STARE', 612, 1000),
        ('SAFE', 1000, 1004),
        ('STARE', 1004, 1200),
        ('NADIR', 1200, 1800),
    ]
    _with_text_modes(mcap, tmp_path / 'flown.mcap', spans)
    text = mission.read_text().replace('mode = "aocs_mode"', 'mode = "mode_text"')
    text += '\n[streams.mode_text]\ntopic = "/aocs/mode_text"\nfield = "data"\ntime_basis = "log"\n'
    (tmp_path / 'flown.mission.toml').write_text(text)
    res = _replay_against_the_plan(
        tmp_path, tmp_path / 'flown.mcap', tmp_path / 'flown.mission.toml', stare
    )
    kinds = {e.kind: e for e in res.events if e.kind.startswith('mode_')}
    assert set(kinds) == {'mode_late', 'mode_unplanned'}
    assert kinds['mode_late'].values['delay_s'] == pytest.approx(12.0, abs=0.5)
    assert kinds['mode_unplanned'].values['mode'] == 'SAFE'
    assert kinds['mode_unplanned'].values['duration_s'] == pytest.approx(4.0, abs=0.5)
    doc = summary(res)
    assert [r['status'] for r in doc['modes']['transitions']] == ['late', 'on time']
    out = tmp_path / 'out'
    write_outputs(res, out)
    page = (out / 'report.html').read_text()
    assert 'Onboard mode (mode_text) against the timeline' in page and 'unplanned, 4.0 s' in page
    schema = json.loads((Path(__file__).parents[3] / 'docs' / 'summary.schema.json').read_text())
    jsonschema = pytest.importorskip('jsonschema')
    jsonschema.validate(json.loads((out / 'summary.json').read_text()), schema)


@pytest.mark.slow
def test_undeclared_codes_are_a_convention_mismatch_not_missing_modes(tmp_path):
    """The simulator's integer channel without its ``mode_codes``: flagged once, no mode events."""
    from tests.replay.analysis.test_attitude_timeline_plan import _replay_against_the_plan

    mcap, mission, stare = _flown_on_plan(tmp_path, 6)
    mission.write_text(
        '\n'.join(ln for ln in mission.read_text().splitlines() if not ln.startswith('mode_codes'))
    )
    res = _replay_against_the_plan(tmp_path, mcap, mission, stare)
    assert not [e for e in res.events if e.kind.startswith('mode_')]
    (mismatch,) = [e for e in res.events if e.kind == 'convention_mismatch']
    assert 'NADIR, STARE' in mismatch.message and 'values are 1, 2' in mismatch.message


def test_a_mode_channel_without_a_timeline_is_refused_before_any_work(tmp_path):
    """``[compare] mode`` with a law, not a timeline: the error names the file and the key."""
    from replay.analysis.pass_replay import load_replay_inputs
    from replay.simulation.pass_simulation import LeoScenario
    from replay.simulation.pass_writer import write_scenario

    mcap, mission, _ = write_scenario(LeoScenario(duration_s=60.0, planted=()), tmp_path / 'p.mcap')
    text = mission.read_text().replace('truth = "truth"\n', 'truth = "truth"\nmode = "truth"\n', 1)
    mission.write_text(text)
    with pytest.raises(
        MissionConfigError,
        match=r'p\.mission\.toml: \[compare\] mode: expected a \[prediction\] timeline',
    ):
        load_replay_inputs(mcap, mission)
