"""The console's Foxglove WebSocket server: its frames against foxglove-sdk's, and its bounds.

The reference for the wire format is foxglove-sdk's own server, started here with the same
channels: what a client receives from both (server info, advertise, message data, time,
playback states, error statuses) and how both read the same playback request must agree.
"""

from __future__ import annotations

import json
import os
import socket
import struct
import threading
import time
from pathlib import Path

import pytest

from replay.console import foxglove_wire as wire
from replay.console.foxglove_server import FoxgloveServer

websockets = pytest.importorskip('websockets')
from websockets.exceptions import InvalidStatus  # noqa: E402
from websockets.sync.client import connect  # noqa: E402

CHANNELS = [
    wire.ChannelSpec('/pose', 'protobuf', 'foxglove.Log', 'protobuf', bytes(range(40))),
    wire.ChannelSpec('/j', 'json', 'X', 'jsonschema', b'{"type":"object"}'),
    wire.ChannelSpec('/r', 'cdr', 'std_msgs/msg/String', 'ros2msg', b'string data'),
]
RANGE = (1_000_000_123, 5_000_000_456)


class _Requests:
    def __init__(self) -> None:
        self.seen: list = []

    def __call__(self, request: wire.PlaybackRequest) -> wire.PlaybackState:
        self.seen.append(request)
        return wire.PlaybackState(wire.PLAYING, 123, 2.0, True, request.request_id)


def _ours(**bounds):
    requests = _Requests()
    kw = {'max_clients': 4, 'max_buffer_bytes': 1 << 20, 'backlog': 1024} | bounds
    server = FoxgloveServer(
        CHANNELS, name='x', host='127.0.0.1', port=0, time_range=RANGE, on_playback=requests, **kw
    )
    return server, requests


def _sdks():
    """foxglove-sdk's server with the same channels, its channels and the requests it got.

    The channels hold their context: collected, it would close them and none be advertised.
    """
    foxglove = pytest.importorskip('foxglove')
    from foxglove.websocket import Capability, PlaybackState, PlaybackStatus, ServerListener

    ctx = foxglove.Context()
    channels = [
        foxglove.Channel(
            c.topic,
            message_encoding=c.encoding,
            context=ctx,
            schema=foxglove.Schema(name=c.schema_name, encoding=c.schema_encoding, data=c.schema),
        )
        for c in CHANNELS
    ]
    seen = []

    class Listener(ServerListener):
        def on_playback_control_request(self, request):
            seen.append(request)
            return PlaybackState(PlaybackStatus.Playing, 123, 2.0, True, request.request_id)

    server = foxglove.start_server(
        name='x', host='127.0.0.1', port=0, context=ctx, server_listener=Listener(),
        capabilities=[Capability.Time, Capability.PlaybackControl], playback_time_range=RANGE,
    )  # fmt: skip
    return server, (channels, ctx), seen


def _drain(ws, seconds: float = 0.5) -> list:
    out = []
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        try:
            out.append(ws.recv(timeout=left))
        except TimeoutError:
            break
    return out


def _session(port: int, log, request: bytes) -> tuple[dict, dict, list]:
    """Connect, subscribe to /pose and /r, have ``log`` send, send ``request``; the frames."""
    with connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1']) as ws:
        info, adv = json.loads(ws.recv(timeout=5)), json.loads(ws.recv(timeout=5))
        ids = {c['topic']: c['id'] for c in adv['channels']}  # the SDK numbers channels per process
        subs = [{'id': 7, 'channelId': ids['/pose']}, {'id': 9, 'channelId': ids['/r']}]
        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
        time.sleep(0.3)
        log()
        time.sleep(0.3)
        ws.send(request)
        return info, adv, _drain(ws)


