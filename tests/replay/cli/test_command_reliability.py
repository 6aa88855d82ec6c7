"""The command line as a careless user meets it: version, spellings, bad outputs, Ctrl-C, modes."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from replay.simulation.pass_writer import write_pass


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, '-m', 'replay.cli', *args],
        capture_output=True, text=True, check=False, cwd=cwd,
    )  # fmt: skip


@pytest.fixture(scope='module')
def short_pass(tmp_path_factory):
    d = tmp_path_factory.mktemp('short')
    path, mission, _ = write_pass('leo', d / 'leo.mcap', planted=(), duration_s=300.0)
    return path, mission


def test_version():
    from importlib.metadata import version

    out = run('--version')
    assert out.returncode == 0
    assert out.stdout.strip() == f'marmotte {version("marmotte")}'


@pytest.mark.parametrize('spelling', ['-o', '--output', '--out'])
def test_every_output_spelling_on_replay(short_pass, tmp_path, spelling):
    path, mission = short_pass
    out = run(
        'replay', str(path), '--config', str(mission), spelling, str(tmp_path / 'r'), '--quiet'
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / 'r' / 'summary.json').exists()


def test_out_spelling_on_simulate(tmp_path):
    out = run(
        'simulate',
        'leo',
        '--duration',
        '60',
        '--plant',
        '',
        '--out',
        str(tmp_path / 'p.mcap'),
        '--quiet',
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / 'p.mcap').exists()


@pytest.mark.parametrize('where', ['file', 'under_file'])
def test_replay_refuses_an_output_that_cannot_be_a_directory_before_the_work(
    short_pass, tmp_path, where
):
    path, mission = short_pass
    blocker = tmp_path / 'blocker'
    blocker.write_text('not a directory')
    target = blocker if where == 'file' else blocker / 'sub'
    out = run('replay', str(path), '--config', str(mission), '--out', str(target))
    assert out.returncode == 2
    assert 'Traceback' not in out.stderr
    assert str(blocker) in out.stderr and 'directory' in out.stderr
    # the check comes before the work: one line, no step announced
    assert out.stderr.count('\n') == 1 and 'read the pass' not in out.stderr


def test_demo_refuses_a_file_as_its_output(tmp_path):
    blocker = tmp_path / 'f'
    blocker.write_text('x')
    out = run('demo', '--out', str(blocker), '--quiet')
    assert out.returncode == 2 and 'Traceback' not in out.stderr and str(blocker) in out.stderr


def test_ctrl_c_during_a_replay_says_interrupted_and_leaves_no_temporary(short_pass, tmp_path):
    path, mission = short_pass
    out_dir = tmp_path / 'r'
    proc = subprocess.Popen(
        [sys.executable, '-m', 'replay.cli', 'replay', str(path), '--config', str(mission), '--out', str(out_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    proc.stderr.readline()  # the first step's log line: the replay is at work
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip('the replay finished before the interrupt reached it')
    assert proc.returncode == 130, err
    assert 'marmotte: interrupted' in err and 'Traceback' not in err
    assert not list(tmp_path.rglob('*.tmp'))


def test_outputs_take_the_umask(short_pass, tmp_path):
    path, mission = short_pass
    script = (
        'import os, sys; os.umask(0o022); from replay.cli import main; '
        f'sys.exit(main(["replay", {str(path)!r}, "--config", {str(mission)!r}, "--out", {str(tmp_path / "r")!r}, "--quiet"]))'
    )
    out = subprocess.run(
        [sys.executable, '-c', script], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    for name in ('summary.json', 'report.html', 'attitude.aem', 'replay.mcap'):
        mode = stat.S_IMODE(os.stat(tmp_path / 'r' / name).st_mode)
        assert mode == 0o644, (name, oct(mode))


def test_help_texts_say_the_defaults():
    out = run('export', '--help').stdout
    assert 'default: log' in out and 'default: parquet' in out
    out = run('simulate', '--help').stdout
    assert '--seed' in out and 'default: mcap' in out and 'random seed' in out


@pytest.mark.parametrize('duration', ['-5', '0', 'nan'])
def test_simulate_refuses_a_duration_that_is_no_pass(tmp_path, duration):
    out = run('simulate', 'leo', '--duration', duration, '-o', str(tmp_path / 'p.mcap'), '--quiet')
    assert out.returncode == 1 and 'Traceback' not in out.stderr
    assert 'expected a duration from 1 s to 30 days' in out.stderr


def test_simulate_plants_only_what_the_pass_holds(tmp_path):
    quiet = run('simulate', 'leo', '--duration', '60', '-o', str(tmp_path / 'a.mcap'), '--quiet')
    assert quiet.returncode == 0 and 'planted' not in quiet.stdout  # the 2400 s step is left out
    asked = run(
        'simulate',
        'leo',
        '--duration',
        '60',
        '--plant',
        'bias_step',
        '-o',
        str(tmp_path / 'b.mcap'),
        '--quiet',
    )
    assert asked.returncode == 1
    assert 'bias_step is planted at 2400 s, outside the 60 s pass' in asked.stderr


def test_trend_of_a_directory_that_is_no_catalog(tmp_path):
    out = run('trend', str(tmp_path))
    assert out.returncode == 1 and 'Traceback' not in out.stderr
    assert 'expected a catalog written by marmotte archive' in out.stderr


def test_export_of_a_missing_topic_lists_the_log_topics(short_pass):
    path, _ = short_pass
    out = run('export', str(path), '--topic', '/nope', '-o', str(path.parent / 'x.parquet'))
    assert out.returncode == 3
    assert (
        "topic '/nope' not found" in out.stderr
        and '/imu/data' in out.stderr
        and 'topics: none' not in out.stderr
    )


def test_a_missing_file_is_a_sentence(tmp_path):
    out = run('inspect', str(tmp_path / 'nothing.mcap'))
    assert out.returncode == 1 and 'Errno' not in out.stderr and 'Traceback' not in out.stderr
    assert 'nothing.mcap' in out.stderr


def _flip_a_chunk(src: Path, dst: Path) -> None:
    data = bytearray(src.read_bytes())
    at = len(data) * 4 // 5  # past the attitude data's chunk of this short pass, into an index
    data[at : at + 32] = bytes(b ^ 0x5A for b in data[at : at + 32])
    dst.write_bytes(bytes(data))


def test_a_salvaged_replay_says_what_it_lost_on_stderr_and_in_the_report(short_pass, tmp_path):
    path, mission = short_pass
    damaged = tmp_path / 'damaged.mcap'
    _flip_a_chunk(path, damaged)
    out = run(
        'replay', str(damaged), '--config', str(mission), '--out', str(tmp_path / 'r'), '--quiet'
    )
    assert out.returncode == 0, out.stderr
    assert 'marmotte replay: warning:' in out.stderr and 'damaged.mcap' in out.stderr
    report = (tmp_path / 'r' / 'report.html').read_text()
    assert 'Data lost or doubtful while reading the pass' in report
    strict = run(
        'replay', str(damaged), '--config', str(mission), '--out', str(tmp_path / 's'), '--quiet',
        '--strict',
    )  # fmt: skip
    assert strict.returncode == 5 and (tmp_path / 's' / 'report.html').exists()
    clean = run(
        'replay',
        str(path),
        '--config',
        str(mission),
        '--out',
        str(tmp_path / 'c'),
        '--quiet',
        '--strict',
    )
    assert clean.returncode == 0, clean.stderr


def test_summary_names_the_pass_absolutely(short_pass, tmp_path):
    import json

    path, mission = short_pass
    out = run(
        'replay',
        path.name,
        '--config',
        str(mission),
        '--out',
        str(tmp_path / 'r'),
        '--quiet',
        cwd=path.parent,
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads((tmp_path / 'r' / 'summary.json').read_text())
    assert Path(doc['pass']['file']) == path.resolve()


def test_a_pass_that_cannot_start_the_filter_names_the_file_and_its_readings(short_pass, tmp_path):
    import re

    path, mission = short_pass
    text = mission.read_text()
    for name in ('star_tracker', 'sun', 'earth'):
        text = re.sub(rf'\[filter\.sensors\.{name}\]\n(?:[^\[].*\n|\n)*', '', text)
    assert '[filter.sensors.mag]' in text and '[filter.sensors.star_tracker]' not in text
    only_mag = tmp_path / 'mag.mission.toml'
    only_mag.write_text(text)
    out = run(
        'replay', str(path), '--config', str(only_mag), '--out', str(tmp_path / 'r'), '--quiet'
    )
    assert out.returncode == 1 and 'Traceback' not in out.stderr
    assert 'leo.mcap' in out.stderr and 'readings per sensor: mag' in out.stderr
