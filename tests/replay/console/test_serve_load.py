"""``marmotte serve`` under load: 20 clients for 60 s, one of them deliberately slow.

The server runs as its own process (as an operator would start it), playing the 90-minute
pass at ×10 in a loop; the fast clients must keep receiving at that speed, and the server's
resident memory must stay within 200 MB of its idle size however slow the slow client is.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.foxglove_ws_client import FoxgloveClient

pytestmark = pytest.mark.slow

DURATION_S = 60.0
SPEED = 10.0


def _rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024
    raise RuntimeError('no VmRSS')


def test_twenty_clients_one_slow_for_a_minute(planted, capsys):
    replay_dir = str(Path(planted[2]['summary']).parent)
    proc = subprocess.Popen(
        [sys.executable, '-m', 'replay.cli', 'serve', replay_dir, '--port', '0', '--http-port', '0', '--play',
         '--loop', '--speed', str(SPEED), '--backlog', '2048'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        proc.stdout.readline()
        url = proc.stdout.readline().split()[0]
        time.sleep(1.0)
        idle = _rss_mb(proc.pid)
        clients = [FoxgloveClient(url, 1) for _ in range(20)]
        stop = threading.Event()
        peak = [idle]

        def fast(c):
            while not stop.is_set():
                c.pump(0.5)

        def slow(c):
            while not stop.is_set():
                with contextlib.suppress(TimeoutError):
                    c.ws.recv(timeout=1.0)  # one frame at a time, half a second apart
                time.sleep(0.5)

        threads = [threading.Thread(target=fast, args=(c,)) for c in clients[1:]]
        threads.append(threading.Thread(target=slow, args=(clients[0],)))
        a = time.monotonic()
        for th in threads:
            th.start()
        while time.monotonic() - a < DURATION_S:
            time.sleep(2.0)
            peak[0] = max(peak[0], _rss_mb(proc.pid))
        stop.set()
        for th in threads:
            th.join(timeout=10)
        wall = time.monotonic() - a
        for c in clients:
            c.close()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    spans = []
    for c in clients[1:]:
        t = [m[1] for m in c.got.messages]
        assert t, 'a fast client received nothing'
        spans.append(len(c.got.messages))
    # messages per second each fast client took in: the slowest of them, against the median
    rates = sorted(n / wall for n in spans)
    with capsys.disabled():
        print(
            f'\n20 clients for {wall:.0f} s at ×{SPEED:g}: fast clients {rates[0]:.0f}–{rates[-1]:.0f} msg/s '
            f'(median {rates[len(rates) // 2]:.0f}); server RSS idle {idle:.0f} MB, peak {peak[0]:.0f} MB'
        )
    assert rates[0] > 0.8 * rates[len(rates) // 2]  # nobody is held back by the slow one
    # ×10 over the 90-minute pass is about 10 × 110 messages per second of pass time
    assert rates[len(rates) // 2] > 0.5 * SPEED * 100
    assert peak[0] - idle < 200