def test_the_frames_are_foxglove_sdks():
    request = struct.pack('<BBfBQI', 3, 0, 2.5, 1, 3_000_000_789, 4) + 'r1é'.encode()
    sdk, (sdk_channels, _ctx), sdk_seen = _sdks()
    try:

        def sdk_log():
            sdk_channels[0].log(b'hello', log_time=5)
            sdk_channels[2].log(b'\x00\x01', log_time=2**40 + 3)
            sdk.broadcast_time(77)

        sdk_info, sdk_adv, sdk_frames = _session(sdk.port, sdk_log, request)
    finally:
        sdk.stop()
    ours, our_seen = _ours()
    try:

        def our_log():
            ours.log_batch([0, 2], [5, 2**40 + 3], [b'hello', b'\x00\x01'])
            ours.broadcast_time(77)

        info, adv, frames = _session(ours.port, our_log, request)
    finally:
        ours.close()
    for key in ('op', 'capabilities', 'dataStartTime', 'dataEndTime', 'name'):
        assert info[key] == sdk_info[key], key

    def by_topic(doc):
        return {c['topic']: {k: v for k, v in c.items() if k != 'id'} for c in doc['channels']}

    assert adv['op'] == sdk_adv['op'] and by_topic(adv) == by_topic(sdk_adv)
    # the same frames (the SDK queues time and data apart, so their order may differ)
    assert sorted(f for f in frames if isinstance(f, bytes)) == sorted(
        f for f in sdk_frames if isinstance(f, bytes)
    )
    assert len(frames) == 4  # two messages, the time, the state
    (theirs,), (mine,) = sdk_seen, our_seen.seen
    assert mine == wire.PlaybackRequest(True, 2.5, 3_000_000_789, 'r1é')
    assert theirs.seek_time == mine.seek_ns and theirs.request_id == mine.request_id
    assert theirs.playback_speed == pytest.approx(mine.speed)


def test_the_playback_state_and_request_layouts_as_the_sdk_writes_them():
    # bytes sent by foxglove-sdk 0.30.3 for PlaybackState(Ended, 2000, 1.0, False, None) and
    # for (Playing, 123, 2.0, True, 'r1'), read off the wire
    ended = b'\x05\x03\xd0\x07\x00\x00\x00\x00\x00\x00\x00\x00\x80?\x00\x00\x00\x00\x00'
    assert wire.playback_state_frame(wire.PlaybackState(wire.ENDED, 2000, 1.0, False)) == ended
    playing = b'\x05\x00{\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00@\x01\x02\x00\x00\x00r1'
    assert (
        wire.playback_state_frame(wire.PlaybackState(wire.PLAYING, 123, 2.0, True, 'r1')) == playing
    )
    for bad in (b'\x03\x00', struct.pack('<BBfBQI', 3, 7, 1.0, 0, 0, 0),
                struct.pack('<BBfBQI', 3, 0, 1.0, 0, 0, 9) + b'ab', struct.pack('<BBfBQI', 3, 0, 1.0, 0, 0, 1) + b'\xff'):  # fmt: skip
        with pytest.raises(ValueError, match='playback'):
            wire.parse_playback_request(bad)


def test_invalid_requests_are_answered_with_a_status_as_the_sdk_does():
    ours, _ = _ours()
    try:
        with connect(f'ws://127.0.0.1:{ours.port}', subprotocols=['foxglove.sdk.v1']) as ws:
            _drain(ws, 0.3)
            subs = [
                {'id': 7, 'channelId': 1},
                {'id': 7, 'channelId': 2},
                {'id': 8, 'channelId': 99},
            ]
            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
            for frame in ('not json', json.dumps({'op': 'bogus'}), b'\x09abc', b'', b'\x03\x00'):
                ws.send(frame)
            got = [json.loads(f) for f in _drain(ws)]
        assert all(g['op'] == 'status' and g['level'] == 2 for g in got) and len(got) == 7
        text = ' '.join(g['message'] for g in got)
        assert 'Subscription ID was already used: 7' in text and 'Unknown channel ID: 99' in text
        assert ours.invalid_frames == 7
    finally:
        ours.close()


def _listening_inodes() -> set[int]:
    """Inodes of the TCP sockets in LISTEN state on this machine (IPv4 and IPv6)."""
    out = set()
    for table in ('/proc/net/tcp', '/proc/net/tcp6'):
        with open(table) as f:
            next(f)
            out |= {int(r.split()[9]) for r in f if r.split()[3] == '0A'}
    return out


def _own_socket_inodes() -> set[int]:
    out = set()
    for fd in os.listdir('/proc/self/fd'):
        try:
            target = os.readlink(f'/proc/self/fd/{fd}')
        except OSError:
            continue
        if target.startswith('socket:['):
            out.add(int(target[8:-1]))
    return out


