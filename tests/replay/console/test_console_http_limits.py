"""The console's HTTP server under half-open requests: 200 connections that send a partial
request hold at most ``MAX_REQUESTS`` threads, are dropped after the read timeout, and a real
request is answered meanwhile or right after."""

import json
import socket
import threading
import time
import urllib.request

import pytest

import replay.console.console_page as cp


@pytest.fixture
def console(tmp_path, monkeypatch):
    monkeypatch.setattr(cp._Handler, 'timeout', 1.0)
    (tmp_path / 'summary.json').write_text(json.dumps({'pass': {}}))
    (tmp_path / 'console.json').write_text('{}')
    server = cp.ConsoleServer(tmp_path, '127.0.0.1', 0, None)
    yield server
    server.close()


def test_half_open_requests_hold_at_most_the_cap_of_threads(console):
    before = threading.active_count()
    half = []
    for _ in range(200):
        s = socket.create_connection(('127.0.0.1', console.port))
        s.sendall(b'GET / HTTP/1.1\r\nHost: x\r\n')  # never the blank line that ends it
        half.append(s)
    time.sleep(0.5)
    assert threading.active_count() - before <= cp.MAX_REQUESTS
    assert console.httpd.dropped > 0  # beyond the cap: closed, not given a thread
    time.sleep(1.5)  # past the read timeout: the held ones are let go
    with urllib.request.urlopen(f'http://127.0.0.1:{console.port}/summary.json', timeout=5) as r:
        assert r.status == 200
    for s in half:
        s.close()
