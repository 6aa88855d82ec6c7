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
import warnings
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
    assert (streams['onboard']['convention'], streams['onboard']['scalar']) == (
        'body_from_gcrf',
        'first',
    )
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
    # the filter led off by the wrong convention keeps a positive covariance: an asymmetry
    # left by the update's rounding once grew here into negative variances (sqrt warnings)
    with warnings.catch_warnings():
        warnings.simplefilter('error', RuntimeWarning)
        doc = _replay(log, wrong, tmp_path / 'out')
    flagged = {
        s for e in doc['events'] if e['kind'] == 'convention_mismatch' for s in e['channels']
    }
    assert len(flagged) == 2, flagged


def test_a_tracker_in_its_own_frame_takes_its_mounting_from_tf_static(tmp_path):
    """The same pass with the tracker reporting the attitude of a rotated ``st_link``,
    published once on ``/tf_static``: the draft names the frame, the mission states no
    mounting, the replay reaches the same accuracy."""
    from tests.independent_pass import IndependentPass

    log = tmp_path / 'tf.mcap'
    truth = write_independent_pass(log, IndependentPass(tracker_frame='st_link'))
    mission = tmp_path / 'tf.toml'
    assert main(['draft-mission', str(log), '-o', str(mission), '--quiet']) == 0
    doc = tomllib.loads(mission.read_text())
    assert doc['streams']['star_tracker']['frame'] == 'st_link'
    summary = _replay(log, mission, tmp_path / 'out')
    assert summary['mountings']['star_tracker']['frame'] == 'st_link'
    assert summary['conventions']['star_tracker']['sensor_frame'] == 'st_link'
    rms = _rms_error_deg(tmp_path / 'out', truth)
    print(f'\nindependent pass, tracker in st_link: smoothed error against truth RMS {rms:.4f} deg')
    assert rms < 0.01


def test_a_frame_the_tree_does_not_know_is_named(drafted, tmp_path, capsys):
    from tests.independent_pass import IndependentPass

    log = tmp_path / 'tf.mcap'
    write_independent_pass(log, IndependentPass(tracker_frame='st_link', duration_s=300.0))
    mission = tmp_path / 'tf.toml'
    assert main(['draft-mission', str(log), '-o', str(mission), '--quiet']) == 0
    mission.write_text(mission.read_text().replace('frame = "st_link"', 'frame = "st_lnk"'))
    assert main(['replay', str(log), '--config', str(mission), '-o', str(tmp_path / 'o')]) == 1
    err = capsys.readouterr().err
    assert '[streams.star_tracker] frame' in err and "'st_lnk'" in err and 'st_link' in err


def test_inspect_conventions_on_the_log_alone(drafted, capsys):
    log, _, _ = drafted
    assert main(['inspect', str(log), '--conventions', '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    got = {v['topic']: (v['direction'], v['scalar']) for v in doc.values()}
    assert got == {
        '/star_tracker': ('gcrf_from_body', 'last'),
        '/attitude_estimate': ('body_from_gcrf', 'first'),
    }
    assert main(['inspect', str(log), '--conventions']) == 0
    text = capsys.readouterr().out
    assert 'rate scatter' in text and '/attitude_estimate: body_from_gcrf, scalar first' in text


def test_an_orbit_that_does_not_cover_the_pass_names_the_key_and_the_epoch(
    drafted, tmp_path, capsys
):
    log, mission, _ = drafted
    short = tmp_path / 'short.toml'
    # the GNSS ends at 2399 s, the gyro at 2399.9 s: without extrapolation, uncovered
    short.write_text(
        mission.read_text().replace('frame = "itrf"', 'frame = "itrf"\nextrapolate_s = 0.0')
    )
    assert main(['replay', str(log), '--config', str(short), '-o', str(tmp_path / 'o')]) == 1
    err = capsys.readouterr().err
    assert (
        'short.toml: [orbit] stream' in err
        and 'first uncovered epoch 2025-03-10T10:39:59.100Z' in err
    )
    # with its 60 s default the same stream covers the pass
    assert (
        main(['replay', str(log), '--config', str(mission), '-o', str(tmp_path / 'o2'), '--quiet'])
        == 0
    )


def test_a_gnss_outage_is_an_expected_outage_not_an_error(tmp_path):
    """Five minutes without a GNSS fix (longer than max_gap_s = 120 s): the sun sensor and
    magnetometer have no reference there and are not used; the tracker and gyro carry on."""
    from tests.independent_pass import IndependentPass

    log = tmp_path / 'gap.mcap'
    truth = write_independent_pass(log, IndependentPass(gnss_gap_s=(600.0, 900.0)))
    mission = tmp_path / 'gap.toml'
    assert main(['draft-mission', str(log), '-o', str(mission), '--quiet']) == 0
    doc = _replay(log, mission, tmp_path / 'out')
    gaps = [o for o in doc['expected_outages'] if o['reason'] == 'no orbit']
    assert len(gaps) == 1 and gaps[0]['channel'] == 'gnss'
    assert 299.0 <= gaps[0]['duration_s'] <= 302.0
    # the prediction is compared where there is an orbit, not spoiled by the gap
    assert doc['comparisons']['prediction']['angle_deg']['rms'] is not None
    assert _rms_error_deg(tmp_path / 'out', truth) < 0.01
