"""Errors raised by the ingest stage.

Every error names the file and, where it applies, the byte offset or the key, says what was
expected and what was found. Third-party exceptions are wrapped at our boundary with
``raise ... from err`` so that the cause chain survives.
"""

from __future__ import annotations

from pathlib import Path


class IngestError(Exception):
    """Base class of every error the ingest stage raises."""


class FormatError(IngestError, ValueError):
    """A file is not in the format it claims, or a record in it is malformed."""

    def __init__(self, path: Path | str, offset: int | None, expected: str, found: str) -> None:
        self.path = Path(path)
        self.offset = offset
        self.expected = expected
        self.found = found
        where = f'byte {offset}: ' if offset is not None else ''
        super().__init__(f'{self.path.name}: {where}expected {expected}, found {found}')


class TruncatedError(FormatError):
    """A file ends inside a record (raised only in strict mode; salvage reports it instead)."""


class CrcError(IngestError, ValueError):
    """A stored CRC does not match the bytes it covers."""

    def __init__(
        self, path: Path | str, offset: int, what: str, expected: int, computed: int
    ) -> None:
        self.path = Path(path)
        self.offset = offset
        self.expected = expected
        self.computed = computed
        super().__init__(
            f'{self.path.name}: byte {offset}: {what} CRC expected {expected:#010x}, '
            f'computed {computed:#010x}'
        )


class MissingTypeError(IngestError, LookupError):
    """A message type has no definition in the file nor in the user-supplied definitions."""

    def __init__(self, path: Path | str, topic: str, msgtype: str) -> None:
        self.path = Path(path)
        self.topic = topic
        self.msgtype = msgtype
        super().__init__(
            f'{self.path.name}: topic {topic!r}: expected a definition of message type '
            f'{msgtype!r}, found none in the file; pass its .msg or .idl file with '
            f'--types (or types= in Python)'
        )


class UnsupportedEncodingError(IngestError, ValueError):
    """A channel's message or schema encoding has no decoder."""

    def __init__(self, path: Path | str, topic: str, encoding: str) -> None:
        self.path = Path(path)
        self.topic = topic
        self.encoding = encoding
        super().__init__(
            f'{self.path.name}: topic {topic!r}: expected message encoding cdr, ros1, json '
            f'or protobuf, found {encoding!r}'
        )


class ConversionError(IngestError, ValueError):
    """A channel whose messages the target format cannot hold."""

    def __init__(
        self, path: Path | str, topic: str, encoding: str, schema: str, target: str
    ) -> None:
        self.path = Path(path)
        self.topic = topic
        holds = 'ROS 1 or CDR messages' if target != 'mcap' else 'messages of a log'
        super().__init__(
            f'{self.path.name}: channel {topic!r} ({schema}, {encoding}): expected {holds} '
            f'to write into {target}, found {encoding}; nothing written'
        )


class FieldError(IngestError, KeyError):
    """A requested field path does not exist in a message type."""

    def __init__(self, msgtype: str, field: str, known: list[str]) -> None:
        self.msgtype = msgtype
        self.field = field
        self.known = known
        close = [k for k in known if k.split('.')[0] == field.split('.')[0]][:5] or known[:8]
        super().__init__(
            f'{msgtype}: expected a field path such as {", ".join(close)}, found {field!r}'
        )

    def __str__(self) -> str:
        return str(self.args[0])


class MissionConfigError(IngestError, ValueError):
    """A mission file has a missing, misspelled or ill-typed key."""

    def __init__(self, path: Path | str, key: str, expected: str, found: str) -> None:
        self.path = Path(path)
        self.key = key
        self.expected = expected
        self.found = found
        super().__init__(f'{self.path.name}: {key}: expected {expected}, found {found}')
