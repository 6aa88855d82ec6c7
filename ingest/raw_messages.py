"""Undecoded messages as readers yield them: one at a time, or a whole chunk's worth as arrays."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


def in_window(
    t_ns: NDArray[np.int64], start_ns: int | None, stop_ns: int | None
) -> NDArray[np.bool_]:
    """Which of ``t_ns`` lie in ``[start_ns, stop_ns)`` (``None``: that side open)."""
    keep = np.ones(t_ns.shape[0], dtype=bool)
    if start_ns is not None:
        keep &= t_ns >= start_ns
    if stop_ns is not None:
        keep &= t_ns < stop_ns
    return keep


@dataclass(frozen=True)
class ChannelInfo:
    """One channel (topic) of a log, with what is needed to decode its messages.

    Attributes:
        id: The channel's id in its file (unique within one reader).
        topic: Topic name.
        encoding: Message encoding as MCAP names it: ``cdr``, ``ros1``, ``json``, ``protobuf``.
        schema_name: Message type name as the file spells it (``sensor_msgs/msg/Imu``).
        schema_encoding: ``ros2msg``, ``ros2idl``, ``ros1msg``, ``protobuf``, ``jsonschema`` or ``''``.
        schema_data: The embedded definition (may be empty).
        metadata: Channel metadata (QoS profiles and the like).
    """

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    metadata: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class RawMessage:
    """One undecoded message; times are integer nanoseconds since the Unix epoch."""

    channel: ChannelInfo
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass(frozen=True)
class RawBatch:
    """Undecoded messages of one channel that share one byte buffer (typically one chunk).

    Message ``i`` is ``buffer[offsets[i] : offsets[i] + sizes[i]]``. Rows are in file order
    (recording order), which may differ from log-time order; streams sort them.

    Attributes:
        channel: The channel every message belongs to.
        log_time_ns: Log times, int64 ns, shape (N,).
        publish_time_ns: Publish times, int64 ns, shape (N,).
        sequence: Sequence numbers, shape (N,) (zeros where the format has none).
        buffer: The shared bytes, uint8, shape (B,).
        offsets: Start of each message's data in ``buffer``, int64, shape (N,).
        sizes: Length of each message's data, int64, shape (N,).
    """

    channel: ChannelInfo
    log_time_ns: NDArray[np.int64]
    publish_time_ns: NDArray[np.int64]
    sequence: NDArray[np.int64]
    buffer: NDArray[np.uint8]
    offsets: NDArray[np.int64]
    sizes: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.log_time_ns.shape[0])

    def message(self, i: int) -> bytes:
        """Return the bytes of message ``i``."""
        start = int(self.offsets[i])
        return self.buffer[start : start + int(self.sizes[i])].tobytes()

    def select(self, mask: NDArray[np.bool_] | NDArray[np.int64]) -> RawBatch:
        """Return the rows picked by a boolean mask or an index array (same buffer)."""
        return RawBatch(
            self.channel,
            self.log_time_ns[mask],
            self.publish_time_ns[mask],
            self.sequence[mask],
            self.buffer,
            self.offsets[mask],
            self.sizes[mask],
        )

    def sorted_by_log_time(self) -> RawBatch:
        """Return the batch in log-time order (stable); itself if already ordered."""
        t = self.log_time_ns
        if t.shape[0] < 2 or bool(np.all(t[1:] >= t[:-1])):
            return self
        return self.select(np.argsort(t, kind='stable'))

    def iter_messages(self) -> list[RawMessage]:
        """Return the rows as ``RawMessage`` objects (for the per-message paths)."""
        buf = self.buffer
        return [
            RawMessage(
                self.channel,
                int(t),
                int(p),
                int(s),
                buf[o : o + n].tobytes(),
            )
            for t, p, s, o, n in zip(
                self.log_time_ns.tolist(),
                self.publish_time_ns.tolist(),
                self.sequence.tolist(),
                self.offsets.tolist(),
                self.sizes.tolist(),
                strict=True,
            )
        ]

    @classmethod
    def from_messages(
        cls,
        channel: ChannelInfo,
        log_time_ns: list[int],
        publish_time_ns: list[int],
        sequence: list[int],
        datas: list[bytes],
    ) -> RawBatch:
        """Pack separately held messages into one batch (for formats read message by message)."""
        sizes = np.fromiter((len(d) for d in datas), dtype=np.int64, count=len(datas))
        offsets = np.zeros(len(datas), dtype=np.int64)
        if len(datas) > 1:
            np.cumsum(sizes[:-1], out=offsets[1:])
        buffer = np.frombuffer(b''.join(datas), dtype=np.uint8)
        batch = cls(
            channel,
            np.asarray(log_time_ns, dtype=np.int64),
            np.asarray(publish_time_ns, dtype=np.int64),
            np.asarray(sequence, dtype=np.int64),
            buffer,
            offsets,
            sizes,
        )
        return batch
