"""A minimal Foxglove WebSocket client for the tests (the protocol, spoken with ``websockets``).

Text frames are JSON (``serverInfo``, ``advertise``, ``status``); binary frames start with an
opcode: 1 message data (u32 subscription, u64 log time, payload), 2 time (u64), 5 playback
state (u8 status, u64 time, f32 speed, u8 did_seek, u32 length, request id). The client sends
``subscribe`` as JSON and playback requests as binary opcode 3 (u8 command 0 play / 1 pause,
f32 speed, u8 has seek, u64 seek time, u32 length, request id). All little-endian.
"""

from __future__ import annotations

import contextlib
import json
import struct
import time
from dataclasses import dataclass, field


@dataclass
class Received:
    """What the client has seen, in arrival order."""

    messages: list[tuple[str, int, bytes]] = field(default_factory=list)  # topic, log time, data
    states: list[tuple[int, int, float, bool, str, int]] = field(default_factory=list)
    times: list[int] = field(default_factory=list)
    # index into ``messages`` at which each playback state arrived
    state_at: list[int] = field(default_factory=list)


class FoxgloveClient:
    """Connect, subscribe to every advertised channel, send playback requests, collect."""

    def __init__(self, url: str, expect_channels: int, timeout: float = 10.0) -> None:
        from websockets.sync.client import connect

        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(
            connect(url, subprotocols=['foxglove.sdk.v1'], max_size=None, open_timeout=timeout)
        )
        self.server_info: dict = {}
        self.topics: dict[int, str] = {}
        self.got = Received()
        deadline = time.monotonic() + timeout
        while len(self.topics) < expect_channels and time.monotonic() < deadline:
            self._handle(self.ws.recv(timeout=max(deadline - time.monotonic(), 0.1)))
        self._by_sub = dict(enumerate(self.topics))
        subs = [{'id': i, 'channelId': cid} for i, cid in self._by_sub.items()]
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
        self._n = 0

    def _handle(self, frame) -> None:
        if isinstance(frame, str):
            doc = json.loads(frame)
            if doc['op'] == 'serverInfo':
                self.server_info = doc
            elif doc['op'] == 'advertise':
                self.topics.update({c['id']: c['topic'] for c in doc['channels']})
            return
        op = frame[0]
        if op == 1:
            sub, log_time = struct.unpack_from('<IQ', frame, 1)
            self.got.messages.append((self.topics[self._by_sub[sub]], log_time, bytes(frame[13:])))
        elif op == 2:
            self.got.times.append(struct.unpack_from('<Q', frame, 1)[0])
        elif op == 5:
            status = frame[1]
            t, speed = struct.unpack_from('<Qf', frame, 2)
            did_seek = bool(frame[14])
            (n,) = struct.unpack_from('<I', frame, 15)
            rid = bytes(frame[19 : 19 + n]).decode()
            self.got.states.append((status, t, speed, did_seek, rid, len(self.got.messages)))
            self.got.state_at.append(len(self.got.messages))

    def request(self, *, play: bool, speed: float, seek_ns: int | None = None) -> str:
        """Send a playback request; returns its id."""
        self._n += 1
        rid = f'r{self._n}'.encode()
        self.ws.send(
            struct.pack(
                '<BBfBQI', 3, 0 if play else 1, speed, seek_ns is not None, seek_ns or 0, len(rid)
            )
            + rid
        )
        return rid.decode()

    def pump(self, seconds: float) -> None:
        """Receive for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                self._handle(self.ws.recv(timeout=left))
            except TimeoutError:
                break

    def state_for(self, rid: str) -> tuple:
        """The playback state answering request ``rid`` (waits up to 5 s)."""
        end = time.monotonic() + 5
        while time.monotonic() < end:
            for st in self.got.states:
                if st[4] == rid:
                    return st
            self.pump(0.05)
        msg = f'no playback state for {rid}'
        raise TimeoutError(msg)

    def close(self) -> None:
        self._stack.close()
