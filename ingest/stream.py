"""The pass data model: a Stream is one channel's decoded columns; a Pass is a set of streams."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import Enum
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ingest.damage import Damage, Notice
from ingest.quality import StreamQuality, assess
from ingest.raw_messages import in_window


class TimeBasis(Enum):
    """Which recorded time a stream's ``t_ns`` is.

    ``LOG`` is when the recorder received the message, ``PUBLISH`` when the publisher sent it,
    ``HEADER`` the message's own ``header.stamp`` (the sensor's time of validity, when the
    driver fills it). All are integer nanoseconds since the Unix epoch as recorded (UTC-based).
    """

    LOG = 'log'
    PUBLISH = 'publish'
    HEADER = 'header'


@dataclass(frozen=True)
class StreamSource:
    """Where a stream came from.

    Attributes:
        path: The log file (or bag directory).
        format: ``mcap``, ``rosbag1`` or ``rosbag2``.
        topic: The topic.
        msgtype: The message type (``sensor_msgs/msg/Imu``).
        encoding: The message encoding (``cdr``, ``ros1``, ``json``, ``protobuf``).
    """

    path: Path
    format: str
    topic: str
    msgtype: str
    encoding: str


@dataclass(frozen=True)
class Stream:
    """One channel's messages as columns, in log-time order (stable).

    ``t_ns`` is the time the stream is indexed by, on the basis ``time_basis``; the three
    recorded times are kept so the basis can be changed (``with_time_basis``). Columns are keyed
    by dotted field path; each has N rows (shape (N,) or (N, k)). Immutable: methods return new
    streams. Build one with ``Stream.from_columns`` or through a reader.

    Attributes:
        name: Stream name (the topic, or the mission file's measurement name).
        t_ns: Index times, int64 ns, shape (N,).
        columns: Decoded fields by dotted path.
        source: Where the stream came from.
        time_basis: What ``t_ns`` is.
        log_time_ns: Log times, int64 ns, shape (N,).
        publish_time_ns: Publish times, int64 ns, shape (N,).
        header_stamp_ns: ``header.stamp`` as int64 ns, shape (N,), or ``None`` without a header.
        units: Unit of each column that has one (SI names: ``rad/s``, ``m/s^2``, ``T``).
        frame: The frame the values are expressed in (from the mission file or frame_id).
        frame_ids: Distinct ``header.frame_id`` values met.
    """

    name: str
    t_ns: NDArray[np.int64]
    columns: dict[str, NDArray]
    source: StreamSource
    time_basis: TimeBasis
    log_time_ns: NDArray[np.int64]
    publish_time_ns: NDArray[np.int64]
    header_stamp_ns: NDArray[np.int64] | None = None
    units: dict[str, str] = field(default_factory=dict)
    frame: str | None = None
    frame_ids: tuple[str, ...] = ()

    @classmethod
    def from_columns(
        cls,
        name: str,
        log_time_ns: NDArray[np.int64],
        columns: dict[str, NDArray],
        source: StreamSource,
        *,
        publish_time_ns: NDArray[np.int64] | None = None,
        header_stamp_ns: NDArray[np.int64] | None = None,
        time_basis: TimeBasis = TimeBasis.LOG,
        units: dict[str, str] | None = None,
        frame: str | None = None,
        frame_ids: tuple[str, ...] = (),
    ) -> Stream:
        """Build a stream from columns; rows are put in log-time order (stable).

        Raises:
            ValueError: If a column's length differs from the times', or the header basis is
                asked for a stream without a header.
        """
        log_t = np.asarray(log_time_ns, dtype=np.int64)
        n = log_t.shape[0]
        pub = log_t if publish_time_ns is None else np.asarray(publish_time_ns, dtype=np.int64)
        for key, col in columns.items():
            if len(col) != n:
                msg = f'{name}: column {key!r}: expected {n} rows, found {len(col)}'
                raise ValueError(msg)
        order = None
        if n > 1 and not bool(np.all(log_t[1:] >= log_t[:-1])):
            order = np.argsort(log_t, kind='stable')
            log_t = log_t[order]
            pub = pub[order]
            columns = {k: v[order] for k, v in columns.items()}
            if header_stamp_ns is not None:
                header_stamp_ns = np.asarray(header_stamp_ns)[order]
        stream = cls(
            name=name,
            t_ns=log_t,
            columns=dict(columns),
            source=source,
            time_basis=TimeBasis.LOG,
            log_time_ns=log_t,
            publish_time_ns=pub,
            header_stamp_ns=None
            if header_stamp_ns is None
            else np.asarray(header_stamp_ns, np.int64),
            units=dict(units or {}),
            frame=frame,
            frame_ids=frame_ids,
        )
        return stream.with_time_basis(time_basis)

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def with_time_basis(self, basis: TimeBasis) -> Stream:
        """Return the same stream indexed by another recorded time (rows keep their order).

        Raises:
            ValueError: If ``HEADER`` is asked of a stream whose messages have no header.
        """
        if basis is TimeBasis.LOG:
            t = self.log_time_ns
        elif basis is TimeBasis.PUBLISH:
            t = self.publish_time_ns
        else:
            if self.header_stamp_ns is None:
                msg = f'{self.name}: expected messages with a header.stamp for time basis header, found {self.source.msgtype}'
                raise ValueError(msg)
            t = self.header_stamp_ns
        return replace(self, t_ns=t, time_basis=basis)

    def __getitem__(self, path: str) -> NDArray:
        return self.columns[path]

    @cached_property
    def quality(self) -> StreamQuality:
        """Time facts of ``t_ns`` in row order."""
        return assess(self.t_ns)

    def window(self, start_ns: int | None = None, stop_ns: int | None = None) -> Stream:
        """Return the rows with ``start_ns <= t_ns < stop_ns`` (half-open; ``None`` is open)."""
        return self._rows(in_window(self.t_ns, start_ns, stop_ns))

    def _rows(self, keep: NDArray) -> Stream:
        return replace(
            self,
            t_ns=self.t_ns[keep],
            columns={k: v[keep] for k, v in self.columns.items()},
            log_time_ns=self.log_time_ns[keep],
            publish_time_ns=self.publish_time_ns[keep],
            header_stamp_ns=None if self.header_stamp_ns is None else self.header_stamp_ns[keep],
        )

    @staticmethod
    def concatenate(parts: list[Stream]) -> Stream:
        """Join streams of one channel read in pieces (rows re-sorted by log time)."""
        if len(parts) == 1:
            return parts[0]
        first = parts[0]
        cols = {k: np.concatenate([p.columns[k] for p in parts]) for k in first.columns}
        header = None
        if first.header_stamp_ns is not None:
            header = np.concatenate([p.header_stamp_ns for p in parts])  # type: ignore[misc]
        frame_ids = tuple(dict.fromkeys(f for p in parts for f in p.frame_ids))
        return Stream.from_columns(
            first.name,
            np.concatenate([p.log_time_ns for p in parts]),
            cols,
            first.source,
            publish_time_ns=np.concatenate([p.publish_time_ns for p in parts]),
            header_stamp_ns=header,
            time_basis=first.time_basis,
            units=first.units,
            frame=first.frame,
            frame_ids=frame_ids,
        )


@dataclass
class Pass:
    """A recorded pass: named streams read from one log, and what the reader had to say.

    Attributes:
        path: The log.
        format: ``mcap``, ``rosbag1`` or ``rosbag2``.
        streams: Streams by name.
        warnings: Damage and notices met while reading.
    """

    path: Path
    format: str
    streams: dict[str, Stream]
    warnings: list[Damage | Notice] = field(default_factory=list)

    def __getitem__(self, name: str) -> Stream:
        return self.streams[name]

    def __contains__(self, name: object) -> bool:
        return name in self.streams

    @property
    def start_ns(self) -> int:
        """Earliest index time over all streams (0 when empty)."""
        firsts = [int(s.t_ns.min()) for s in self.streams.values() if len(s)]
        return min(firsts) if firsts else 0

    @property
    def end_ns(self) -> int:
        """Latest index time over all streams (0 when empty)."""
        lasts = [int(s.t_ns.max()) for s in self.streams.values() if len(s)]
        return max(lasts) if lasts else 0
