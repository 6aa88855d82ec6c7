"""The capped TCP front before the console's WebSocket server, against a websockets echo server."""

from __future__ import annotations

import threading

import pytest

from replay.console.connection_limit import ConnectionLimiter

websockets = pytest.importorskip('websockets')
from websockets.exceptions import InvalidStatus  # noqa: E402
from websockets.sync.client import connect  # noqa: E402
from websockets.sync.server import serve  # noqa: E402


@pytest.fixture
def echo_port():
    def echo(connection):
        for message in connection:
            connection.send(message)

    server = serve(echo, '127.0.0.1', 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server.socket.getsockname()[1]
    finally:
        server.shutdown()
        thread.join(timeout=5)


def test_every_client_beyond_the_cap_gets_a_503_not_a_reset(echo_port):
    front = ConnectionLimiter(
        '127.0.0.1', 0, echo_port, max_clients=1, max_buffer_bytes=1 << 20
    )  # fmt: skip
    url = f'ws://127.0.0.1:{front.port}'
    try:
        with connect(url, open_timeout=5) as held:
            held.send('through the front')
            assert held.recv(timeout=5) == 'through the front'
            # A reset instead of the response (the front closing with the request unread)
            # raised ConnectionClosedError here about once in a few hundred tries.
            for _ in range(200):
                with pytest.raises(InvalidStatus) as err:
                    connect(url, open_timeout=5)
                assert err.value.response.status_code == 503
            assert front.refused == 200
        # the place held is freed once the front sees the close
        for _ in range(50):
            try:
                with connect(url, open_timeout=5) as again:
                    again.send('after')
                    assert again.recv(timeout=5) == 'after'
                break
            except InvalidStatus:
                threading.Event().wait(0.05)
        else:
            pytest.fail('the freed place was never given to a new client')
    finally:
        front.close()


def test_the_front_reports_a_port_in_use():
    first = ConnectionLimiter('127.0.0.1', 0, 1, max_clients=1, max_buffer_bytes=1024)
    try:
        with pytest.raises(OSError, match='address already in use'):
            ConnectionLimiter('127.0.0.1', first.port, 1, max_clients=1, max_buffer_bytes=1024)
    finally:
        first.close()


@pytest.fixture
def sdk_echo_port():
    """An echo server that speaks only the SDK's subprotocol name, as foxglove-sdk does."""

    def echo(connection):
        for message in connection:
            connection.send(message)

    server = serve(echo, '127.0.0.1', 0, subprotocols=['foxglove.sdk.v1'])
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server.socket.getsockname()[1]
    finally:
        server.shutdown()
        thread.join(timeout=5)


def test_idle_connections_do_not_hold_the_places(echo_port, monkeypatch):
    """32 sockets that never send a byte, a cap of 2: a real client is served at once, and
    the idle ones are closed after the handshake timeout."""
    import socket
    import time

    import replay.console.connection_limit as cl

    monkeypatch.setattr(cl, 'HANDSHAKE_TIMEOUT_S', 1.0)
    front = ConnectionLimiter('127.0.0.1', 0, echo_port, max_clients=2, max_buffer_bytes=1 << 20)
    idle = [socket.create_connection(('127.0.0.1', front.port)) for _ in range(32)]
    try:
        start = time.monotonic()
        with connect(f'ws://127.0.0.1:{front.port}', open_timeout=15) as real:
            real.send('hello')
            assert real.recv(timeout=5) == 'hello'
        assert time.monotonic() - start < 15
        deadline = time.monotonic() + 10
        while front.idle_closed < 32 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert front.idle_closed >= 32 and front.pending == 0
        for s in idle:  # each was closed by the front: reading gives end of file
            s.settimeout(5)
            assert s.recv(16) == b''
    finally:
        for s in idle:
            s.close()
        front.close()


def test_too_many_pending_connections_evict_the_oldest(echo_port):
    import socket

    from replay.console.connection_limit import PENDING_PER_CLIENT

    front = ConnectionLimiter('127.0.0.1', 0, echo_port, max_clients=1, max_buffer_bytes=1 << 20)
    idle = [
        socket.create_connection(('127.0.0.1', front.port)) for _ in range(PENDING_PER_CLIENT + 4)
    ]
    try:
        idle[0].settimeout(5)
        assert idle[0].recv(16) == b''  # the oldest, evicted without waiting for its timeout
        with connect(f'ws://127.0.0.1:{front.port}', open_timeout=5) as real:
            real.send('in')
            assert real.recv(timeout=5) == 'in'
    finally:
        for s in idle:
            s.close()
        front.close()


def test_the_former_protocol_name_is_accepted(sdk_echo_port):
    front = ConnectionLimiter(
        '127.0.0.1', 0, sdk_echo_port, max_clients=2, max_buffer_bytes=1 << 20
    )
    try:
        with connect(
            f'ws://127.0.0.1:{front.port}', subprotocols=['foxglove.websocket.v1'], open_timeout=5
        ) as ws:
            assert ws.subprotocol == 'foxglove.websocket.v1'
            ws.send('old name')
            assert ws.recv(timeout=5) == 'old name'
        with connect(
            f'ws://127.0.0.1:{front.port}', subprotocols=['foxglove.sdk.v1'], open_timeout=5
        ) as ws:
            assert ws.subprotocol == 'foxglove.sdk.v1'
    finally:
        front.close()


def test_rename_protocol_touches_only_its_header():
    from replay.console.connection_limit import rename_protocol

    head = b'GET / HTTP/1.1\r\nHost: x\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n'
    out, done = rename_protocol(head, b'foxglove.websocket.v1', b'foxglove.sdk.v1')
    assert done and out == head.replace(b'foxglove.websocket.v1', b'foxglove.sdk.v1')
    both = head.replace(b'foxglove.websocket.v1', b'foxglove.websocket.v1, foxglove.sdk.v1')
    assert rename_protocol(both, b'foxglove.websocket.v1', b'foxglove.sdk.v1') == (both, False)
