"""A progress bar over the named steps of a long job (simulate, replay, demo), on stderr.

A job calls the bar with the name of each step as the step begins; the bar advances over the
step just finished and logs its duration above itself, so a terminal shows where the job is
and a captured stderr keeps how long each step took. The steps themselves are compiled loops
with no Python between epochs to report from, hence one tick per step rather than per epoch.
"""

from __future__ import annotations

import sys
import time
from types import TracebackType


def peak_resident_mb() -> float:
    """The process's peak resident memory so far, MB (0 where the platform does not say)."""
    try:
        import resource
    except ImportError:  # not on Windows
        return 0.0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1024**2 if sys.platform == 'darwin' else peak / 1024  # bytes there, kB here


class StepProgress:
    """``rich`` progress over a job's steps; ``enabled=False`` makes every call a no-op.

    Args:
        title: What the job is (``replay``).
        total: The number of steps expected (the bar grows if more come).
        enabled: Draw and log (False under ``--quiet`` or ``--json``).
    """

    def __init__(self, title: str, total: int, *, enabled: bool = True) -> None:
        self.title = title
        self.total = total
        self.enabled = enabled
        self.durations: dict[str, float] = {}
        self.peak_mb: dict[str, float] = {}  # the process's peak resident memory at each step's end
        self._current: str | None = None
        self._since = 0.0
        self._bar = None
        self._task = None
        self._console = None

    def __enter__(self) -> StepProgress:
        if self.enabled:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                SpinnerColumn,
                TextColumn,
                TimeElapsedColumn,
            )

            # no source location after each line (log_path); the bar only on a terminal, where
            # it redraws: on a captured stderr it would leave its last frame among the logs (and
            # older rich writes a blank line when even a disabled bar stops)
            self._console = console = Console(stderr=True, log_path=False)
            if console.is_terminal:
                self._bar = Progress(
                    SpinnerColumn(),
                    TextColumn('[bold]{task.description}'),
                    BarColumn(),
                    MofNCompleteColumn(),
                    TimeElapsedColumn(),
                    console=console,
                )
                self._bar.start()
                self._task = self._bar.add_task(self.title, total=self.total)
        return self

    def __call__(self, step: str) -> None:
        """Begin ``step`` (the previous step, if any, is done)."""
        self._finish_current()
        self._current, self._since = step, time.perf_counter()
        done = len(self.durations)
        grown = self.enabled and done >= self.total
        if grown:
            self.total = done + 1
        if self._bar is not None:
            if grown:
                self._bar.update(self._task, total=self.total)
            self._bar.update(self._task, description=f'{self.title}: {step}')

    def _finish_current(self) -> None:
        if self._current is None:
            return
        dt = time.perf_counter() - self._since
        self.durations[self._current] = self.durations.get(self._current, 0.0) + dt
        self.peak_mb[self._current] = peak_resident_mb()
        if self._console is not None:
            self._console.log(f'{self._current}: {dt:.2f} s')
        if self._bar is not None:
            self._bar.advance(self._task)
        self._current = None

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self._finish_current()
        if self._bar is not None:
            if exc_type is None:
                self._bar.update(
                    self._task, total=len(self.durations), completed=len(self.durations),
                    description=f'{self.title}: done',
                )  # fmt: skip
            self._bar.stop()
        elif self._console is not None and exc_type is None:  # no bar: the end as a log line
            self._console.log(f'{self.title}: done, {sum(self.durations.values()):.2f} s')


__all__ = ['StepProgress']
