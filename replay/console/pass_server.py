"""``marmotte serve``: a replayed pass played to Foxglove WebSocket clients, with playback control.

The messages of the replay's ``replay.mcap`` (frames, poses, residuals, errors, bias, events)
and, when it is an MCAP, of the recorded pass itself are loaded once, in log-time order, and
played by one thread on a Foxglove WebSocket server (``replay.console.foxglove_server``) that
advertises the ``time`` and ``playbackControl`` capabilities. Playback time advances at ``speed`` × wall time; each tick
sends every message whose log time has come (never a message outside the pass's range) and
the server time. A client's playback request plays, pauses, changes the speed or seeks; after
a seek the playback state carries ``did_seek`` (the protocol's clear), and messages resume at
the seek time, so no channel ever goes back in time without it. At the end of the data the
player stops (``Ended``) or, with ``loop``, starts again from the beginning (a seek).

Bounds: the server binds 127.0.0.1 unless told otherwise, on one port; at most
``max_clients`` clients are served at once (the next is refused with HTTP 503); each client
has at most ``max_buffer_bytes`` and ``backlog`` data frames queued (a slow client loses its
oldest data first), so memory stays bounded however many clients connect and however slow
they are.
"""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from replay.console import foxglove_wire as wire
from replay.console.foxglove_server import FoxgloveServer

#: Wall time between two playback ticks, s.
TICK_S = 0.02


@dataclass
class Recording:
    """Messages of one or more MCAP files, in log-time order.

    Attributes:
        channels: Per channel: (topic, message encoding, schema name, schema encoding, schema).
        log_time_ns: Log times, int64 ns, sorted (N,).
        channel: Index into ``channels`` of each message (N,).
        data: Each message's bytes, as recorded.
    """

    channels: list[tuple[str, str, str, str, bytes]] = field(default_factory=list)
    log_time_ns: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    channel: NDArray[np.int32] = field(default_factory=lambda: np.zeros(0, np.int32))
    data: list[bytes] = field(default_factory=list)

    @property
    def span(self) -> tuple[int, int]:
        """First and last log time, ns."""
        return int(self.log_time_ns[0]), int(self.log_time_ns[-1])


def load_recording(paths: list[Path], warnings: list | None = None) -> Recording:
    """Every message of the MCAP files, merged in log-time order (topics must not repeat).

    The files are read through ``ingest``'s salvaging MCAP reader, as ``replay`` reads them: a
    chunk whose CRC fails or a file cut short loses what is damaged, and each loss (with its
    byte offset) is appended to ``warnings``; a file that is not an MCAP at all raises
    ``FormatError`` naming it.
    """
    from ingest.mcap_reader import McapReader

    rec = Recording()
    times, chans = [], []
    seen: dict[str, int] = {}
    for path in paths:
        reader = McapReader(path)
        try:
            local: dict[int, int] = {}
            for batch in reader.iter_batches():
                channel = batch.channel
                key = local.get(channel.id)
                if key is None:
                    if channel.topic in seen:
                        msg = f'{path}: topic {channel.topic} also in another file being served'
                        raise ValueError(msg)
                    key = len(rec.channels)
                    rec.channels.append((
                        channel.topic, channel.encoding, channel.schema_name,
                        channel.schema_encoding, bytes(channel.schema_data),
                    ))  # fmt: skip
                    local[channel.id] = seen[channel.topic] = key
                times.append(batch.log_time_ns)
                chans.append(np.full(len(batch), key, dtype=np.int32))
                rec.data.extend(batch.message(i) for i in range(len(batch)))
            if warnings is not None:
                warnings.extend(reader.warnings)
        finally:
            reader.close()
    t = np.concatenate(times) if times else np.zeros(0, np.int64)
    order = np.argsort(t, kind='stable')
    rec.log_time_ns = t[order]
    rec.channel = (np.concatenate(chans) if chans else np.zeros(0, np.int32))[order]
    rec.data = [rec.data[k] for k in order.tolist()]
    if not rec.data:
        msg = f'{", ".join(map(str, paths))}: expected messages to serve, found none'
        raise ValueError(msg)
    return rec


