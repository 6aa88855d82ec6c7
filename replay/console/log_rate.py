"""The server's log lines on stderr, rate-limited: a flood of one message is a count, not a flood.

The WebSocket server logs one warning per invalid frame a client sends (2,000 frames in
0.03 s from one hostile client). ``RateLimit`` lets through at most ``burst`` records of one logger and
level per ``window_s``; the rest are counted, and the first record after the window says how
many were suppressed.
"""

from __future__ import annotations

import logging
import sys
import time


class RateLimit(logging.Filter):
    """At most ``burst`` records per (logger, level) per ``window_s``; the rest counted."""

    def __init__(self, burst: int = 5, window_s: float = 1.0) -> None:
        super().__init__()
        self.burst = burst
        self.window_s = window_s
        self._windows: dict[tuple[str, int], list[float | int]] = {}
        self.suppressed = 0

    def filter(self, record: logging.LogRecord) -> bool:
        """Whether the record goes through (the burst of its window), counting the rest."""
        key = (record.name, record.levelno)
        now = time.monotonic()
        start, count, dropped = self._windows.get(key, (now, 0, 0))
        if now - start >= self.window_s:
            if dropped:
                record.msg = f'{record.msg} ({dropped} similar messages suppressed in the last {self.window_s:g} s)'
            start, count, dropped = now, 0, 0
        count += 1
        keep = count <= self.burst
        if not keep:
            dropped += 1
            self.suppressed += 1
        self._windows[key] = [start, count, dropped]
        return keep


def quiet_server_logging(burst: int = 5, window_s: float = 1.0) -> RateLimit:
    """Warnings of the server's loggers (``marmotte.serve``) on stderr, through ``RateLimit``."""
    limit = RateLimit(burst, window_s)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter('marmotte serve: %(message)s'))
    handler.addFilter(limit)
    logger = logging.getLogger('marmotte.serve')
    logger.addHandler(handler)
    logger.setLevel(logging.WARNING)
    logger.propagate = False
    return limit


__all__ = ['RateLimit', 'quiet_server_logging']
