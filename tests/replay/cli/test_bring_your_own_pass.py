"""Log to report in two commands on a pass marmotte's simulator did not write.

``tests/independent_pass.py`` writes a ROS 2 MCAP with its own orbit, Sun, field, Earth
rotation and noise: a ``gcrf_from_body`` star tracker, a scalar-first ``Float64MultiArray``
onboard estimate, a GNSS ``Odometry`` in ITRF and a planted gyro bias step. ``draft-mission``
then ``replay``, with no edit between them, must find the step within 5 s and reach a
smoothed attitude error under 0.01° RMS against the generator's truth (the star tracker's
3e-5 rad across its boresight, fused with the gyro, is a budget of ~0.002°).
"""

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from replay.ccsds.aem import read_aem
from replay.cli import main
from replay.prediction.attitude_provider import AemAttitude
from tests.independent_pass import write_independent_pass


@pytest.fixture(scope='module')
def drafted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('byop')
    log = tmp / 'pass.mcap'
    truth = write_independent_pass(log)
    mission = tmp / 'mission.toml'
    assert main(['draft-mission', str(log), '-o', str(mission), '--quiet']) == 0
    return log, mission, truth


def _replay(log: Path, mission: Path, out: Path) -> dict:
    assert main(['replay', str(log), '--config', str(mission), '-o', str(out), '--quiet']) == 0
    return json.loads((out / 'summary.json').read_text())


def _rms_error_deg(out: Path, truth: dict) -> float:
    aem = AemAttitude(read_aem(out / 'attitude.aem'))
    t = truth['t_ns'][100:-100:5]  # inside the AEM's span, every half second
    got = aem.attitude(t).body_from_gcrf_xyzw
    want = truth['body_from_gcrf_xyzw'][100:-100:5]
    dots = np.clip(np.abs(np.einsum('ij,ij->i', got, want)), 0, 1)
    return float(np.degrees(np.sqrt(np.mean((2 * np.arccos(dots)) ** 2))))


def test_the_draft_reads_the_log_right(drafted):
    _, mission, _ = drafted
    doc = tomllib.loads(mission.read_text())
    streams = doc['streams']
    assert (streams['star_tracker']['convention'], streams['star_tracker'].get('scalar', 'last')) == (
        'gcrf_from_body', 'last',
    )  # fmt: skip
    assert (streams['onboard']['convention'], streams['onboard']['scalar']) == ('body_from_gcrf', 'first')
    assert doc['orbit'] == {'stream': 'gnss', 'frame': 'itrf'}
    assert doc['filter']['gyro'] == 'gyro' and doc['compare'] == {'onboard': 'onboard'}
    tracker = doc['filter']['sensors']['star_tracker']
    # the noise the generator drew, from the data alone: 3e-5 across, 2e-4 about (0, -0.6, 0.8)
    assert tracker['sigma'] == pytest.approx(3e-5, rel=0.25)
    assert tracker['roll_sigma'] == pytest.approx(2e-4, rel=0.25)
    assert abs(np.dot(tracker['boresight'], [0.0, -0.6, 0.8])) > np.cos(np.radians(5))
    assert doc['filter']['gyro_noise'] == pytest.approx(3e-5, rel=0.1)
    assert doc['prediction']['law'] in ('lvlh', 'nadir')
    # a comment above every key
    lines = mission.read_text().splitlines()
    for i, line in enumerate(lines):
        if re.match(r'^[a-z_]+ = ', line):
            assert lines[i - 1].startswith('# '), line


def test_draft_then_replay_finds_the_step_and_the_attitude(drafted, tmp_path):
    log, mission, truth = drafted
    doc = _replay(log, mission, tmp_path / 'out')
    steps = [e for e in doc['events'] if e['kind'] == 'bias_step']
    assert steps, [e['kind'] for e in doc['events']]
    assert min(abs(e['start_ns'] - truth['bias_step_ns']) for e in steps) <= 5e9
    rms = _rms_error_deg(tmp_path / 'out', truth)
    print(f'\nindependent pass, drafted mission: smoothed error against truth RMS {rms:.4f} deg')
    assert rms < 0.01
    for name in ('star_tracker', 'onboard'):
        conv = doc['conventions'][name]
        assert conv['detection']['decided'] and not conv['contradicted']
        assert len(conv['detection']['evidence']) >= 2


def test_auto_picks_both_conventions_with_its_evidence(drafted, tmp_path):
    log, mission, _ = drafted
    text = re.sub(r'^(convention|scalar) = .*$', '', mission.read_text(), flags=re.M)
    auto = tmp_path / 'auto.toml'
    auto.write_text(text)
    doc = _replay(log, auto, tmp_path / 'out')
    got = {n: (c['direction'], c['scalar'], c['source']) for n, c in doc['conventions'].items()}
    assert got == {
        'star_tracker': ('gcrf_from_body', 'last', 'detected'),
        'onboard': ('body_from_gcrf', 'first', 'detected'),
    }


def test_conventions_declared_wrong_raise_the_warning(drafted, tmp_path):
    log, mission, _ = drafted
    text = mission.read_text()
    text = text.replace('convention = "gcrf_from_body"', 'convention = "body_from_gcrf"', 1)
    text = text.replace('scalar = "first"', 'scalar = "last"')
    wrong = tmp_path / 'wrong.toml'
    wrong.write_text(text)
    doc = _replay(log, wrong, tmp_path / 'out')
    flagged = {s for e in doc['events'] if e['kind'] == 'convention_mismatch' for s in e['channels']}
    assert len(flagged) == 2, flagged
