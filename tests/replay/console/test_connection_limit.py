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
