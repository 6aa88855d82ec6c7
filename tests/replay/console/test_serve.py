"""``marmotte serve``: the replayed pass over the Foxglove WebSocket protocol, with playback control.

A client written here from the protocol (not the SDK's) subscribes to every channel, plays at
×10, seeks backwards and forwards, changes speed and pauses; every message it receives is
checked against the files being served, read independently with the mcap library.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from replay.console.pass_server import Player, load_recording, serve_paths
from tests.foxglove_ws_client import FoxgloveClient

pytestmark = pytest.mark.slow

PLAYING, PAUSED = 0, 1


@pytest.fixture(scope='module')
def served(planted):
    paths = serve_paths(Path(planted[2]['summary']).parent)
    recording = load_recording(paths)
    truth = {}
    for path in paths:
        with open(path, 'rb') as f:
            for _, ch, m in make_reader(f).iter_messages():
                truth[(ch.topic, m.log_time, bytes(m.data))] = (
                    truth.get((ch.topic, m.log_time, bytes(m.data)), 0) + 1
                )
    player = Player(recording, port=0)
    yield player, recording, truth, paths
    player.close()


def test_the_replay_and_the_recorded_pass_are_served(served):
    player, recording, _, paths = served
    assert [p.name for p in paths] == ['replay.mcap', 'leo.mcap']
    topics = {c[0] for c in recording.channels}
    assert {'/tf', '/attitude/reconstructed', '/events', '/imu/data', '/star_tracker'} <= topics
    assert player.port > 0 and player.server.port == player.port  # one listener


def test_play_seek_speed_and_pause(served):
    player, recording, truth, _ = served
    start, _end = recording.span
    client = FoxgloveClient(f'ws://127.0.0.1:{player.port}', len(recording.channels))
    try:
        info = client.server_info
        assert set(info['capabilities']) >= {'time', 'playbackControl'}
        assert info['dataStartTime']['sec'] * 10**9 + info['dataStartTime']['nsec'] == start
        # play at ×10 for a second and a half
        st = client.state_for(client.request(play=True, speed=10.0))
        assert st[0] == PLAYING and st[2] == pytest.approx(10.0)
        client.pump(1.5)
        first = list(client.got.messages)
        assert first and all(start <= t <= start + 20e9 for _, t, _ in first)
        # seek back to 5 s, then forward to 3000 s, still playing
        rid = client.request(play=True, speed=10.0, seek_ns=start + 5 * 10**9)
        back = client.state_for(rid)
        assert back[3] and back[1] == start + 5 * 10**9
        client.pump(0.5)
        rid = client.request(play=True, speed=50.0, seek_ns=start + 3000 * 10**9)
        fwd = client.state_for(rid)
        assert fwd[3] and fwd[2] == pytest.approx(50.0)
        client.pump(1.0)
        rid = client.request(play=False, speed=50.0)
        paused = client.state_for(rid)
        assert paused[0] == PAUSED
        at_pause = len(client.got.messages)
        client.pump(0.5)
    finally:
        client.close()
    msgs = client.got.messages
    # every message is one of the served files' own, bytes for bytes
    assert all((topic, t, data) in truth for topic, t, data in msgs)
    # Time never goes back on a channel except once, at the backward seek, and then to the seek
    # time (found in the data itself, not from the states)
    t = np.array([t for _, t, _ in msgs])
    restart = int(np.flatnonzero(t < np.maximum.accumulate(t) - 10**9)[0])
    assert t[restart] >= start + 5 * 10**9 and t[:restart].max() > start + 10 * 10**9
    forward = int(np.flatnonzero(t >= start + 3000 * 10**9)[0])
    assert restart < forward
    for a, b in ((0, restart), (restart, forward), (forward, len(t))):
        last = defaultdict(lambda: -1)
        for topic, when, _ in msgs[a:b]:
            assert when >= last[topic], topic
            last[topic] = when
    assert np.all(t[restart:forward] < start + 3000 * 10**9)
    assert np.all(t[forward:] >= start + 3000 * 10**9)
    # at ×50 for about a second, playback moved by about 50 s
    span = (t[forward:].max() - (start + 3000 * 10**9)) * 1e-9
    assert 25 < span < 80, span
    # paused: nothing new once the pause was answered (allowing the few already in flight)
    assert len(msgs) - at_pause < 50
    # and the server time tracks playback
    assert np.all(np.diff(client.got.times[: len(client.got.times) // 4]) >= 0)


def _serve(*args: str):
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, '-m', 'replay.cli', 'serve', *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    lines = [proc.stdout.readline(), proc.stdout.readline()]
    return proc, lines


def test_command_serves_until_interrupted_and_warns_off_loopback(planted):
    import signal

    replay_dir = str(Path(planted[2]['summary']).parent)
    proc, lines = _serve(replay_dir, '--port', '0', '--http-port', '0', '--play', '--speed', '20')
    try:
        assert lines[0].startswith('serving ') and 'replay.mcap' in lines[0]
        url = lines[1].split()[0]
        assert url.startswith('ws://127.0.0.1:')
        client = FoxgloveClient(url, 1)
        client.pump(1.0)
        client.close()
        assert client.server_info['name'] == 'marmotte' and client.got.messages
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    proc, lines = _serve(replay_dir, '--port', '0', '--http-port', '0', '--host', '0.0.0.0')
    try:
        assert lines[1].startswith('ws://0.0.0.0:')
    finally:
        proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=20)[1]
    assert 'warning: listening on 0.0.0.0' in err


def test_clients_beyond_the_cap_are_refused_and_a_freed_place_is_taken(served):
    from websockets.exceptions import InvalidStatus

    _, recording, _, _ = served
    small = Player(recording, port=0, max_clients=2)
    try:
        url = f'ws://127.0.0.1:{small.port}'
        first, second = FoxgloveClient(url, 1), FoxgloveClient(url, 1)
        with pytest.raises(InvalidStatus) as err:
            FoxgloveClient(url, 1)
        assert err.value.response.status_code == 503
        assert small.server.refused == 1
        first.close()
        import time

        time.sleep(0.3)  # the front sees the close
        third = FoxgloveClient(url, 1)
        assert third.server_info['name'] == 'marmotte'
        second.close()
        third.close()
    finally:
        small.close()


def test_a_step_while_paused_and_a_loop_at_the_end(served):
    from replay.console.pass_server import Recording

    _, full, truth, _ = served
    # the first minute of the pass: a loop at ×100 wraps in about 0.6 s, however busy the machine
    k = int(np.searchsorted(full.log_time_ns, full.span[0] + 60 * 10**9))
    recording = Recording(full.channels, full.log_time_ns[:k], full.channel[:k], full.data[:k])
    start, end = recording.span
    looping = Player(recording, port=0, loop=True, speed=100.0, playing=False)
    try:
        client = FoxgloveClient(f'ws://127.0.0.1:{looping.port}', len(recording.channels))
        # a step: paused, seek 0.1 s further; only what is at that instant comes
        at = start + 10 * 10**9
        st = client.state_for(client.request(play=False, speed=1.0, seek_ns=at))
        assert st[0] == PAUSED and st[3] and st[1] == at
        client.pump(0.5)
        n = len(client.got.messages)
        st = client.state_for(client.request(play=False, speed=1.0, seek_ns=at + 10**8))
        client.pump(0.5)
        stepped = client.got.messages[n:]
        assert stepped and {t for _, t, _ in stepped} == {at + 10**8}
        assert all(m in truth for m in stepped)
        # the loop: at the end, back to the start, said with a seek
        client.request(play=True, speed=100.0)
        client.pump(3.0)
        seeks = [s for s in client.got.states if s[3] and s[4] == '']
        assert seeks and seeks[0][1] == start
        t = np.array([t for _, t, _ in client.got.messages[n + len(stepped) :]])
        assert t.max() > end - 5 * 10**9 and np.any(np.diff(t) < -40 * 10**9)
        client.close()
    finally:
        looping.close()


def _damaged_copies(src: Path, d: Path) -> dict[str, Path]:
    data = src.read_bytes()
    out = {'empty': d / 'empty.mcap', 'cut': d / 'cut.mcap', 'flipped': d / 'flipped.mcap'}
    out['empty'].write_bytes(b'')
    out['cut'].write_bytes(data[: len(data) // 2])
    flipped = bytearray(data)
    mid = len(flipped) // 3
    flipped[mid : mid + 64] = bytes(b ^ 0xFF for b in flipped[mid : mid + 64])
    out['flipped'].write_bytes(bytes(flipped))
    return out


@pytest.mark.parametrize('kind', ['empty', 'cut', 'flipped'])
def test_serve_a_damaged_mcap_refuses_or_salvages_without_a_traceback(planted, tmp_path, kind):
    path = _damaged_copies(Path(planted[2]['mcap']), tmp_path)[kind]
    proc = (
        subprocess.run(
            [
                sys.executable,
                '-m',
                'replay.cli',
                'serve',
                str(path),
                '--port',
                '0',
                '--http-port',
                '-1',
            ],
            capture_output=True,
            text=True,
            timeout=20,
            check=False,
        )
        if kind == 'empty'
        else None
    )
    if proc is not None:
        assert proc.returncode == 1 and 'Traceback' not in proc.stderr and path.name in proc.stderr
        return
    warnings: list = []
    rec = load_recording([path], warnings)
    assert len(rec.data) > 0 and warnings  # what was readable is served, the loss is said
    assert any('offset' in str(w) or 'byte' in str(w) for w in warnings), [str(w) for w in warnings]


def test_a_recorded_pass_that_is_not_an_mcap_is_said_not_served(tmp_path, capsys):
    (tmp_path / 'replay.mcap').write_bytes(b'')
    table = tmp_path / 'tm.parquet'
    table.write_bytes(b'PAR1')
    (tmp_path / 'summary.json').write_text(json.dumps({'pass': {'file': str(table)}}))
    assert serve_paths(tmp_path) == [tmp_path / 'replay.mcap']
    assert 'the recorded pass tm.parquet is not an MCAP' in capsys.readouterr().err
