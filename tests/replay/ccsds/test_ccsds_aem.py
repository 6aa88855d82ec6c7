"""AEM reading against the values Orekit's AemParserTest asserts, errors, round trips."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from replay.ccsds.aem import aem_from_attitude, read_aem, write_aem
from replay.ccsds.kvn import AdmError, format_epoch, parse_epoch
from replay.prediction.attitude_provider import AemAttitude
from sensors.timescales import utc_ns_from_iso
from tests.conftest import DATA

AEM = DATA / 'ccsds-adm-orekit' / 'aem'
EXAMPLES = sorted(p.name for p in AEM.iterdir() if not p.name.startswith(('AEM-', 'spurious')))


def _orekit_rotation(q0, q1, q2, q3):
    """Orekit's Rotation(q0, q1, q2, q3) is a frame transform: scipy's from_quat(...).inv()."""
    return Rotation.from_quat([q1, q2, q3, q0]).inv()


@pytest.mark.parametrize('name', EXAMPLES)
def test_every_example_parses_and_gives_attitudes(name):
    aem = read_aem(AEM / name)
    for seg in aem.segments:
        rot, omega = seg.attitude()
        assert len(rot) == seg.values.shape[0] > 0
        assert omega.shape == (len(rot), 3)


def test_aem01_mars_global_surveyor():
    aem = read_aem(AEM / 'AEMExample01.txt')
    assert aem.version == 1.0 and len(aem.segments) == 2
    assert aem.header['ORIGINATOR'] == 'NASA/JPL'
    s0, s1 = aem.segments
    assert s0.metadata['OBJECT_NAME'] == 'MARS GLOBAL SURVEYOR'
    assert (
        s0.metadata['INTERPOLATION_METHOD'] == 'HERMITE'
        and s0.metadata['INTERPOLATION_DEGREE'] == '7'
    )
    assert s0.comments[0].startswith('This file was produced by M.R. Somebody')
    assert s1.comments == ['This block begins after trajectory correction maneuver TCM-3.']
    # first record: 1996-11-28T21:29:07.2555 UTC, scalar-first (0.68427, 0.56748, 0.03146, 0.45689)
    assert s0.t_utc_ns[0] == utc_ns_from_iso('1996-11-28T21:29:07.2555')
    expected = [
        _orekit_rotation(0.68427, 0.56748, 0.03146, 0.45689),
        _orekit_rotation(0.74533, 0.42319, -0.45697, 0.23784),
        _orekit_rotation(0.45652, -0.84532, 0.26974, -0.06532),
    ]
    for k, exp in enumerate(expected):
        assert (s0.spacecraft_from_reference[k] * exp.inv()).magnitude() < 1e-5
    assert (
        s1.spacecraft_from_reference[0]
        * _orekit_rotation(0.72501, -0.64585, 0.018542, -0.23854).inv()
    ).magnitude() < 1e-5
    assert s0.reference_frame == 'EME2000' and s0.spacecraft_frame == 'SC_BODY_1'


def test_aem04_quaternion_derivative_rates_match_the_rotation_steps():
    s = read_aem(AEM / 'AEMExample04.txt').segments[0]
    assert s.values.shape == (13, 8) and s.data_comments == [
        'yaw steering on a 600km altitude orbit'
    ]
    rot, omega = s.attitude()
    dt = np.diff(s.t_ns) * 1e-9
    step = (rot[1:] * rot[:-1].inv()).magnitude()
    mean_rate = 0.5 * (np.linalg.norm(omega[1:], axis=1) + np.linalg.norm(omega[:-1], axis=1))
    assert np.max(np.abs(step - dt * mean_rate)) < 1.5e-6  # Orekit's own check and tolerance
    # and the rate vector agrees with the finite-difference rotation (body axes)
    fd = -(rot[1:] * rot[:-1].inv()).as_rotvec() / dt[:, None]
    assert np.max(np.abs(fd - 0.5 * (omega[1:] + omega[:-1]))) < 1e-5  # the file's 6 digits


def test_aem05_euler_angles_and_their_rates():
    s = read_aem(AEM / 'AEMExample05.txt').segments[0]
    rot, omega = s.attitude()
    angles = np.degrees(rot.inv().as_euler('ZXY'))[0]
    assert np.allclose(angles, [-26.78, 46.26, 144.10], atol=1e-2)
    # Orekit: the angles' derivatives are 0.10450, 0.03214, 0.02156 deg/s (in sequence order)
    h = 1e-3
    ahead = Rotation.from_euler(
        'ZXY', np.radians([-26.78, 46.26, 144.10]) + np.radians([0.1045, 0.03214, 0.02156]) * h
    ).inv()
    fd = -(ahead * rot.inv()).as_rotvec()[0] / h
    assert np.allclose(fd, omega[0], atol=1e-8)


@pytest.mark.parametrize('name', ['AEMExample06a.txt', 'AEMExample06b.txt'])
def test_aem06_spin_axis_of_the_last_record(name):
    s = read_aem(AEM / name).segments[0]
    z = s.spacecraft_from_reference[7].inv().apply([0.0, 0.0, 1.0])
    assert np.degrees(np.arctan2(z[1], z[0])) % 360 == pytest.approx(268.45119, abs=1e-5)
    assert np.degrees(np.arcsin(z[2])) == pytest.approx(68.317275, abs=1e-5)


def test_aem07_epochs_and_quaternions():
    s = read_aem(AEM / 'AEMExample07.txt').segments[0]
    t0 = utc_ns_from_iso('2002-12-18T12:00:00.331')
    assert np.array_equal(s.t_utc_ns - t0, [0, 60_000_000_000, 120_000_000_000])
    for k, q in enumerate(
        [
            (0.68427, 0.56748, 0.03146, 0.45689),
            (0.74533, 0.42319, -0.45697, 0.23784),
            (0.45652, -0.84532, 0.26974, -0.06532),
        ]
    ):
        assert (s.spacecraft_from_reference[k] * _orekit_rotation(*q).inv()).magnitude() < 1e-10


def test_aem11_xml_euler_rates():
    aem = read_aem(AEM / 'AEMExample11.xml')
    s = aem.segments[0]
    assert aem.header_comments == ['This example shows an AEM with a rotation']
    assert s.metadata['OBJECT_NAME'] == 'FICTITIOUS'
    assert s.t_utc_ns[1] - s.t_utc_ns[0] == 875_000_000
    for k, ang in enumerate([(45, 0.9, 15), (50, 1.9, 1.5)]):
        exp = Rotation.from_euler('XYZ', ang, degrees=True).inv()
        assert (s.spacecraft_from_reference[k] * exp.inv()).magnitude() < 1e-10


def test_aem13_xml_b2a_in_tai():
    s = read_aem(AEM / 'AEMExample13.xml').segments[0]
    assert s.time_system == 'TAI' and s.values.shape[0] == 7
    assert s.reference_frame == 'LVLH' and s.spacecraft_frame == 'IMU_FRAME_1'
    # TAI − UTC = 37 s in 2021
    assert s.t_ns[0] - s.t_utc_ns[0] == 37_000_000_000
    for k, q in enumerate(
        [
            (-0.488615, -0.402157, 0.581628, 0.511111),
            (-0.488765, -0.402027, 0.581486, 0.511231),
            (-0.488916, -0.401898, 0.581344, 0.511350),
        ]
    ):
        assert (s.spacecraft_from_reference[k] * _orekit_rotation(*q).inv()).magnitude() < 1e-5


def test_aem14_version_2_segments():
    aem = read_aem(AEM / 'AEMExample14.txt')
    types = [s.attitude_type for s in aem.segments]
    assert types == [
        'EULER_ANGLE/DERIVATIVE',
        'SPIN/NUTATION_MOM',
        'QUATERNION',
        'QUATERNION/ANGVEL',
        'EULER_ANGLE/ANGVEL',
    ]
    assert aem.segments[0].values.shape[0] == 10
    assert aem.segments[0].metadata['EULER_ROT_SEQ'] == 'ZXZ'
    # v2 quaternions are scalar last; the ANGVEL segment's rates are in SC_BODY_1
    q_seg = aem.segments[3]
    assert np.allclose(q_seg.omega_spacecraft[0], np.radians(q_seg.values[0, 4:7]))


def test_aem14_quaternion_and_euler_angvel_segments_agree():
    """Segments 3 and 4 of AEMExample14 describe the same attitude as quaternions and as
    Euler angles with the same angular velocities: an independent check of both conventions."""
    aem = read_aem(AEM / 'AEMExample14.txt')
    r3, w3 = aem.segments[3].attitude()
    r4, w4 = aem.segments[4].attitude()
    assert np.max((r3 * r4.inv()).magnitude()) < 1e-5
    assert np.allclose(w3, w4, atol=1e-9)


@pytest.mark.parametrize(
    ('name', 'line', 'text'),
    [
        ('AEM-ephemeris-number-format-error.txt', 28, 'this-is-not-a-number'),
        (
            'AEM-inconsistent-direction.txt',
            14,
            'ATTITUDE_DIR: keyword not allowed in AEM version 2.0',
        ),
        (
            'AEM-inconsistent-quaternion-type.txt',
            20,
            'QUATERNION_TYPE: keyword not allowed in AEM version 2.0',
        ),
        ('AEM-inconsistent-rotation-sequence.txt', 22, '7051995'),
        ('AEM-keyword-within-ephemeris.txt', 29, 'USER_DEFINED_TEST_KEY'),
        ('AEM-missing-attitude-type.txt', 5, 'ATTITUDE_TYPE missing'),
        ('AEM-wrong-keyword.txt', 24, 'WRONG_KEYWORD'),
        ('spurious-metadata.txt', 26, 'META_START'),
    ],
)
def test_malformed_files_are_rejected_naming_the_line(name, line, text):
    """The lines are those Orekit's tests report for the same files."""
    with pytest.raises(AdmError) as info:
        read_aem(AEM / name)
    message = str(info.value)
    assert f'{name}: line {line}:' in message and text in message


