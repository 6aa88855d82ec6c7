"""Every subcommand on damaged logs and random mission files, as separate processes.

Inputs: a 300 s simulated pass cut at 60 %, with bytes flipped in three places, replaced by
random bytes, cut to its magic, and empty; catalogs that are no catalogs; random mission
files (hypothesis, the documents of ``test_mission_fuzz``). The only outcomes: exit 0–4 and,
on failure, one line on stderr naming the input; never a traceback; every process done within
60 s and under 2 GB resident (``serve`` runs 8 s, then Ctrl-C must end it cleanly).
"""

from __future__ import annotations

import contextlib
import io
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from replay.cli import main
from replay.simulation.pass_writer import write_pass
from tests.ingest.packet_builder import IMU_LAYOUT, STAR_CSV, ImuSample, imu_packet
from tests.replay.cli.test_mission_fuzz import _literal, documents

TIME_LIMIT_S = 60
MEMORY_LIMIT_KB = 2 * 1024 * 1024
pytestmark = pytest.mark.slow


def _damaged(good: Path, out: Path) -> dict[str, Path]:
    data = good.read_bytes()
    rng = np.random.default_rng(11)
    flipped = bytearray(data)
    for at in (len(data) // 5, len(data) // 2, 4 * len(data) // 5):
        flipped[at : at + 200] = bytes(b ^ 0x5A for b in flipped[at : at + 200])
    variants = {
        'cut': data[: int(0.6 * len(data))],
        'flipped': bytes(flipped),
        'random': rng.integers(0, 256, len(data), dtype=np.uint8).tobytes(),
        'magic': data[:8],
        'empty': b'',
    }
    paths = {}
    for name, blob in variants.items():
        paths[name] = out / f'{name}.mcap'
        paths[name].write_bytes(blob)
    return paths


@pytest.fixture(scope='module')
def corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp('fuzz')
    good, mission, _ = write_pass('leo', d / 'leo.mcap', planted=(), duration_s=300.0)
    return d, mission, _damaged(good, d)


# Runs the command as its only child and prints that child's peak resident size (KiB) on a
# last stderr line: RUSAGE_CHILDREN of the test process itself would be the peak of every
# process the session ever reaped (a browser, a Dask worker), not this command's.
_MEASURED = (
    'import resource, subprocess, sys\n'
    'code = subprocess.run(sys.argv[1:]).returncode\n'
    'print("MAXRSS_KB", resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr)\n'
    'sys.exit(code)\n'
)


def _check(proc_args: list[str], names: tuple[str, ...], cwd: Path) -> None:
    """Run one command; on failure its one line must name one of ``names``."""
    start = time.monotonic()
    out = subprocess.run(
        [sys.executable, '-c', _MEASURED, sys.executable, '-m', 'replay.cli', *proc_args],
        capture_output=True, text=True, check=False, cwd=cwd, timeout=TIME_LIMIT_S,
    )  # fmt: skip
    took = time.monotonic() - start
    *rest, last = out.stderr.rstrip('\n').split('\n')
    assert last.startswith('MAXRSS_KB '), out.stderr
    peak_kb = int(last.split()[1])
    err = '\n'.join(rest)
    assert out.returncode in (0, 1, 2, 3, 4), (proc_args, out.returncode, err)
    assert 'Traceback' not in err, (proc_args, err)
    if out.returncode:
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and any(n in lines[0] for n in names), (proc_args, err)
    assert took < TIME_LIMIT_S
    assert peak_kb < MEMORY_LIMIT_KB, (proc_args, peak_kb)


@pytest.mark.parametrize('variant', ['cut', 'flipped', 'random', 'magic', 'empty'])
def test_log_commands_on_a_damaged_log(corpus, variant, tmp_path):
    _, mission, logs = corpus
    log = logs[variant]
    names = (log.name, mission.name)
    _check(['inspect', str(log)], names, tmp_path)
    _check(['export', str(log), '--topic', '/imu/data', '-o', str(tmp_path / 'x')], names, tmp_path)
    args = ['replay', str(log), '--config', str(mission), '-o', str(tmp_path / 'r'), '--quiet']
    _check(args, names, tmp_path)
    args = ['reconstruct', str(log), '--config', str(mission), '-o', str(tmp_path / 'c')]
    _check(args, names, tmp_path)
    _check(['convert', str(log), '-o', str(tmp_path / 'c.bag')], names, tmp_path)


def _packet_corpus(d: Path) -> dict[str, Path]:
    (d / 'layout.toml').write_text(IMU_LAYOUT)
    (d / 'star.csv').write_text(STAR_CSV)
    t0 = 1_767_225_600_000_000_000
    good = b''.join(
        imu_packet(i, ImuSample(t0 + i * 10**8, (0.1, 0.2, 0.3), i)) for i in range(200)
    )
    rng = np.random.default_rng(11)
    flipped = bytearray(good)
    for at in rng.integers(0, len(good), 40).tolist():
        flipped[at] ^= 0xFF
    variants = {
        'cut': good[: len(good) // 2 + 5], 'flipped': bytes(flipped), 'empty': b'',
        'random': rng.integers(0, 256, 4000, dtype=np.uint8).tobytes(),
    }  # fmt: skip
    out = {}
    for name, data in variants.items():
        out[name] = d / f'{name}.bin'
        out[name].write_bytes(data)
    return out


@pytest.mark.parametrize('variant', ['cut', 'flipped', 'random', 'empty'])
def test_packet_commands_on_damaged_packets(variant, tmp_path):
    log = _packet_corpus(tmp_path)[variant]
    layout = str(tmp_path / 'layout.toml')
    names = (log.name, 'layout.toml')
    _check(['inspect', str(log), '--layout', layout], names, tmp_path)
    out = str(tmp_path / 'x')
    _check(['export', str(log), '--layout', layout, '--topic', 'imu', '-o', out], names, tmp_path)
    _check(
        ['convert', str(log), '--layout', layout, '-o', str(tmp_path / 'p.mcap')], names, tmp_path
    )


@pytest.mark.parametrize('variant', ['cut', 'random'])
def test_archive_and_trend_on_damaged_inputs(corpus, variant, tmp_path):
    _, mission, logs = corpus
    passes = tmp_path / 'passes'
    passes.mkdir()
    shutil.copy(logs[variant], passes / logs[variant].name)
    args = ['archive', str(passes), '--config', str(mission), '-o', str(tmp_path / 'cat')]
    _check([*args, '--workers', '1', '--quiet'], ('passes', mission.name), tmp_path)
    not_a_catalog = tmp_path / 'nocat'
    not_a_catalog.mkdir()
    (not_a_catalog / 'passes.parquet').write_bytes(logs[variant].read_bytes()[:4096])
    _check(['trend', str(not_a_catalog), '-o', str(tmp_path / 't.html')], ('nocat',), tmp_path)


@pytest.mark.parametrize('variant', ['cut', 'flipped', 'random', 'empty'])
def test_serve_on_a_damaged_log_refuses_or_serves_and_stops_on_ctrl_c(corpus, variant, tmp_path):
    _, _, logs = corpus
    log = logs[variant]
    proc = subprocess.Popen(
        [sys.executable, '-m', 'replay.cli', 'serve', str(log), '--port', '0'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    try:
        _, err = proc.communicate(timeout=8)
        stopped = False
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
        stopped = True
    assert 'Traceback' not in err, err
    if stopped:
        # Ctrl-C is how a server is stopped: a clean exit, or 130 if it was still starting
        assert proc.returncode in (0, 130), (proc.returncode, err)
    else:
        assert proc.returncode in (0, 1, 2, 3, 4), (proc.returncode, err)
        if proc.returncode:
            lines = [line for line in err.splitlines() if line.strip()]
            assert len(lines) == 1 and log.name in lines[0], err


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=documents, command=st.sampled_from(['plan', 'reconstruct']))
def test_random_mission_files_for_plan_and_reconstruct(corpus, doc, command):
    d, _, _ = corpus
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        mission = tmp / 'm.toml'
        mission.write_text(
            '\n'.join(
                f'[{table}]\n' + ''.join(f'{k} = {_literal(v)}\n' for k, v in keys.items() if k)
                for table, keys in doc.items()
            )
        )
        args = [command, '--config', str(mission), '-o', str(tmp / 'out.json')]
        if command == 'reconstruct':
            args.insert(1, str(d / 'leo.mcap'))
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(args)
        text = err.getvalue()
        assert code in (0, 1, 2, 3, 4), (code, text)
        assert 'Traceback' not in text
        if code:
            assert text.count('\n') == 1 and ('m.toml' in text or 'leo.mcap' in text), text
