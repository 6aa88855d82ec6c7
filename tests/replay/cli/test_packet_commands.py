"""``inspect`` and ``export`` on CCSDS space packets, as subprocesses (``--layout``)."""

from __future__ import annotations

import json
import subprocess
import sys

import pyarrow.parquet as pq

from tests.ingest.packet_builder import IMU_LAYOUT, STAR_CSV, ImuSample, imu_packet

T0 = 1_767_225_600_000_000_000


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, '-m', 'replay.cli', *args], capture_output=True, text=True, check=False
    )


def _files(tmp_path, n=50, cut=0):
    (tmp_path / 'layout.toml').write_text(IMU_LAYOUT)
    (tmp_path / 'star.csv').write_text(STAR_CSV)
    data = b''.join(
        imu_packet(i, ImuSample(T0 + i * 100_000_000, (0.01, -0.02, 0.03), 1280 + i))
        for i in range(n)
    )
    (tmp_path / 'pass.bin').write_bytes(data[: len(data) - cut])
    return tmp_path / 'pass.bin', tmp_path / 'layout.toml'


def test_inspect_lists_each_apid_as_a_topic(tmp_path):
    log, layout = _files(tmp_path)
    out = run('inspect', str(log), '--layout', str(layout), '--json')
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report['format'] == 'ccsds'
    assert [(c['topic'], c['count']) for c in report['channels']] == [('imu', 50)]
    assert abs(report['channels'][0]['rate_hz'] - 10.0) < 1e-3


def test_export_writes_the_calibrated_columns(tmp_path):
    log, layout = _files(tmp_path)
    out = run(
        'export',
        str(log),
        '--layout',
        str(layout),
        '--topic',
        'imu',
        '-o',
        str(tmp_path / 'imu.parquet'),
    )
    assert out.returncode == 0, out.stderr
    table = pq.read_table(tmp_path / 'imu.parquet').to_pydict()
    assert table['raw.TEMP'][:2] == [1280, 1281]
    assert table['TEMP'][:2] == [0.0, 0.03125]


def test_a_cut_file_is_salvaged_and_the_loss_said_with_its_offset(tmp_path):
    log, layout = _files(tmp_path, cut=7)
    out = run(
        'export',
        str(log),
        '--layout',
        str(layout),
        '--topic',
        'imu',
        '-o',
        str(tmp_path / 'imu.csv'),
        '--format',
        'csv',
    )
    assert out.returncode == 0, out.stderr
    assert f'byte {49 * 26}: the file ends inside a packet' in out.stderr
    assert 'Traceback' not in out.stderr and 'ccsdspy' not in out.stderr


def test_a_bad_layout_is_refused_naming_the_key(tmp_path):
    log, layout = _files(tmp_path)
    layout.write_text(IMU_LAYOUT.replace('coarse_octets = 4', 'coarse_octets = 9'))
    out = run('inspect', str(log), '--layout', str(layout))
    assert out.returncode == 1
    assert 'layout.toml: time.coarse_octets: expected 1 to 4, found 9' in out.stderr
    assert 'Traceback' not in out.stderr


def test_without_the_layout_the_error_says_to_give_one(tmp_path):
    log, _ = _files(tmp_path)
    out = run('inspect', str(log))
    assert out.returncode == 1 and '--layout' in out.stderr and 'Traceback' not in out.stderr
