"""What every reader shares: the context-manager life cycle and per-message iteration."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

from ingest.damage import Damage, Notice
from ingest.raw_messages import ChannelInfo, RawBatch, RawMessage


class LogReader:
    """Base of the MCAP, ROS 1 and ROS 2 readers.

    A reader yields undecoded messages in batches (``iter_batches``); everything else is
    derived from that. Subclasses set ``path``, ``warnings`` and ``format_name``.
    """

    format_name = ''
    path: Path
    warnings: list[Damage | Notice]

    def close(self) -> None:
        """Release the files the reader holds."""

    def __enter__(self) -> LogReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def channels(self) -> dict[int, ChannelInfo]:
        """Channels by id."""
        raise NotImplementedError

    def iter_batches(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[RawBatch]:
        """Yield undecoded messages in batches; the window ``[start_ns, stop_ns)`` is half-open."""
        raise NotImplementedError

    def iter_messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
        *,
        log_time_order: bool = True,
    ) -> Iterator[RawMessage]:
        """Yield undecoded messages one at a time (window half-open, integer ns of log time).

        Args:
            topics: Topics to keep (all when ``None``).
            start_ns: Inclusive start of the log-time window.
            stop_ns: Exclusive end of the log-time window.
            log_time_order: Sort by log time (stable); otherwise the order the log holds them.

        Yields:
            Messages.
        """
        msgs = [m for b in self.iter_batches(topics, start_ns, stop_ns) for m in b.iter_messages()]
        if log_time_order:
            msgs.sort(key=lambda m: m.log_time_ns)
        yield from msgs