@pytest.mark.parametrize('name', EXAMPLES)
def test_write_then_read_round_trips_exactly(tmp_path, name):
    aem = read_aem(AEM / name)
    out = write_aem(aem, tmp_path / 'out.aem')
    again = read_aem(out)
    assert len(again.segments) == len(aem.segments)
    for a, b in zip(aem.segments, again.segments, strict=True):
        assert a.metadata == b.metadata
        assert np.array_equal(a.t_ns, b.t_ns)
        assert np.array_equal(a.values, b.values)
        assert a.comments == b.comments and a.data_comments == b.data_comments


def test_writer_never_writes_over_its_input(tmp_path):
    src = tmp_path / 'in.aem'
    src.write_text((AEM / 'AEMExample01.txt').read_text())
    aem = read_aem(src)
    with pytest.raises(Exception, match='input'):
        write_aem(aem, src)


def test_epochs_round_trip_to_the_nanosecond():
    for text in (
        '1996-11-28T21:29:07.2555',
        '2006-090T05:00:00.071Z',
        '2023-054T00:00:09.150001',
        '1969-12-31T23:59:59.999999999',
    ):
        t = parse_epoch(text)
        assert parse_epoch(format_epoch(t)) == t
    assert parse_epoch('2006-090T05:00:00.071') == parse_epoch('2006-03-31T05:00:00.071')
    assert parse_epoch('2000-01-01T00:00:00') == utc_ns_from_iso('2000-01-01T00:00:00')