@pytest.mark.skipif(not Path('/proc/net/tcp').exists(), reason='Linux /proc needed')
def test_the_player_listens_on_one_port_and_the_cap_is_enforced_there():
    """No second listener (as foxglove-sdk's was behind a capping front) that a local process
    could reach without the cap."""
    import numpy as np

    from replay.console.pass_server import Player, Recording

    recording = Recording(
        [(c.topic, c.encoding, c.schema_name, c.schema_encoding, c.schema) for c in CHANNELS],
        np.array([10**9, 2 * 10**9], np.int64), np.array([0, 2], np.int32), [b'a', b'b'],
    )  # fmt: skip
    before = _own_socket_inodes() & _listening_inodes()
    player = Player(recording, port=0, max_clients=1)
    ours = player.server
    try:
        listening = (_own_socket_inodes() & _listening_inodes()) - before
        assert len(listening) == 1
        url = f'ws://127.0.0.1:{player.port}'
        # the held client reads nothing while the player keeps sending: a queue deep enough
        # that its reader never pauses (websockets 14.0's sync client deadlocks closing a
        # connection paused by its flow control: seen once, the oldest-versions run hung)
        unread = {'subprotocols': ['foxglove.sdk.v1'], 'open_timeout': 5, 'max_queue': 4096}
        with connect(url, **unread) as held:
            assert json.loads(held.recv(timeout=5))['op'] == 'serverInfo'
            for _ in range(100):
                with pytest.raises(InvalidStatus) as err:
                    connect(url, subprotocols=['foxglove.sdk.v1'], open_timeout=5)
                assert err.value.response.status_code == 503
            assert ours.refused == 100
        for _ in range(100):  # the place held is freed once the server sees the close
            try:
                with connect(url, **unread) as again:
                    assert json.loads(again.recv(timeout=5))['op'] == 'serverInfo'
                break
            except InvalidStatus:
                time.sleep(0.05)
        else:
            pytest.fail('the freed place was never given to a new client')
    finally:
        player.close()


def _closed_by_peer(s: socket.socket) -> bool:
    """Whether the other end closed the socket (end of file or a reset) within 5 s."""
    s.settimeout(5)
    try:
        return s.recv(16) == b''
    except ConnectionResetError:
        return True


def test_idle_connections_do_not_hold_the_places(monkeypatch):
    """32 sockets that never send a byte, a cap of 2: a real client is served at once, and
    the idle ones are closed after the handshake timeout."""
    import replay.console.foxglove_server as fs

    monkeypatch.setattr(fs, 'HANDSHAKE_TIMEOUT_S', 1.0)
    ours, _ = _ours(max_clients=2)
    idle = [socket.create_connection(('127.0.0.1', ours.port)) for _ in range(32)]
    try:
        start = time.monotonic()
        with connect(
            f'ws://127.0.0.1:{ours.port}', subprotocols=['foxglove.sdk.v1'], open_timeout=15
        ) as real:
            assert json.loads(real.recv(timeout=5))['op'] == 'serverInfo'
        assert time.monotonic() - start < 15
        deadline = time.monotonic() + 10
        while ours.idle_closed < 32 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert ours.idle_closed >= 32 and ours.pending == 0
        assert all(_closed_by_peer(s) for s in idle)
    finally:
        for s in idle:
            s.close()
        ours.close()


def test_too_many_pending_connections_evict_the_oldest():
    from replay.console.foxglove_server import PENDING_PER_CLIENT

    ours, _ = _ours(max_clients=1)
    idle = [
        socket.create_connection(('127.0.0.1', ours.port)) for _ in range(PENDING_PER_CLIENT + 4)
    ]
    try:
        assert _closed_by_peer(idle[0])  # the oldest, evicted without waiting for its timeout
        with connect(
            f'ws://127.0.0.1:{ours.port}', subprotocols=['foxglove.sdk.v1'], open_timeout=5
        ) as real:
            assert json.loads(real.recv(timeout=5))['op'] == 'serverInfo'
    finally:
        for s in idle:
            s.close()
        ours.close()


