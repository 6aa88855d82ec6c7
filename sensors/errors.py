"""Errors raised by the sensors stage."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray


class SensorError(Exception):
    """Base class of every error the sensors stage raises."""


class SensorConfigError(SensorError, ValueError):
    """A sensor definition has a missing, misspelled or ill-typed key, or an impossible value."""

    def __init__(
        self, path: Path | str | None, sensor: str, key: str, expected: str, found: str
    ) -> None:
        self.path = None if path is None else Path(path)
        self.sensor = sensor
        self.key = key
        self.expected = expected
        self.found = found
        where = f'{self.path.name}: ' if self.path is not None else ''
        super().__init__(f'{where}[sensors.{sensor}] {key}: expected {expected}, found {found}')

    def with_table(self, table: str) -> SensorConfigError:
        """The same error about another mission-file table (``[orbit]``) than a sensor's."""
        where = f'{self.path.name}: ' if self.path is not None else ''
        self.args = (f'{where}[{table}] {self.key}: expected {self.expected}, found {self.found}',)
        return self


class OutOfRangeError(SensorError, ValueError):
    """Some epochs fall outside a model's span (the mask says which)."""

    def __init__(self, what: str, mask: NDArray[np.bool_], span: str) -> None:
        self.mask = mask
        super().__init__(f'{what}: {int(mask.sum())} of {mask.size} epochs outside {span}')


class FrameError(SensorError, ValueError):
    """A frame is unknown, or a rotation given for a mounting is not a rotation."""
