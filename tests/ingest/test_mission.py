"""Mission files: validation messages and reading measurement streams in SI units."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ingest.errors import MissionConfigError
from ingest.mission import load_mission, read_mission_pass
from ingest.stream import TimeBasis
from tests.conftest import data_path

BAG = data_path('rosbag1', 'inorbit', 'fake_sensors_sample.bag')
GOOD = """
[mission]
name = "bench"
time_basis = "log"

[streams.mag]
topic = "/my_magnetic_field"
field = "magnetic_field"
unit = "uT"
frame = "mag_frame"

[streams.temp]
topic = "/my_temperature"
field = "temperature"
time_basis = "header"
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'mission.toml'
    path.write_text(text)
    return path


def test_mission_streams_come_out_in_si(tmp_path: Path):
    mission = load_mission(_write(tmp_path, GOOD))
    p = read_mission_pass(BAG, mission)
    mag = p['mag']
    vec = np.column_stack([mag[f'magnetic_field.{a}'] for a in 'xyz'])
    np.testing.assert_allclose(vec, np.tile([1.4e-6, 0.2e-6, 0.6e-6], (10, 1)), rtol=1e-15)
    assert mag.units['magnetic_field.x'] == 'T'
    assert mag.frame == 'mag_frame'
    assert mag.time_basis is TimeBasis.LOG
    assert p['temp'].time_basis is TimeBasis.HEADER


@pytest.mark.parametrize(
    ('text', 'match'),
    [
        (
            '[streams.mag]\ntopic = "/my_magnetic_field"\nfeild = "magnetic_field"\n',
            r"\[streams.mag\] feild: .*did you mean 'field'",
        ),
        (
            '[streams.mag]\nfield = "magnetic_field"\n',
            r'\[streams.mag\] topic: expected a topic name',
        ),
        (
            '[streams.mag]\ntopic = "/my_magnetic_field"\nfield = 3\n',
            r'\[streams.mag\] field: expected a field path',
        ),
        (
            '[streams.mag]\ntopic = "/x"\nfield = "a"\nunit = "furlong"\n',
            r'\[streams.mag\] unit: expected one of',
        ),
        (
            '[streams.mag]\ntopic = "/x"\nfield = "a"\ntime_basis = "gps"\n',
            r'\[streams.mag\] time_basis: expected one of "log", "publish", "header"',
        ),
        ('[mission\n', r'mission.toml: TOML: expected valid TOML'),
        (
            '[mission]\nobject_id = 5\n',
            r'\[mission\] object_id: expected a non-empty string, found 5',
        ),
        (
            '[mission]\nobject_name = ""\n',
            r"\[mission\] object_name: expected a non-empty string, found ''",
        ),
        ('[mission]\nobject_nam = "X"\n', r"\[mission\] object_nam: .*did you mean 'object_name'"),
    ],
)
def test_validation_names_the_key(tmp_path: Path, text: str, match: str):
    with pytest.raises(MissionConfigError, match=match):
        load_mission(_write(tmp_path, text))


def test_field_missing_from_the_type_names_the_stream(tmp_path: Path):
    mission = load_mission(
        _write(tmp_path, '[streams.mag]\ntopic = "/my_magnetic_field"\nfield = "magnetic_feld"\n')
    )
    with pytest.raises(
        MissionConfigError,
        match=r"\[streams.mag\] field: expected a field of sensor_msgs/msg/MagneticField, found 'magnetic_feld'",
    ):
        read_mission_pass(BAG, mission)


def test_topic_missing_from_the_log(tmp_path: Path):
    mission = load_mission(_write(tmp_path, '[streams.mag]\ntopic = "/nope"\nfield = "x"\n'))
    with pytest.raises(
        MissionConfigError,
        match=r"\[streams.mag\] topic: expected a topic present in fake_sensors_sample.bag, found '/nope'",
    ):
        read_mission_pass(BAG, mission)
