"""Devices, pipes and runaway files are refused before a byte is read, by every command
that reads one (the issue's ``aem = "/dev/zero"`` read 23 GB until the kernel killed it)."""

import os
from pathlib import Path

import pytest

from ingest.input_files import LIMITS, InputFileError, check_input_file
from replay.cli import main

MISSION = """[streams.gyro]
topic = "/imu"
field = "angular_velocity"
[orbit.elements]
epoch = "2026-06-21T06:00:00Z"
a_km = 7078.0
e = 0.001
i_deg = 98.2
raan_deg = 0.0
argp_deg = 0.0
mean_anomaly_deg = 0.0
[filter]
gyro = "gyro"
"""


def test_a_device_a_pipe_and_a_directory_are_named(tmp_path):
    with pytest.raises(InputFileError, match=r'expected a regular file .*found a character device'):
        check_input_file('/dev/zero', 'AEM')
    fifo = tmp_path / 'pipe'
    os.mkfifo(fifo)
    with pytest.raises(InputFileError, match='found a named pipe'):
        check_input_file(fifo, 'mission file')
    with pytest.raises(InputFileError, match='found a directory'):
        check_input_file(tmp_path, 'OEM')
    assert check_input_file(tmp_path, 'log', directory_ok=True) == tmp_path


def test_a_file_beyond_its_kind_s_limit_is_refused(tmp_path, monkeypatch):
    big = tmp_path / 'm.toml'
    big.write_text('#' * 2048)
    monkeypatch.setitem(LIMITS, 'mission file', 1024)
    with pytest.raises(InputFileError, match=r'at most'):
        check_input_file(big, 'mission file')


@pytest.mark.parametrize(
    ('table', 'value'),
    [('[prediction]', 'aem = "/dev/zero"'), ('[orbit]', 'oem = "/dev/zero"'),
     ('[environment]', 'magnetic_model = "/dev/zero"')],
)  # fmt: skip
def test_replay_refuses_a_device_in_the_mission_in_one_line(tmp_path, capsys, table, value):
    from tests.builders import write_imu_mcap

    log = write_imu_mcap(tmp_path / 'imu.mcap', 200)
    text = MISSION
    if table == '[orbit]':
        text = (
            text.split('[orbit.elements]')[0] + '[orbit]\n' + value + '\n[filter]\ngyro = "gyro"\n'
        )
    else:
        text += f'{table}\n{value}\n'
    path = tmp_path / 'm.toml'
    path.write_text(text.replace('/imu"', '/imu/data"'))
    assert main(['replay', str(log), '--config', str(path), '-o', str(tmp_path / 'o')]) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and '/dev/zero' in err and 'character device' in err, err


def test_a_mission_file_that_is_a_device_or_a_pipe(tmp_path, capsys):
    fifo = tmp_path / 'pipe.toml'
    os.mkfifo(fifo)
    for config in ('/dev/zero', str(fifo)):
        assert (
            main(
                ['replay', str(tmp_path / 'x.mcap'), '--config', config, '-o', str(tmp_path / 'o')]
            )
            == 1
        )
        assert 'expected a regular file' in capsys.readouterr().err


def test_inspect_refuses_a_pipe(tmp_path, capsys):
    fifo = tmp_path / 'log.mcap'
    os.mkfifo(fifo)
    assert main(['inspect', str(fifo)]) == 1
    assert 'named pipe' in capsys.readouterr().err
    assert Path('/dev/null').exists()