def test_both_protocol_names_are_accepted():
    ours, _ = _ours()
    try:
        url = f'ws://127.0.0.1:{ours.port}'
        for offered, chosen in ((['foxglove.websocket.v1'], 'foxglove.websocket.v1'),
                                (['foxglove.websocket.v1', 'foxglove.sdk.v1'], 'foxglove.sdk.v1'),
                                (['foxglove.sdk.v1'], 'foxglove.sdk.v1')):  # fmt: skip
            with connect(url, subprotocols=offered, open_timeout=5) as ws:
                assert ws.subprotocol == chosen
                assert json.loads(ws.recv(timeout=5))['op'] == 'serverInfo'
        with pytest.raises(InvalidStatus) as err:
            connect(url, subprotocols=['something.else'], open_timeout=5)
        assert err.value.response.status_code == 400
    finally:
        ours.close()


def test_a_client_that_reads_nothing_loses_its_oldest_data_not_the_states():
    """10 MB sent to a client that does not read, 256 kB bound: what is queued stays within
    the bound, data is dropped oldest first, and the playback state sent last still comes."""
    ours, _ = _ours(max_buffer_bytes=256 << 10, backlog=100_000)
    try:
        with connect(
            f'ws://127.0.0.1:{ours.port}', subprotocols=['foxglove.sdk.v1'], max_size=None
        ) as ws:
            ws.recv(timeout=5), ws.recv(timeout=5)
            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': 1, 'channelId': 1}]}))
            time.sleep(0.2)
            payload = bytes(10_000)
            for k in range(1000):
                ours.log_batch([0], [k], [payload])
            ours.broadcast_playback_state(wire.PlaybackState(wire.PAUSED, 999, 1.0, False, 'last'))
            time.sleep(0.5)
            (client,) = ours._clients
            assert client.queued_bytes <= 256 << 10 and ours.dropped > 0
            frames = _drain(ws, 1.0)
        times = [struct.unpack_from('<Q', f, 5)[0] for f in frames if f[0] == 1]
        assert times == sorted(times) and times[-1] == 999  # the newest kept, in order
        assert len(times) < 1000 and frames[-1][0] == wire.PLAYBACK_STATE
    finally:
        ours.close()


def test_a_port_in_use_is_an_oserror():
    first, _ = _ours()
    try:
        with pytest.raises(OSError, match='address already in use'):
            FoxgloveServer(
                CHANNELS, name='x', host='127.0.0.1', port=first.port, time_range=RANGE,
                on_playback=_Requests(), max_clients=1, max_buffer_bytes=1024, backlog=8,
            )  # fmt: skip
    finally:
        first.close()


def test_a_flood_of_invalid_frames_is_counted_and_its_log_rate_limited(capfd):
    from replay.console.log_rate import quiet_server_logging

    limit = quiet_server_logging(burst=5, window_s=60.0)
    ours, _ = _ours()
    try:
        with connect(f'ws://127.0.0.1:{ours.port}', subprotocols=['foxglove.sdk.v1']) as ws:
            answers: list = []  # read as they come: a client that reads nothing is another test
            reader = threading.Thread(target=lambda: answers.extend(_drain(ws, 5.0)))
            reader.start()
            for _ in range(2000):
                ws.send(b'\x09')
            reader.join()
        assert len(answers) == 2002  # the server info, the advertise, a status for each
    finally:
        ours.close()
        import logging

        for h in list(logging.getLogger('marmotte.serve').handlers):
            logging.getLogger('marmotte.serve').removeHandler(h)
    assert ours.invalid_frames == 2000 and limit.suppressed == 1995
    assert capfd.readouterr().err.count('invalid message') == 5


def _drain_until_closed(ws) -> None:
    for _ in range(10):
        ws.recv(timeout=5)


def test_close_ends_the_thread():
    ours, _ = _ours()
    with connect(f'ws://127.0.0.1:{ours.port}', subprotocols=['foxglove.sdk.v1']) as ws:
        ws.recv(timeout=5)
        ours.close()
        assert not ours._thread.is_alive()
        with pytest.raises(websockets.exceptions.ConnectionClosed):
            _drain_until_closed(ws)
    assert not any(t.name == 'marmotte-ws' and t.is_alive() for t in threading.enumerate())
