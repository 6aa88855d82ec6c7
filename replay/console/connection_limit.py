"""A TCP front for the player's WebSocket server: at most N clients, bytes bounded per client.

foxglove-sdk's server bounds each client's queue in messages and has no hook to refuse a
connection, so the player runs it on a loopback port of its own and puts this front on the
address clients use. The front forwards bytes both ways untouched (the WebSocket handshake and
frames pass through), refuses a connection beyond ``max_clients`` with an HTTP 503 before the
handshake, and stops reading from the server for a client whose unsent bytes reach
``max_buffer_bytes``: TCP back-pressure then fills that client's queue in the SDK, which drops
its oldest messages. Memory per client is thus at most the front's buffer plus the SDK's
backlog, and the number of clients is capped.

A connection takes a client's place only once its request has arrived: one that sends
nothing (or not a whole request) within ``HANDSHAKE_TIMEOUT_S`` is closed, and at most
``PENDING_PER_CLIENT`` × ``max_clients`` may be waiting at once (a new one evicts the
oldest), so idle sockets cannot hold the places real clients need. A client asking only for the protocol's former name,
``foxglove.websocket.v1``, is given the SDK's ``foxglove.sdk.v1`` (the same protocol,
renamed) and the server's answer is renamed back.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading

#: How long a connection has to send its request's headers before it is closed.
HANDSHAKE_TIMEOUT_S = 10.0
REQUEST_TIMEOUT_S = HANDSHAKE_TIMEOUT_S  # the former name
#: Connections still sending their request, per place: beyond, the oldest is closed.
PENDING_PER_CLIENT = 8
REFUSAL = b'HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\nConnection: close\r\n\r\n'
SDK_PROTOCOL = b'foxglove.sdk.v1'
LEGACY_PROTOCOL = b'foxglove.websocket.v1'


def rename_protocol(head: bytes, old: bytes, new: bytes) -> tuple[bytes, bool]:
    """``head`` with ``old`` renamed ``new`` in its Sec-WebSocket-Protocol line; and whether.

    Only when that line names ``old`` and not ``new``.
    """
    lines = head.split(b'\r\n')
    for i, line in enumerate(lines):
        name, sep, value = line.partition(b':')
        if sep and name.strip().lower() == b'sec-websocket-protocol':
            offered = [v.strip() for v in value.split(b',')]
            if old in offered and new not in offered:
                lines[i] = name + b': ' + b', '.join(new if v == old else v for v in offered)
                return b'\r\n'.join(lines), True
    return head, False


class ConnectionLimiter:
    """Listen on ``host:port`` and forward to ``127.0.0.1:target_port`` (see the module).

    Args:
        host: Address clients connect to.
        port: Its port (0: any free port; ``port`` tells which).
        target_port: The WebSocket server's loopback port.
        max_clients: Connections served at once; more are refused with HTTP 503.
        max_buffer_bytes: Unsent bytes held for one client before reading from the server
            pauses.
    """

    def __init__(
        self, host: str, port: int, target_port: int, *, max_clients: int, max_buffer_bytes: int
    ) -> None:
        self.target_port = target_port
        self.max_clients = max_clients
        self.max_buffer_bytes = max_buffer_bytes
        self.active = 0
        self.refused = 0
        self._pending: list[asyncio.StreamWriter] = []
        self.idle_closed = 0
        self._loop = asyncio.new_event_loop()
        started = threading.Event()
        self._thread = threading.Thread(
            target=self._run, args=(host, port, started), name='marmotte-front', daemon=True
        )
        self._thread.start()
        started.wait(timeout=10)
        if self._error is not None:
            raise self._error

    def _run(self, host: str, port: int, started: threading.Event) -> None:
        asyncio.set_event_loop(self._loop)
        self._error: OSError | None = None
        try:
            self._server = self._loop.run_until_complete(
                asyncio.start_server(self._client, host, port)
            )
            self.port = self._server.sockets[0].getsockname()[1]
        except OSError as err:
            self._error = err
            started.set()
            return
        started.set()
        self._loop.run_forever()

    async def _request(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter):
        """The client's request headers, or None (closed) when they do not come in time.

        With ``PENDING_PER_CLIENT`` × ``max_clients`` connections already waiting, the one
        that has waited longest is closed to make room: a flood of idle sockets then only
        ever evicts itself, and a real client's request, which comes at once, gets through.
        """
        if len(self._pending) >= PENDING_PER_CLIENT * self.max_clients:
            self._pending.pop(0).close()
        self._pending.append(writer)
        try:
            return await asyncio.wait_for(reader.readuntil(b'\r\n\r\n'), HANDSHAKE_TIMEOUT_S)
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, TimeoutError, OSError):
            self.idle_closed += 1
            writer.close()
            return None
        finally:
            if writer in self._pending:
                self._pending.remove(writer)

    @property
    def pending(self) -> int:
        """Connections whose request has not arrived yet."""
        return len(self._pending)

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        head = await self._request(reader, writer)
        if head is None:
            return
        if self.active >= self.max_clients:
            self.refused += 1
            await self._refuse(writer)
            return
        self.active += 1
        try:
            up_reader, up_writer = await asyncio.open_connection('127.0.0.1', self.target_port)
        except OSError:
            self.active -= 1
            writer.close()
            return
        writer.transport.set_write_buffer_limits(high=self.max_buffer_bytes)
        head, legacy = rename_protocol(head, LEGACY_PROTOCOL, SDK_PROTOCOL)
        up_writer.write(head)
        if legacy:  # the answer names the protocol the client asked for
            with contextlib.suppress(
                asyncio.IncompleteReadError, asyncio.LimitOverrunError, OSError
            ):
                answer = await up_reader.readuntil(b'\r\n\r\n')
                writer.write(rename_protocol(answer, SDK_PROTOCOL, LEGACY_PROTOCOL)[0])

        async def pipe(src: asyncio.StreamReader, dst: asyncio.StreamWriter) -> None:
            try:
                while data := await src.read(65536):
                    dst.write(data)
                    # waits while the destination holds more than its high-water mark
                    await dst.drain()
            except (ConnectionError, OSError):
                pass
            finally:
                dst.close()

        try:
            await asyncio.gather(pipe(reader, up_writer), pipe(up_reader, writer))
        except asyncio.CancelledError:
            pass  # the front is shutting down; the pipes closed their sockets
        finally:
            self.active -= 1

    @staticmethod
    async def _refuse(writer: asyncio.StreamWriter) -> None:
        # The client's request was read first: closing a socket with unread bytes makes the
        # kernel send a reset, and the client may then lose the 503 it was sent.
        try:
            writer.write(REFUSAL)
            await writer.drain()
            writer.close()
            await writer.wait_closed()
        except (ConnectionError, OSError):
            pass

    async def _shutdown(self) -> None:
        if getattr(self, '_server', None) is not None:
            self._server.close()
        tasks = [t for t in asyncio.all_tasks(self._loop) if t is not asyncio.current_task()]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        self._loop.stop()

    def close(self) -> None:
        """Stop listening, close every forwarded connection, end the thread."""
        if self._loop.is_running():
            asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop)
        self._thread.join(timeout=5)
        if not self._loop.is_running():
            self._loop.close()


__all__ = ['HANDSHAKE_TIMEOUT_S', 'REFUSAL', 'ConnectionLimiter', 'rename_protocol']
