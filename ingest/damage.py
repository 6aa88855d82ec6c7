"""Damage records: what a reader could not read, where, and how much was lost."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Damage:
    """One damaged region of an input file.

    Readers salvage everything they can and append a ``Damage`` to their warnings for each
    region they had to skip. In strict mode the first one becomes an exception.

    Attributes:
        path: The damaged file.
        offset: Byte offset where the damage starts (or the record that holds it).
        what: What is wrong, in words ("file ends inside a Chunk record").
        lost: What was lost because of it ("17 messages", "the rest of the file").
        unit: What ``offset`` counts: ``byte``, or ``row`` for a table (0-based, data rows).
    """

    path: Path
    offset: int
    what: str
    lost: str
    unit: str = 'byte'

    def __str__(self) -> str:
        if self.unit == 'row':  # the message carries the row as a reader counts it
            return f'{self.path.name}: {self.what}; lost {self.lost}'
        return f'{self.path.name}: {self.unit} {self.offset}: {self.what}; lost {self.lost}'


@dataclass(frozen=True)
class Notice:
    """A fact about an input that is worth a warning but lost no data."""

    path: Path
    what: str

    def __str__(self) -> str:
        return f'{self.path.name}: {self.what}'


Warning_ = Damage | Notice
