"""Stream model and time facts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ingest.quality import assess
from ingest.stream import Stream, StreamSource, TimeBasis

SRC = StreamSource(Path('x.mcap'), 'mcap', '/t', 'pkg/msg/T', 'cdr')


def test_quality_counts_gaps_duplicates_and_backwards():
    t = np.array([0, 10, 20, 20, 30, 25, 40, 200, 210], dtype=np.int64)
    q = assess(t)
    assert q.rate_hz == pytest.approx(1e8)
    assert [(g.start_ns, g.stop_ns) for g in q.gaps] == [(40, 200)]
    assert q.duplicate_stamps == 1
    assert q.backwards == 1 and q.first_backwards_ns == 25


def test_stream_sorts_by_log_time_and_switches_basis():
    log = np.array([30, 10, 20], dtype=np.int64)
    header = np.array([29, 9, 21], dtype=np.int64)
    s = Stream.from_columns('s', log, {'v': np.array([3.0, 1.0, 2.0])}, SRC, header_stamp_ns=header)
    assert s.t_ns.tolist() == [10, 20, 30]
    assert s['v'].tolist() == [1.0, 2.0, 3.0]
    h = s.with_time_basis(TimeBasis.HEADER)
    assert h.t_ns.tolist() == [9, 21, 29]
    assert h.window(10, 29)['v'].tolist() == [2.0]


def test_header_basis_needs_a_header():
    s = Stream.from_columns('s', np.array([1]), {}, SRC)
    with pytest.raises(ValueError, match=r'expected messages with a header\.stamp'):
        s.with_time_basis(TimeBasis.HEADER)