def test_interpolation_returns_the_files_values_at_its_epochs():
    aem = read_aem(AEM / 'AEMExample04.txt')
    provider = AemAttitude(aem)
    seg = aem.segments[0]
    state = provider.attitude(seg.t_utc_ns)
    from replay.prediction.attitude_provider import gcrf_from_reference

    expected = seg.spacecraft_from_reference * gcrf_from_reference('EME2000').inv()
    useable = state.valid
    assert useable.sum() == 11  # 00:00:00.5 to 00:00:05.5 of the 13 records
    got = Rotation.from_quat(state.body_from_gcrf_xyzw[useable])
    assert np.max((got * expected[useable].inv()).magnitude()) < 1e-15
    assert np.array_equal(state.omega_body[useable], seg.omega_spacecraft[useable])
    # between the epochs: continuous, one hemisphere, inside the useable span only
    t = np.linspace(seg.t_utc_ns[0], seg.t_utc_ns[-1], 101).astype(np.int64)
    q = provider.attitude(t).body_from_gcrf_xyzw
    valid = np.isfinite(q[:, 0])
    assert np.all(np.sum(q[valid][1:] * q[valid][:-1], axis=1) > 0.99)
    assert not valid[0] and valid[50]  # before USEABLE_START_TIME (00:00:00.5)


def test_aem_of_an_attitude_series_round_trips_through_the_interpolator(tmp_path):
    t = utc_ns_from_iso('2026-03-01T00:00:00') + np.arange(0, 600, 10, dtype=np.int64) * 10**9
    truth = Rotation.from_rotvec(np.outer(np.arange(60) * 0.02, [0.2, 0.3, 0.9]))
    omega = np.tile(
        -np.array([0.2, 0.3, 0.9]) * 0.002, (60, 1)
    )  # body rate of body_from_gcrf = exp(−θ n) ⇒ ω = −θ̇ n
    aem = aem_from_attitude(t, truth, omega_spacecraft=omega, reference_frame='GCRF')
    again = read_aem(write_aem(aem, tmp_path / 'series.aem'))
    state = AemAttitude(again).attitude(t[:-1] + 5 * 10**9)
    mid = Rotation.from_rotvec(np.outer(np.arange(59) * 0.02 + 0.01, [0.2, 0.3, 0.9]))
    assert np.max((state.body_from_gcrf * mid.inv()).magnitude()) < 1e-9
