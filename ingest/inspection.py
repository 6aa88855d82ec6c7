"""What ``marmotte inspect`` reports: format, span, and per channel counts, rates, gaps, anomalies."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ingest.log_layout import Layout
from ingest.quality import StreamQuality, assess
from ingest.sniff import open_log


@dataclass(frozen=True)
class ChannelReport:
    """One channel's facts (times are log times, integer ns)."""

    topic: str
    schema: str
    encoding: str
    count: int
    first_ns: int
    last_ns: int
    rate_hz: float
    gaps: int
    longest_gap_s: float
    duplicate_stamps: int
    backwards_in_file: int


@dataclass(frozen=True)
class LogReport:
    """A whole log's facts, as ``inspect --json`` prints them."""

    path: str
    format: str
    message_count: int
    start_ns: int
    end_ns: int
    channels: list[ChannelReport]
    warnings: list[str] = field(default_factory=list)
    indexed: bool | None = None

    @property
    def duration_s(self) -> float:
        """Span from the first to the last message, in seconds."""
        return (self.end_ns - self.start_ns) * 1e-9

    def as_dict(self) -> dict[str, Any]:
        """The JSON form (``inspect --json``)."""
        out = asdict(self)
        out['duration_s'] = self.duration_s
        return out


def inspect_log(path: Path | str, layouts: Layout | None = None) -> LogReport:
    """Read every message's log time (no decoding) and summarize the log.

    ``backwards_in_file`` counts messages whose log time is earlier than the previous one of
    the same channel in file order (an out-of-order recording, or a clock jump).

    Args:
        path: An MCAP file, a ROS 1 bag, or a ROS 2 bag (or packets, with ``layouts``).
        layouts: The layout of a file of CCSDS space packets or of a parameter table.

    Returns:
        The report; damage and count mismatches are in ``warnings``.
    """
    with open_log(path, layouts=layouts) as reader:
        times: dict[int, list[np.ndarray]] = {}
        for batch in reader.iter_batches():
            times.setdefault(batch.channel.id, []).append(batch.log_time_ns)
        channels = reader.channels
        reports = []
        counts: dict[str, int] = {}
        for cid, info in channels.items():
            parts = times.get(cid, [])
            t = np.concatenate(parts) if parts else np.zeros(0, np.int64)
            back = int(np.count_nonzero(np.diff(t) < 0)) if t.size > 1 else 0
            q: StreamQuality = assess(np.sort(t, kind='stable'))
            reports.append(
                ChannelReport(
                    topic=info.topic,
                    schema=info.schema_name,
                    encoding=info.encoding,
                    count=q.count,
                    first_ns=q.first_ns,
                    last_ns=q.last_ns,
                    rate_hz=round(q.rate_hz, 6),
                    gaps=len(q.gaps),
                    longest_gap_s=max((g.duration_s for g in q.gaps), default=0.0),
                    duplicate_stamps=q.duplicate_stamps,
                    backwards_in_file=back,
                )
            )
            counts[info.topic] = counts.get(info.topic, 0) + q.count
        check = getattr(reader, 'check_counts', None)
        if check is not None:
            check(counts)
        warnings = [str(w) for w in reader.warnings]
        for rep in reports:
            if rep.gaps:
                warnings.append(f'{rep.topic}: {rep.gaps} gaps (longest {rep.longest_gap_s:.3f} s)')
            if rep.backwards_in_file:
                warnings.append(
                    f'{rep.topic}: {rep.backwards_in_file} log times going backwards in file order'
                )
            if rep.duplicate_stamps:
                warnings.append(f'{rep.topic}: {rep.duplicate_stamps} duplicate log times')
        nonempty = [r for r in reports if r.count]
        return LogReport(
            path=str(reader.path),
            format=reader.format_name,
            message_count=sum(r.count for r in reports),
            start_ns=min((r.first_ns for r in nonempty), default=0),
            end_ns=max((r.last_ns for r in nonempty), default=0),
            channels=reports,
            warnings=warnings,
            indexed=getattr(reader, 'indexed', None),
        )
