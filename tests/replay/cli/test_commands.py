"""The marmotte commands, run as subprocesses."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from tests.builders import write_imu_mcap
from tests.conftest import data_path

ROOT = data_path()
EVERY_LOG = (
    [p for p in (ROOT / 'rosbag1').rglob('*.bag') if p.name != 'empty-file.bag']
    + sorted(
        {p.parent for p in (ROOT / 'rosbag2-official').rglob('metadata.yaml')}
        - {p.parent for p in (ROOT / 'rosbag2-official').rglob('wrong_rmw_test/metadata.yaml')}
    )
    + sorted((ROOT / 'rosbag2-official/rosbag2_cpp/test/rosbag2_cpp/bags').iterdir())
    + sorted(p for p in (ROOT / 'rosbag2-official').rglob('multiple_files'))
    + sorted((ROOT / 'mcap-conformance/data').glob('*/*.mcap'))
)


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, '-m', 'replay.cli', *args], capture_output=True, text=True, check=False
    )


def test_help_lists_the_commands():
    out = run('--help')
    assert out.returncode == 0
    for cmd in ('inspect', 'export', 'demo'):
        assert cmd in out.stdout


@pytest.mark.parametrize('log', EVERY_LOG, ids=lambda p: str(p.relative_to(ROOT)))
def test_inspect_json_on_every_log(log: Path):
    from ingest.inspection import inspect_log

    report = inspect_log(log).as_dict()
    for key in ('format', 'message_count', 'start_ns', 'end_ns', 'channels', 'warnings'):
        assert key in report
    for chan in report['channels']:
        assert {'topic', 'schema', 'encoding', 'count', 'first_ns', 'last_ns'} <= set(chan)
    assert report['message_count'] == sum(c['count'] for c in report['channels'])


def test_inspect_json_subprocess():
    out = run('inspect', '--json', str(ROOT / 'rosbag1/rosbag.js/example-bz2.bag'))
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc['format'] == 'rosbag1'
    assert doc['message_count'] == 8647
    assert {c['topic'] for c in doc['channels']} >= {'/turtle1/pose', '/tf'}


def test_inspect_reports_damage_on_a_truncated_file(tmp_path: Path):
    path = write_imu_mcap(tmp_path / 'imu.mcap', 2000, chunk_size=16_000)
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    out = run('inspect', '--json', str(cut))
    assert out.returncode == 0
    doc = json.loads(out.stdout)
    assert 0 < doc['message_count'] < 2000
    assert any('file ends inside a Chunk record' in w for w in doc['warnings'])


def test_inspect_empty_file_fails_with_a_clear_message():
    out = run('inspect', str(ROOT / 'rosbag1/rosbag.js/empty-file.bag'))
    assert out.returncode == 1
    assert 'empty-file.bag: byte 0: expected' in out.stderr


@pytest.mark.parametrize('fmt', ['parquet', 'csv', 'npz'])
def test_export_fields_with_the_time_column(tmp_path: Path, fmt: str):
    bag = ROOT / 'rosbag1/robot_localization/test1.bag'
    out = tmp_path / f'imu.{fmt}'
    res = run(
        'export',
        str(bag),
        '--topic',
        '/imu/data',
        '--field',
        'angular_velocity',
        '--field',
        'orientation.w',
        '--format',
        fmt,
        '-o',
        str(out),
    )
    assert res.returncode == 0, res.stderr
    if fmt == 'parquet':
        table = pq.read_table(out)
        cols = table.column_names
        n = table.num_rows
        wz = table.column('angular_velocity.z').to_numpy()
    elif fmt == 'npz':
        data = np.load(out)
        cols = list(data.files)
        n = len(data['t_ns'])
        wz = data['angular_velocity.z']
    else:
        lines = out.read_text().splitlines()
        cols = lines[0].split(',')
        n = len(lines) - 1
        wz = np.array(
            [float(line.split(',')[cols.index('angular_velocity.z')]) for line in lines[1:]]
        )
    assert n == 11865
    assert cols[0] == 't_ns'
    assert {
        'angular_velocity.x',
        'angular_velocity.y',
        'angular_velocity.z',
        'orientation.w',
    } <= set(cols)
    assert 'orientation.x' not in cols
    assert np.isfinite(wz).all() and np.abs(wz).max() > 0


def test_export_several_topics_into_a_directory(tmp_path: Path):
    res = run(
        'export',
        str(ROOT / 'rosbag1/inorbit/fake_sensors_sample.bag'),
        '--topic',
        '/my_magnetic_field',
        '--topic',
        '/my_temperature',
        '--format',
        'csv',
        '-o',
        str(tmp_path / 'out'),
    )
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in (tmp_path / 'out').iterdir()) == [
        'my_magnetic_field.csv',
        'my_temperature.csv',
    ]


def test_export_unknown_field_names_the_alternatives(tmp_path: Path):
    res = run(
        'export',
        str(ROOT / 'rosbag1/robot_localization/test1.bag'),
        '--topic',
        '/imu/data',
        '--field',
        'angular_velocty.x',
        '-o',
        str(tmp_path / 'x.csv'),
        '--format',
        'csv',
    )
    assert res.returncode == 3
    assert "found 'angular_velocty.x'" in res.stderr
    assert not (tmp_path / 'x.csv').exists()


def test_export_refuses_to_overwrite_its_input(tmp_path: Path):
    path = write_imu_mcap(tmp_path / 'in.mcap', 10)
    before = path.read_bytes()
    res = run('export', str(path), '--topic', '/imu/data', '-o', str(path), '--format', 'parquet')
    assert res.returncode == 1
    assert path.read_bytes() == before


@pytest.mark.slow
def test_demo_replays_its_pass_and_finds_the_planted_bias_step(tmp_path: Path):
    res = run('demo', '--out', str(tmp_path), '--quiet')
    assert res.returncode == 0, res.stderr
    assert 'gyro bias step planted at 2400.0 s; events found:' in res.stdout
    found = [line for line in res.stdout.splitlines() if '] bias_step at ' in line]
    assert len(found) == 1
    assert abs(float(found[0].split(' at ')[1].split(' s')[0]) - 2400.0) <= 1.0
    assert (tmp_path / 'replay' / 'report.html').exists()
    assert (tmp_path / 'leo_pass.mission.toml').exists()


def test_plan_command_writes_the_impulses(tmp_path):
    import json

    from replay.cli import main

    config = tmp_path / 'atv.toml'
    config.write_text(
        '[target]\nepoch = "2026-03-01T00:00:00"\nsemi_major_axis_m = 6763e3\neccentricity = 0.0052\n'
        'mu_m3_s2 = 3.986e14\n[start]\noffset_s = 7\nstate_lvlh = [-30e3, 0, 5e3, 8.51, 0, 0]\n'
        '[end]\noffset_s = 2707\nstate_lvlh = [-3.5e3, 0, -100, 0, 0, 0]\n[planner]\nmethod = "rdv_ind2"\n'
    )
    out = tmp_path / 'plan.json'
    assert main(['plan', '--config', str(config), '-o', str(out)]) == 0
    data = json.loads(out.read_text())
    assert len(data['impulse']) == 2
    assert abs(data['costs']['l2_m_s'] - 9.7172) / 9.7172 < 5e-3
    assert max(abs(x) for x in data['check']['final_state_error_lvlh']) < 1e-3
    assert data['primer']['iterations'][-1]['max_primer_norm'] <= 1 + 1e-3
    # the output is a plan file itself; the input is never written over
    assert main(['plan', '--config', str(out), '-o', str(tmp_path / 'again.json')]) == 0
    assert main(['plan', '--config', str(config), '-o', str(config)]) == 1
    config.write_text(config.read_text().replace('eccentricity = 0.0052', 'eccentricity = -1'))
    assert main(['plan', '--config', str(config), '-o', str(out)]) == 1


def test_replay_fail_on_exits_4_with_events_and_0_without(tmp_path: Path):
    run_sim = run(
        'simulate', 'leo', '-o', str(tmp_path / 'p.mcap'), '--duration', '600', '--quiet',
    )  # fmt: skip
    assert run_sim.returncode == 0, run_sim.stderr
    mission = tmp_path / 'p.mission.toml'
    # the default bias step is at 2400 s: a 600 s pass is planted with nothing, holds no event
    quiet = run('replay', str(tmp_path / 'p.mcap'), '--config', str(mission), '--out', str(tmp_path / 'a'), '--fail-on', 'info')  # fmt: skip
    assert quiet.returncode == 0, quiet.stderr
    assert (tmp_path / 'a' / 'replay.mcap').exists()
    sim = run('simulate', 'leo', '-o', str(tmp_path / 'q.mcap'), '--plant', 'stuck_mag', '--quiet')
    assert sim.returncode == 0, sim.stderr
    args = ['replay', str(tmp_path / 'q.mcap'), '--config', str(tmp_path / 'q.mission.toml')]
    warn = run(*args, '--out', str(tmp_path / 'b'), '--fail-on', 'warning')
    assert warn.returncode == 4, warn.stderr
    assert '] stuck_sensor at 3300.0 s' in warn.stdout
    assert (tmp_path / 'b' / 'summary.json').exists()  # written all the same
    # the stuck magnetometer is a warning: no alarm
    assert run(*args, '--out', str(tmp_path / 'c'), '--fail-on', 'alarm', '--quiet').returncode == 0


def test_replay_progress_logs_every_step_on_stderr(tmp_path: Path):
    assert (
        run('simulate', 'leo', '-o', str(tmp_path / 'p.mcap'), '--duration', '300').returncode == 0
    )
    res = run('replay', str(tmp_path / 'p.mcap'), '--config', str(tmp_path / 'p.mission.toml'), '--out', str(tmp_path / 'o'))  # fmt: skip
    assert res.returncode == 0, res.stderr
    for step in ('read the pass', 'filter', 'smoother', 'events', 'replay.mcap', 'report.html'):
        assert f'{step}: ' in res.stderr, step
    assert 'replay: done' in res.stderr
    # a captured stderr holds log lines only: no bar frame, no source location
    assert '━' not in res.stderr and 'step_progress.py' not in res.stderr
    assert any(line.endswith('report.html') for line in res.stdout.splitlines())
    silent = run('replay', str(tmp_path / 'p.mcap'), '--config', str(tmp_path / 'p.mission.toml'), '--out', str(tmp_path / 'q'), '--quiet')  # fmt: skip
    assert silent.returncode == 0 and silent.stderr == '' and silent.stdout == ''


def test_plan_command_counts_significant_impulses_only(tmp_path, capsys):
    """An rdv_dir grid of 100 dates leaves exact zeros: the count printed is of the
    impulses above 1e-3 of the largest, and the rest are said to be left out."""
    from replay.cli import main

    config = tmp_path / 'atv.toml'
    config.write_text(
        '[target]\nepoch = "2026-03-01T00:00:00"\nsemi_major_axis_m = 6763e3\neccentricity = 0.0052\n'
        'mu_m3_s2 = 3.986e14\n[start]\noffset_s = 7\nstate_lvlh = [-30e3, 0, 5e3, 8.51, 0, 0]\n'
        '[end]\noffset_s = 2707\nstate_lvlh = [-3.5e3, 0, -100, 0, 0, 0]\n[planner]\nmethod = "rdv_dir"\n'
    )
    import json

    from replay.guidance.impulse_planning import ImpulsePlan

    assert main(['plan', '--config', str(config), '-o', str(tmp_path / 'p.json')]) == 0
    out = capsys.readouterr().out
    head = out.splitlines()[0]
    n = int(head.split(': ')[1].split(' impulses')[0])
    assert 2 <= n <= 6
    assert sum(line.startswith('  t = ') for line in out.splitlines()) == n
    assert len(json.loads((tmp_path / 'p.json').read_text())['impulse']) == n
    # a vanishing impulse (Carter-C's 2.2e-9) is not one
    tiny = ImpulsePlan(
        np.array([0.0, 1.0, 2.0]), np.array([[1.0, 0, 0], [2.2e-9, 0, 0], [0, 0, 1.0]]), 'x', {}
    )
    assert tiny.significant().t_s.tolist() == [0.0, 2.0]
