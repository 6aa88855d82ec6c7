"""``marmotte serve``: a replayed pass played to Foxglove WebSocket clients, with playback control.

The messages of the replay's ``replay.mcap`` (frames, poses, residuals, errors, bias, events)
and, when it is an MCAP, of the recorded pass itself are loaded once, in log-time order, and
played by one thread on a foxglove-sdk WebSocket server that advertises the ``time`` and
``playbackControl`` capabilities. Playback time advances at ``speed`` × wall time; each tick
sends every message whose log time has come (never a message outside the pass's range) and
the server time. A client's playback request plays, pauses, changes the speed or seeks; after
a seek the playback state carries ``did_seek`` (the protocol's clear), and messages resume at
the seek time, so no channel ever goes back in time without it. At the end of the data the
player stops (``Ended``) or, with ``loop``, starts again from the beginning (a seek).

Bounds: the server binds 127.0.0.1 unless told otherwise; at most ``max_clients`` clients are
served at once (``replay.console.connection_limit`` refuses the next with HTTP 503); each client has at
most ``max_buffer_bytes`` unsent in front of the SDK and ``backlog`` messages queued in it (the
SDK drops a slow client's oldest data first), so memory stays bounded however many clients
connect and however slow they are.
"""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from replay.console.connection_limit import ConnectionLimiter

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
    """Plays a recording on a Foxglove WebSocket server (see the module docstring).

    Args:
        recording: What to play.
        host: Address to bind (127.0.0.1 by default).
        port: Port (0: any free port; ``port`` tells which).
        speed: Initial speed, × real time.
        loop: Start again at the end.
        backlog: Messages queued per client at most in the SDK's server.
        playing: Start playing at once (else paused at the start).
        max_clients: Clients served at once; more are refused (``replay.console.connection_limit``).
        max_buffer_bytes: Unsent bytes held for one client in front of the SDK's queue.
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
        import foxglove
        from foxglove.websocket import Capability, ServerListener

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
        # the context and its channels must live as long as the server: collected, they close
        self._context = ctx = foxglove.Context()
        self._channel_objects = [
            foxglove.Channel(
                topic,
                schema=foxglove.Schema(name=name, encoding=schema_encoding, data=schema)
                if name
                else None,
                message_encoding=encoding,
                context=ctx,
            )
            for topic, encoding, name, schema_encoding, schema in recording.channels
        ]
        self._channels = [c.base for c in self._channel_objects]
        player = self

        class Listener(ServerListener):
            def on_playback_control_request(self, request):
                return player.control(request)

        # the SDK's server on a loopback port of its own, the capped front on the public one
        self.server = foxglove.start_server(
            name='marmotte', host='127.0.0.1', port=0, context=ctx,
            capabilities=[Capability.Time, Capability.PlaybackControl],
            server_listener=Listener(), playback_time_range=(self.start_ns, self.end_ns),
            message_backlog_size=backlog,
        )  # fmt: skip
        self.front = ConnectionLimiter(
            host, port, self.server.port, max_clients=max_clients, max_buffer_bytes=max_buffer_bytes
        )
        self._thread = threading.Thread(target=self._run, name='marmotte-player', daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        """The port clients connect to."""
        return self.front.port

    def _state(self, request_id: str | None, did_seek: bool) -> Any:
        from foxglove.websocket import PlaybackState, PlaybackStatus

        if self.position_ns >= self.end_ns and not self.playing:
            status = PlaybackStatus.Ended
        else:
            status = PlaybackStatus.Playing if self.playing else PlaybackStatus.Paused
        return PlaybackState(status, int(self.position_ns), self.speed, did_seek, request_id)

    def _seek(self, t_ns: int) -> None:
        self.position_ns = int(min(max(t_ns, self.start_ns), self.end_ns))
        # messages at the seek time itself are sent again: the client has just cleared them
        self.next_index = int(np.searchsorted(self.rec.log_time_ns, self.position_ns, 'left'))
        self._wall = time.monotonic()

    def control(self, request: Any) -> Any:
        """Answer a client's playback request: play or pause, speed, seek."""
        from foxglove.websocket import PlaybackCommand

        with self._lock:
            self._advance()
            did_seek = request.seek_time is not None
            if did_seek:
                self._seek(int(request.seek_time))
            if request.playback_speed and request.playback_speed > 0:
                self.speed = float(request.playback_speed)
            self.playing = request.playback_command == PlaybackCommand.Play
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
            times = self.rec.log_time_ns[self.next_index : stop].tolist()
            chans = self.rec.channel[self.next_index : stop].tolist()
            for k, t, c in zip(range(self.next_index, stop), times, chans, strict=True):
                self._channels[c].log(self.rec.data[k], t, None)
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
        self.front.close()
        self.server.stop()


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
