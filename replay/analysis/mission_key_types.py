"""The types of the mission file's reference: a key (type, unit, range, default, meaning) and a table.

``mission_keys`` holds the tables themselves, built with the constructors here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Numbers beyond this magnitude are refused where a key has no tighter bound: nothing a
#: mission states is this large, and 1e308 overflows the first product it enters.
LARGEST = 1e12


@dataclass(frozen=True)
class Key:
    """One key of a table.

    Attributes:
        name: The key.
        kind: Its type: ``number``, ``integer``, ``bool``, ``string``, ``choice``, ``stream``
            (a ``[streams.*]`` name), ``field`` (a field path or a list of them), ``utc``
            (ISO-8601), ``vector3``, ``unit_vector3``, ``quaternion`` (x, y, z, w, unit),
            ``positive_vector3``, ``vector3_pair``, ``lines2`` (two strings), ``names3``
            (three strings), ``codes`` (a table of names to distinct integers), ``file`` (a regular file relative to the mission file, within
            the size limit of its kind ``what``).
        doc: What it means (one line; the reference and the drafted files print it).
        unit: Its unit (``-`` for none).
        default: The default as documented (``required``, or ``none``: absent means off).
        low, high: Its range (``low_open``/``high_open``: the bound excluded).
        choices: For ``choice``: the values accepted.
    """

    name: str
    kind: str
    doc: str
    unit: str = '-'
    default: str = 'none'
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    what: str = ''  # for ``file``: the kind of file (``ingest.input_files.LIMITS``)

    @property
    def required(self) -> bool:
        """The table is incomplete without it."""
        return self.default == 'required'

    def range_text(self) -> str:
        """``(0, 1)``, ``[0, 180]``, ``> 0``: the range as the reference prints it."""
        if self.low is None and self.high is None:
            return ''
        if self.high is None:
            return f'{">" if self.low_open else "≥"} {self.low:g}'
        if self.low is None:
            return f'{"<" if self.high_open else "≤"} {self.high:g}'
        left, right = '(' if self.low_open else '[', ')' if self.high_open else ']'
        return f'{left}{self.low:g}, {self.high:g}{right}'


@dataclass(frozen=True)
class Table:
    """One table (``streams.*``: any name) and its keys."""

    name: str
    doc: str
    keys: tuple[Key, ...] = ()
    checked_by: str = ''  # another module checks its keys

    def key(self, name: str) -> Key | None:
        """The key called ``name``, or None."""
        return next((k for k in self.keys if k.name == name), None)


def number_key(
    name: str,
    doc: str,
    unit: str = '-',
    default: str = 'none',
    low: float | None = None,
    high: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> Key:
    """A number in [low, high] (``lo_open``/``hi_open``: that bound excluded)."""
    return Key(name, 'number', doc, unit, default, low, high, lo_open, hi_open)


def angle_sigma_key(name: str, doc: str, default: str = 'required', unit: str = 'rad') -> Key:
    """A 1σ angle, in (0, π]."""
    return number_key(name, doc, unit, default, 0.0, math.pi, lo_open=True)


def choice_key(name: str, doc: str, choices: tuple[str, ...], default: str = 'none') -> Key:
    """One of ``choices``."""
    return Key(name, 'choice', doc, '-', default, choices=choices)


def plain_key(name: str, kind: str, doc: str, default: str = 'none', unit: str = '-') -> Key:
    """A key of kind ``kind`` without a range."""
    return Key(name, kind, doc, unit, default)


def file_key(name: str, what: str, doc: str, default: str = 'none') -> Key:
    """A regular file relative to the mission file, of kind ``what``."""
    return Key(name, 'file', doc, '-', default, what=what)


__all__ = [
    'LARGEST',
    'Key',
    'Table',
    'angle_sigma_key',
    'choice_key',
    'file_key',
    'number_key',
    'plain_key',
]