class Player:
    """Plays a recording to Foxglove WebSocket clients (see the module docstring).

    Args:
        recording: What to play.
        host: Address to bind (127.0.0.1 by default).
        port: Port (0: any free port; ``port`` tells which).
        speed: Initial speed, × real time.
        loop: Start again at the end.
        backlog: Data frames queued per client at most (a slow client loses its oldest).
        playing: Start playing at once (else paused at the start).
        max_clients: Clients served at once; more are refused with HTTP 503.
        max_buffer_bytes: Bytes queued for one client at most.
    """

    def __init__(
        self,
        recording: Recording,
        *,
        host: str = '127.0.0.1',
        port: int = 8765,
        speed: float = 1.0,
        loop: bool = False,
        backlog: int = 4096,
        playing: bool = False,
        max_clients: int = 32,
        max_buffer_bytes: int = 4 << 20,
    ) -> None:
        self.rec = recording
        self.start_ns, self.end_ns = recording.span
        self.speed = float(speed)
        self.loop = loop
        self.playing = playing
        self.position_ns = self.start_ns
        self.next_index = 0
        self.sent = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._wall = time.monotonic()
        self.server = FoxgloveServer(
            [wire.ChannelSpec(*c) for c in recording.channels], name='marmotte', host=host,
            port=port, time_range=(self.start_ns, self.end_ns), on_playback=self.control,
            max_clients=max_clients, max_buffer_bytes=max_buffer_bytes, backlog=backlog,
        )  # fmt: skip
        self._thread = threading.Thread(target=self._run, name='marmotte-player', daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        """The port clients connect to."""
        return self.server.port

    def _state(self, request_id: str, did_seek: bool) -> wire.PlaybackState:
        if self.position_ns >= self.end_ns and not self.playing:
            status = wire.ENDED
        else:
            status = wire.PLAYING if self.playing else wire.PAUSED
        return wire.PlaybackState(status, int(self.position_ns), self.speed, did_seek, request_id)

    def _seek(self, t_ns: int) -> None:
        self.position_ns = int(min(max(t_ns, self.start_ns), self.end_ns))
        # messages at the seek time itself are sent again: the client has just cleared them
        self.next_index = int(np.searchsorted(self.rec.log_time_ns, self.position_ns, 'left'))
        self._wall = time.monotonic()

    def control(self, request: wire.PlaybackRequest) -> wire.PlaybackState:
        """Answer a client's playback request: play or pause, speed, seek."""
        with self._lock:
            self._advance()
            did_seek = request.seek_ns is not None
            if request.seek_ns is not None:
                self._seek(request.seek_ns)
            if request.speed > 0 and np.isfinite(request.speed):
                self.speed = float(request.speed)
            self.playing = request.play
            if self.playing and self.position_ns >= self.end_ns:
                self._seek(self.start_ns)  # play at the end: from the start again
                did_seek = True
            self._wall = time.monotonic()
            return self._state(request.request_id, did_seek)

    def _advance(self) -> None:
        """Send what is due up to the present playback time (with the lock held)."""
        now = time.monotonic()
        if self.playing:
            self.position_ns = min(
                self.end_ns, self.position_ns + round((now - self._wall) * self.speed * 1e9)
            )
        self._wall = now
        stop = int(np.searchsorted(self.rec.log_time_ns, self.position_ns, 'right'))
        if stop > self.next_index:
            self.server.log_batch(
                self.rec.channel[self.next_index : stop].tolist(),
                self.rec.log_time_ns[self.next_index : stop].tolist(),
                self.rec.data[self.next_index : stop],
            )
            self.sent += stop - self.next_index
            self.next_index = stop
        self.server.broadcast_time(int(self.position_ns))

    def _run(self) -> None:
        while not self._stop.wait(TICK_S):
            with self._lock:
                self._advance()
                if self.playing and self.position_ns >= self.end_ns:
                    if self.loop:
                        self._seek(self.start_ns)
                        self.server.broadcast_playback_state(self._state('', True))
                    else:
                        self.playing = False
                        self.server.broadcast_playback_state(self._state('', False))

    def close(self) -> None:
        """Stop playing and stop the server."""
        self._stop.set()
        self._thread.join(timeout=5)
        self.server.close()


def serve_paths(target: Path) -> list[Path]:
    """What ``marmotte serve TARGET`` plays.

    A replay directory's ``replay.mcap``, with the recorded pass named in its
    ``summary.json`` when that is an MCAP; or an MCAP file as given.
    """
    import json

    if target.is_dir():
        mcap = target / 'replay.mcap'
        if not mcap.exists():
            msg = f'{target}: expected a replay directory (replay.mcap), found none'
            raise FileNotFoundError(msg)
        paths = [mcap]
        from replay.outputs.output_set import check_output_set

        for problem in check_output_set(target):  # a mixed or unfinished set is said, not hidden
            sys.stderr.write(f'marmotte serve: warning: {problem}\n')
        summary = target / 'summary.json'
        if summary.exists():
            recorded = Path(json.loads(summary.read_text())['pass']['file'])
            if recorded.suffix == '.mcap' and recorded.is_file():
                paths.append(recorded)
            elif recorded.suffix == '.mcap':
                sys.stderr.write(
                    f'marmotte serve: warning: the recorded pass {recorded} named in {summary} '
                    'is not there: serving the replay alone\n'
                )
            elif recorded.exists():
                sys.stderr.write(
                    f'marmotte serve: warning: the recorded pass {recorded.name} is not an MCAP: '
                    'serving the replay alone (marmotte convert turns it into one)\n'
                )
        return paths
    return [target]


__all__ = ['TICK_S', 'Player', 'Recording', 'load_recording', 'serve_paths']
