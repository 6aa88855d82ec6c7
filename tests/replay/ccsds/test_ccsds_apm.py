"""APM reading: every Orekit example, the self-consistency of its made-up messages (one
attitude written as a quaternion, Euler angles and spin), and the malformed ones."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from replay.ccsds.apm import read_apm
from replay.ccsds.kvn import AdmError
from sensors.timescales import utc_ns_from_iso
from tests.conftest import DATA

APM = DATA / 'ccsds-adm-orekit' / 'apm'
GOOD = sorted(
    p.name
    for p in APM.iterdir()
    if p.name.startswith('APMExample') or p.name in {
        'APM-euler-angles-angvel.xml', 'APM-euler-angles-rates.xml', 'APM-euler-angles.xml',
        'APM-frame-mapper.txt', 'APM-orbit-relative-frame-inertial.txt',
        'APM-orbit-relative-frame-rotating.txt', 'APM-quaternion-angvel.xml',
        'APM-quaternion-euler-angles-rates.xml', 'APM-quaternion-euler-rates.xml',
        'APM-quaternion-rates.xml', 'APM-quaternion.xml', 'APM-spin-nutation-momentum.xml',
        'APM-spin-nutation.xml', 'APM-spin.xml',
    }
)  # fmt: skip


@pytest.mark.parametrize('name', GOOD)
def test_every_example_parses(name):
    apm = read_apm(APM / name)
    rot, omega, ref, sc = apm.attitude()
    assert rot.magnitude() >= 0 and omega.shape == (3,)
    assert ref != sc


def test_apm01_trmm():
    apm = read_apm(APM / 'APMExample01.txt')
    assert apm.metadata['OBJECT_NAME'] == 'TRMM'
    assert apm.epoch_utc_ns == utc_ns_from_iso('2003-09-30T14:28:15.1172')
    rot, _, ref, sc = apm.attitude()
    # Q_FRAME_A = SC_BODY_1 → ITRF-97, A2B: the quaternion maps the body to ITRF-97
    itrf_from_body = Rotation.from_quat([0.00005, 0.87543, 0.40949, 0.25678]).inv()
    assert (rot * itrf_from_body).magnitude() < 1e-12
    assert (ref, sc) == ('ITRF-97', 'SC_BODY_1')


def test_apm02_inertia_and_maneuver():
    for name in ('APMExample02.txt', 'APMExample02.xml'):
        apm = read_apm(APM / name)
        inertia = apm.inertia()
        assert inertia[0, 0] == 6080.0 and inertia[1, 1] == 5245.5 and inertia[2, 2] == 8067.3
        assert inertia[0, 1] == -135.9 and inertia[0, 2] == 89.3 and inertia[1, 2] == -90.7
        (man,) = apm.maneuvers
        assert (
            man['MAN_DURATION'] == 3.0
            and man['MAN_TOR_1'] == -1.25
            and man['MAN_REF_FRAME'] == 'INSTRUMENT_A'
        )


def test_apm04_and_apm05_rates_as_orekit_reads_them():
    # Orekit: |spin| = 8.63363e-2 rad/s (quaternion derivative), 2.0137e-3 rad/s (v1 Euler
    # rates without angles: derivatives of the angles of the quaternion's attitude)
    assert np.linalg.norm(read_apm(APM / 'APMExample04.txt').attitude()[1]) == pytest.approx(
        8.63363e-2, abs=1e-7
    )
    assert np.linalg.norm(read_apm(APM / 'APMExample05.txt').attitude()[1]) == pytest.approx(
        2.0137e-3, abs=1e-7
    )
    q = read_apm(APM / 'APMExample05.txt').blocks['quaternion']
    assert (q['QC'], q['Q1'], q['Q2'], q['Q3']) == (0.47832, 0.03123, 0.78543, 0.39158)


def test_apm03_spin_block():
    b = read_apm(APM / 'APMExample03.txt').blocks['spin']
    assert (b['SPIN_ALPHA'], b['SPIN_DELTA'], b['SPIN_ANGLE'], b['SPIN_ANGLE_VEL']) == (
        24.8,
        33.7,
        42.5,
        -135.9,
    )
    assert (b['NUTATION'], b['NUTATION_PHASE'], b['NUTATION_PER']) == (89.3, -90.7, 64.0)


def test_apm09_version_2_units_are_dropped():
    apm = read_apm(APM / 'APMExample09.txt')
    assert apm.blocks['spin']['SPIN_ANGLE_VEL'] == 1.0
    assert apm.blocks['inertia']['IXY'] == -86.4
    assert apm.maneuvers[0]['MAN_DELTA_MASS'] == -0.001
    assert apm.time_system == 'TAI'


def test_one_attitude_written_three_ways_gives_one_rotation():
    """The made-up messages hold the same attitude as a quaternion, as 1-2-3 Euler angles and
    as spin (α, δ, spin angle); the same rate as a quaternion derivative, Euler rates and an
    angular velocity. Our three conventions must agree with one another."""
    q = read_apm(APM / 'APM-quaternion.xml').attitude()[0]
    for name in (
        'APM-euler-angles.xml',
        'APM-spin.xml',
        'APM-spin-nutation.xml',
        'APM-spin-nutation-momentum.xml',
    ):
        assert (read_apm(APM / name).attitude()[0] * q.inv()).magnitude() < 1e-6, name
    w = read_apm(APM / 'APM-quaternion-rates.xml').attitude()[1]
    for name in (
        'APM-euler-angles-rates.xml',
        'APM-euler-angles-angvel.xml',
        'APM-quaternion-angvel.xml',
    ):
        assert np.allclose(read_apm(APM / name).attitude()[1], w, atol=1e-9), name


@pytest.mark.parametrize(
    ('name', 'text'),
    [
        ('APM-inconsistent-time-systems.txt', 'TIME_SYSTEM: expected one of'),
        ('APM-missing-Euler-sequence.txt', 'EULER_ROT_SEQ missing'),
        ('APM-missing-frame.txt', 'Q_FRAME_A missing'),
        ('APM-missing-quaternion-component.txt', 'Q3 missing'),
        ('APM-no-attitude.txt', 'no attitude'),
        ('APM-no-logical-blocks.txt', 'no logical block'),
        ('APM-no-spacecraft-frames.txt', 'exactly one spacecraft frame'),
        ('APM-number-format-error.txt', 'expected a number'),
        ('APM-repeated-Euler-angle.txt', 'X_ANGLE'),
        ('APM-repeated-Euler-rate.txt', 'Z_RATE: repeated'),
        ('APM-two-spacecraft-frames.txt', 'exactly one spacecraft frame'),
        ('APM-unknown-frame.txt', "unknown or unsupported frame 'UNKNOWN'"),
        ('APM-unsupported-orbit-relative-frame.txt', "unsupported frame 'SEZ_INERTIAL'"),
        ('APM-wrong-Euler-sequence.txt', "'331'"),
        ('APM-wrong-keyword.txt', 'WRONG_KEYWORD'),
        ('spurious-metadata.xml', 'metadata'),
    ],
)
def test_malformed_files_are_rejected_naming_the_line(name, text):
    with pytest.raises(AdmError) as info:
        read_apm(APM / name)
    message = str(info.value)
    assert f'{name}: line ' in message and text in message


def test_xml_version_that_is_not_a_number_names_the_file_and_line(tmp_path):
    text = (APM / 'APM-quaternion.xml').read_text()
    bad = tmp_path / 'bad-version.xml'
    bad.write_text(text.replace('version="2.0"', 'version="one"', 1))
    assert 'version="one"' in bad.read_text()
    with pytest.raises(AdmError) as info:
        read_apm(bad)
    message = str(info.value)
    assert 'bad-version.xml: line ' in message and "expected 1.0 or 2.0, found 'one'" in message
