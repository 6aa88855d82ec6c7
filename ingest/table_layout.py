"""How a parameter table (CSV or Parquet, exported by a mission control system) is laid out.

Declared in a layout file or a mission file as a ``[table]`` table::

    [table]
    form = "long"              # long: one row per sample; wide: one column per parameter
    time = "time"              # the time column
    time_format = "iso"        # iso (UTC, ISO-8601) | seconds | ns
    scale = "GPS"              # seconds and ns: the count's scale, TAI | GPS | UTC
    epoch = "1980-01-06T00:00:00"   # seconds and ns: the count's epoch, in that scale
    parameter = "parameter"    # long form: the column naming the parameter
    value = "engineering"      # long form: the value column
    raw = "raw"                # long form: the raw-count column (optional)
    unit = "unit"              # long form: the unit column (optional; its first value per
                               # parameter is the parameter's unit)

Every key has a default (shown) but ``form``, which is ``long`` when the table has the
``parameter`` column and ``wide`` otherwise, and ``time_format``, which is ``iso`` for a text or
timestamp column and ``seconds`` for a number. ``raw`` and ``unit`` are read when the column exists.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ingest.errors import MissionConfigError
from ingest.time_codes import SCALES, count_ns_from_iso

PARQUET_MAGIC = b'PAR1'  # a Parquet file's first (and last) bytes; anything else is read as CSV

FORMS = ('long', 'wide')
TIME_FORMATS = ('iso', 'seconds', 'ns')
UNIX_EPOCH = '1970-01-01T00:00:00'


@dataclass(frozen=True)
class TableLayout:
    """The columns of a parameter table and how its times read (see the module)."""

    form: str | None = None
    time: str = 'time'
    time_format: str | None = None
    scale: str = 'UTC'
    epoch: str = UNIX_EPOCH
    parameter: str = 'parameter'
    value: str = 'engineering'
    raw: str = 'raw'
    unit: str = 'unit'

    @property
    def epoch_ns(self) -> int:
        """The epoch as a Unix-style count of ``scale``, ns."""
        return count_ns_from_iso(self.epoch)


def table_layout_from_table(path: Path, key: str, table: object) -> TableLayout:
    """A ``TableLayout`` from a TOML table, checked; errors name ``path`` and the key."""
    if not isinstance(table, dict):
        raise MissionConfigError(path, key, 'a table', repr(table))
    known = set(TableLayout.__dataclass_fields__)
    unknown = set(table) - known
    if unknown:
        raise MissionConfigError(path, key, ', '.join(sorted(known)), ', '.join(sorted(unknown)))
    for k, v in table.items():
        if not isinstance(v, str) or not v.strip():
            raise MissionConfigError(path, f'{key}.{k}', 'a non-empty string', repr(v))
    choices = {'form': FORMS, 'time_format': TIME_FORMATS, 'scale': SCALES}
    for k, allowed in choices.items():
        if k in table and table[k] not in allowed:
            raise MissionConfigError(path, f'{key}.{k}', ' or '.join(allowed), repr(table[k]))
    layout = TableLayout(**table)
    try:
        layout.epoch_ns  # noqa: B018 - parsed for its error
    except ValueError:
        raise MissionConfigError(
            path, f'{key}.epoch', 'an ISO-8601 date', repr(layout.epoch)
        ) from None
    return layout


__all__ = ['FORMS', 'PARQUET_MAGIC', 'TIME_FORMATS', 'TableLayout', 'table_layout_from_table']
