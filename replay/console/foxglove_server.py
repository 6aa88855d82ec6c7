"""A Foxglove WebSocket server for ``marmotte serve``: one listener, its clients capped.

foxglove-sdk's server has no hook to refuse a connection and bounds a client's queue in
messages only; run behind a capping front it still listened on a loopback port of its own
that any local process could reach without the cap. This server speaks the protocol's subset
a player needs (``replay.console.foxglove_wire``: server info, advertise, subscribe and
unsubscribe, message data, time, playback control and state, status) on ``websockets``, on
one port, with its bounds where the connections are accepted:

- at most ``max_clients`` clients at once; the next gets HTTP 503 before the handshake;
- a connection takes a place only once its request has arrived: one that sends nothing (or
  not a whole request) within ``HANDSHAKE_TIMEOUT_S`` is closed, and at most
  ``PENDING_PER_CLIENT`` × ``max_clients`` may be waiting at once (a new one evicts the
  oldest), so idle sockets cannot hold the places real clients need;
- each client has at most ``max_buffer_bytes`` and ``backlog`` data frames queued: beyond,
  its oldest data frames (message data, time) are dropped first; control frames (server info,
  advertise, playback states, status) are never dropped, and a client that lets them pile up
  beyond the byte bound is disconnected;
- invalid frames are answered with an error status and logged on the ``marmotte.serve``
  logger (``replay.console.log_rate`` rate-limits it).

Both subprotocol names are accepted (``foxglove.sdk.v1``, and the former
``foxglove.websocket.v1``). The server runs its own event loop in a thread; ``log_batch``,
``broadcast_time`` and ``broadcast_playback_state`` may be called from any thread.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from http import HTTPStatus
from typing import Any

from replay.console import foxglove_wire as wire

#: How long a connection has to send its request's headers before it is closed, s.
HANDSHAKE_TIMEOUT_S = 10.0
#: Connections still sending their request, per place: beyond, the oldest is closed.
PENDING_PER_CLIENT = 8
#: High-water mark of a connection's socket buffer, bytes; the client's queue is in front.
SOCKET_BUFFER_BYTES = 1 << 16
#: Time the connections have to close when the server stops, before their sockets are aborted.
SHUTDOWN_GRACE_S = 2.0

log = logging.getLogger('marmotte.serve')


class _Client:
    """One connection: its subscriptions and its queue of frames to send."""

    def __init__(self, ws: Any, max_bytes: int, max_data: int) -> None:
        self.ws = ws
        self.max_bytes = max_bytes
        self.max_data = max_data
        self.subscription_of: dict[int, int] = {}  # channel index -> subscription id
        self.channel_of: dict[int, int] = {}  # subscription id -> channel index
        self.queue: deque[tuple[bytes | str, bool]] = deque()
        self.queued_bytes = 0
        self.queued_data = 0
        self.dropped = 0
        self.wake = asyncio.Event()

    def put(self, frame: bytes | str, droppable: bool) -> None:
        """Queue a frame; a data frame may be dropped later to keep the bounds."""
        self.queue.append((frame, droppable))
        self.queued_bytes += len(frame)
        self.queued_data += droppable
        if self.queued_bytes > self.max_bytes or self.queued_data > self.max_data:
            self._drop_oldest_data()
        self.wake.set()

    def _drop_oldest_data(self) -> None:
        kept: list[tuple[bytes | str, bool]] = []
        while self.queue and (
            self.queued_bytes > self.max_bytes or self.queued_data > self.max_data
        ):
            frame, droppable = self.queue.popleft()
            if droppable:
                self.queued_bytes -= len(frame)
                self.queued_data -= 1
                self.dropped += 1
            else:
                kept.append((frame, droppable))
        self.queue.extendleft(reversed(kept))  # control frames keep their place and order
        if self.queued_bytes > self.max_bytes:  # control frames alone: the client reads nothing
            log.warning('client %s reads nothing: disconnected', _peer(self.ws))
            self.ws.transport.abort()

    async def send_queued(self) -> None:
        """Send the queue as it fills, until the connection closes."""
        from websockets.exceptions import ConnectionClosed

        with contextlib.suppress(ConnectionClosed):
            while True:
                await self.wake.wait()
                self.wake.clear()
                while self.queue:
                    frame, droppable = self.queue.popleft()
                    self.queued_bytes -= len(frame)
                    self.queued_data -= droppable
                    await self.ws.send(frame)  # waits while the socket buffer is full


def _peer(ws: Any) -> str:
    address = getattr(ws, 'remote_address', None)
    return f'{address[0]}:{address[1]}' if address else '?'


class FoxgloveServer:
    """Serve ``channels`` to Foxglove WebSocket clients (see the module docstring).

    Args:
        channels: What is advertised; channel ids are indexes + 1.
        name: Server name in the server info.
        host: Address to bind.
        port: Port (0: any free port; ``port`` tells which).
        time_range: First and last log time of the data, ns (the playback range).
        on_playback: Called with each client's ``PlaybackRequest`` (in the server's thread);
            the ``PlaybackState`` it returns is sent to every client.
        max_clients: Clients served at once.
        max_buffer_bytes: Bytes queued for one client at most.
        backlog: Data frames queued for one client at most.
    """

    def __init__(
        self,
        channels: list[wire.ChannelSpec],
        *,
        name: str,
        host: str,
        port: int,
        time_range: tuple[int, int],
        on_playback: Callable[[wire.PlaybackRequest], wire.PlaybackState],
        max_clients: int,
        max_buffer_bytes: int,
        backlog: int,
    ) -> None:
        self.channels = channels
        self.on_playback = on_playback
        self.max_clients = max_clients
        self.max_buffer_bytes = max_buffer_bytes
        self.backlog = backlog
        self._greeting = (
            wire.server_info(name, str(time.time_ns() // 10**6), *time_range),
            wire.advertise(channels),
        )
        self._clients: set[_Client] = set()
        self._pending: list[Any] = []
        self._placed: set[Any] = set()
        self.refused = self.idle_closed = self.invalid_frames = 0
        self._loop = asyncio.new_event_loop()
        self._error: OSError | None = None
        started = threading.Event()
        self._thread = threading.Thread(
            target=self._run, args=(host, port, started), name='marmotte-ws', daemon=True
        )
        self._thread.start()
        started.wait(timeout=10)
        if self._error is not None:
            raise self._error

    # -- the listener ------------------------------------------------------------------------

    def _run(self, host: str, port: int, started: threading.Event) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(self._listen(host, port))
            self.port = self._server.sockets[0].getsockname()[1]
        except OSError as err:
            self._error = err
            started.set()
            return
        started.set()
        self._loop.run_forever()

    async def _listen(self, host: str, port: int) -> Any:
        from websockets.asyncio.server import serve

        return await serve(
            self._handler, host, port, subprotocols=list(wire.SUBPROTOCOLS),
            process_request=self._admit, create_connection=self._connection_class(),
            open_timeout=HANDSHAKE_TIMEOUT_S, write_limit=SOCKET_BUFFER_BYTES,
            max_size=1 << 20, server_header='marmotte',
            logger=logging.getLogger('marmotte.serve.websockets'),
        )  # fmt: skip

    def _connection_class(self) -> type:
        """The connection class of websockets, telling us when its socket opens and closes."""
        from websockets.asyncio.server import ServerConnection

        server = self

        class Connection(ServerConnection):
            def connection_made(self, transport: asyncio.BaseTransport) -> None:
                super().connection_made(transport)
                server._arrived(self)

            def connection_lost(self, exc: Exception | None) -> None:
                server._left(self)
                super().connection_lost(exc)

        return Connection

    def _arrived(self, connection: Any) -> None:
        # A flood of idle sockets only ever evicts itself: a real client's request comes at once.
        if len(self._pending) >= PENDING_PER_CLIENT * self.max_clients:
            self._pending.pop(0).transport.abort()
            self.idle_closed += 1
        self._pending.append(connection)

    def _left(self, connection: Any) -> None:
        if connection in self._pending:
            self._pending.remove(connection)
            self.idle_closed += 1  # closed, or timed out, before its request came
        self._placed.discard(connection)

    def _admit(self, connection: Any, request: Any) -> Any:
        """Give the connection a place, or answer 503 when every place is taken."""
        if connection in self._pending:
            self._pending.remove(connection)
        if len(self._placed) >= self.max_clients:
            self.refused += 1
            return connection.respond(
                HTTPStatus.SERVICE_UNAVAILABLE,
                f'marmotte serve: {self.max_clients} clients already connected\n',
            )
        self._placed.add(connection)  # freed when the socket closes, handshake or not
        return None

    @property
    def active(self) -> int:
        """Connections holding a place."""
        return len(self._placed)

    @property
    def pending(self) -> int:
        """Connections whose request has not arrived yet."""
        return len(self._pending)

    # -- one client --------------------------------------------------------------------------

    async def _handler(self, ws: Any) -> None:
        from websockets.exceptions import ConnectionClosed

        client = _Client(ws, self.max_buffer_bytes, self.backlog)
        for frame in self._greeting:
            client.put(frame, False)
        self._clients.add(client)
        sender = asyncio.create_task(client.send_queued())
        try:
            async for frame in ws:
                self._received(client, frame)
        except ConnectionClosed:
            pass
        finally:
            self._clients.discard(client)
            sender.cancel()
            await asyncio.gather(sender, return_exceptions=True)

    def _received(self, client: _Client, frame: bytes | str) -> None:
        try:
            if isinstance(frame, str):
                self._json_request(client, frame)
            elif frame[:1] == bytes([wire.PLAYBACK_CONTROL]):
                state = self.on_playback(wire.parse_playback_request(frame))
                # after the data the request made due (queued by the same loop, just before)
                self._loop.call_soon(self._broadcast, wire.playback_state_frame(state), False)
            else:
                op = frame[0] if frame else None
                msg = f'binary opcode {op}, expected {wire.PLAYBACK_CONTROL} (playback control)'
                raise ValueError(msg)
        except ValueError as err:
            self._invalid(client, str(err))

    def _json_request(self, client: _Client, frame: str) -> None:
        try:
            doc = json.loads(frame)
        except json.JSONDecodeError as err:
            msg = f'a JSON object expected, found {frame[:40]!r} ({err})'
            raise ValueError(msg) from None
        op = doc.get('op') if isinstance(doc, dict) else None
        if op == 'subscribe':
            for sub in _items(doc, 'subscriptions', dict):
                self._subscribe(client, sub.get('id'), sub.get('channelId'))
        elif op == 'unsubscribe':
            for sub_id in _items(doc, 'subscriptionIds', int):
                channel = client.channel_of.pop(sub_id, None)
                if channel is None:
                    self._invalid(client, f'unsubscribe from {sub_id}: no such subscription')
                else:
                    del client.subscription_of[channel]
        else:
            msg = f'op {op!r}, expected subscribe or unsubscribe'
            raise ValueError(msg)

    def _subscribe(self, client: _Client, sub_id: Any, channel_id: Any) -> None:
        if not isinstance(sub_id, int) or not isinstance(channel_id, int):
            self._invalid(
                client, f'subscription id {sub_id!r}, channel {channel_id!r}: integers expected'
            )
        elif not 1 <= channel_id <= len(self.channels):
            self._invalid(client, f'Unknown channel ID: {channel_id}')
        elif sub_id in client.channel_of:
            self._invalid(
                client, f'Subscription ID was already used: {sub_id}; ignoring subscription'
            )
        elif channel_id - 1 in client.subscription_of:
            self._invalid(
                client, f'channel {channel_id} is already subscribed; ignoring subscription'
            )
        else:
            client.channel_of[sub_id] = channel_id - 1
            client.subscription_of[channel_id - 1] = sub_id

    def _invalid(self, client: _Client, message: str) -> None:
        self.invalid_frames += 1
        log.warning('invalid message from %s: %s', _peer(client.ws), message)
        client.put(wire.status(wire.STATUS_ERROR, f'Invalid message: {message}'), False)

    # -- sending, from any thread ------------------------------------------------------------

    def log_batch(self, channels: list[int], times: list[int], payloads: list[bytes]) -> None:
        """Send messages (channel index, log time ns, payload) to their subscribers."""
        if channels:
            self._loop.call_soon_threadsafe(self._fan_out, channels, times, payloads)

    def _fan_out(self, channels: list[int], times: list[int], payloads: list[bytes]) -> None:
        pack = wire.MESSAGE_HEADER.pack
        for client in self._clients:
            subs = client.subscription_of
            for c, t, data in zip(channels, times, payloads, strict=True):
                sub = subs.get(c)
                if sub is not None:
                    client.put(pack(wire.MESSAGE_DATA, sub, t) + data, True)

    def broadcast_time(self, t_ns: int) -> None:
        """Send the server time (ns) to every client."""
        self._loop.call_soon_threadsafe(self._broadcast, wire.time_frame(t_ns), True)

    def broadcast_playback_state(self, state: wire.PlaybackState) -> None:
        """Send a playback state to every client."""
        frame = wire.playback_state_frame(state)
        self._loop.call_soon_threadsafe(self._broadcast, frame, False)

    def _broadcast(self, frame: bytes, droppable: bool) -> None:
        for client in self._clients:
            client.put(frame, droppable)

    @property
    def dropped(self) -> int:
        """Data frames dropped for slow clients still connected."""
        return sum(c.dropped for c in self._clients)

    # -- the end -----------------------------------------------------------------------------

    async def _shutdown(self) -> None:
        """Stop listening; close the connections, aborting those that do not close in time."""
        self._server.close()  # also closes the open connections (code 1001)
        for connection in list(self._pending):
            connection.transport.abort()
        try:
            await asyncio.wait_for(self._server.wait_closed(), SHUTDOWN_GRACE_S)
        except TimeoutError:  # a client that does not answer the close: its socket aborted
            for connection in [c.ws for c in self._clients] + list(self._placed):
                connection.transport.abort()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._server.wait_closed(), SHUTDOWN_GRACE_S)
        tasks = [t for t in asyncio.all_tasks(self._loop) if t is not asyncio.current_task()]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        self._loop.stop()

    def close(self) -> None:
        """Close every connection and stop listening; ends the server's thread."""
        if self._loop.is_running():
            asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop)
        self._thread.join(timeout=10)
        if not self._loop.is_running():
            self._loop.close()


def _items(doc: dict, key: str, kind: type) -> list:
    value = doc.get(key)
    if not isinstance(value, list) or not all(isinstance(v, kind) for v in value):
        msg = f'{key!r}: a list of {kind.__name__} expected, found {value!r:.60}'
        raise ValueError(msg)
    return value


__all__ = ['HANDSHAKE_TIMEOUT_S', 'PENDING_PER_CLIENT', 'FoxgloveServer']
