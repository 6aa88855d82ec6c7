"""Indexed, zstd-chunked MCAP writing (through the ``mcap`` package); outputs are atomic."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import numpy as np
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as _McapWriter

from ingest.atomic import atomic_output


class McapWriter:
    """Write an MCAP file with zstd chunks and every index (chunk, message, statistics, summary).

    Use ``open_mcap_writer`` for an atomic file; this class writes to any binary stream.

    Args:
        stream: A binary stream open for writing.
        chunk_size: Target uncompressed chunk size in bytes.
        profile: MCAP profile (``ros2`` for ROS 2 CDR channels).
        compression: ``zstd``, ``lz4`` or ``none``.
    """

    def __init__(
        self,
        stream: IO[bytes],
        *,
        chunk_size: int = 1 << 20,
        profile: str = 'ros2',
        compression: str = 'zstd',
    ) -> None:
        comp = {
            'zstd': CompressionType.ZSTD,
            'lz4': CompressionType.LZ4,
            'none': CompressionType.NONE,
        }[compression]
        self._writer = _McapWriter(
            stream,
            chunk_size=chunk_size,
            compression=comp,
            index_types=IndexType.ALL,
            use_chunking=True,
        )
        self._writer.start(profile=profile, library='marmotte')
        self._schemas: dict[tuple[str, str], int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}

    def add_channel(
        self,
        topic: str,
        schema_name: str,
        schema_data: bytes | str,
        *,
        schema_encoding: str = 'ros2msg',
        message_encoding: str = 'cdr',
        metadata: dict[str, str] | None = None,
    ) -> int:
        """Register a topic (and its schema, once per name) and return its channel id."""
        if topic in self._channels:
            return self._channels[topic]
        data = schema_data.encode('utf-8') if isinstance(schema_data, str) else schema_data
        key = (schema_name, schema_encoding)
        if key not in self._schemas:
            self._schemas[key] = self._writer.register_schema(schema_name, schema_encoding, data)
        cid = self._writer.register_channel(
            topic, message_encoding, self._schemas[key], metadata or {}
        )
        self._channels[topic] = cid
        return cid

    def add_message(
        self, channel_id: int, log_time_ns: int, data: bytes, publish_time_ns: int | None = None
    ) -> None:
        """Append one message (times in integer ns)."""
        seq = self._sequence.get(channel_id, 0)
        self._sequence[channel_id] = seq + 1
        self._writer.add_message(
            channel_id,
            int(log_time_ns),
            data,
            int(log_time_ns if publish_time_ns is None else publish_time_ns),
            sequence=seq,
        )

    def add_messages(self, channel_id: int, log_time_ns: np.ndarray, payloads: np.ndarray) -> None:
        """Append many messages of equal size: ``payloads`` is (N, size) uint8, times (N,) int64."""
        rows = np.ascontiguousarray(payloads)
        for t, row in zip(log_time_ns.tolist(), rows, strict=True):
            self.add_message(channel_id, t, row.tobytes())

    def finish(self) -> None:
        """Write the summary and footer."""
        self._writer.finish()


@contextlib.contextmanager
def open_mcap_writer(path: Path | str, **kwargs: object) -> Iterator[McapWriter]:
    """Write an MCAP file atomically: it appears at ``path`` only when the block succeeds."""
    with atomic_output(path) as handle:
        writer = McapWriter(handle, **kwargs)  # type: ignore[arg-type]
        yield writer
        writer.finish()


__all__ = ['McapWriter', 'open_mcap_writer']
