"""Parameter tables (CSV or Parquet, long or wide form) read as a log: one topic per parameter.

A mission control system exports telemetry parameters as tables: the **long** form has one row
per sample (``time, parameter, raw, engineering``), the **wide** form one column per parameter
(an empty cell: no sample). Either way each parameter becomes a channel whose topic is its name
and whose stream has the column ``value`` (the engineering value) and, in the long form with a
raw column, ``raw``. A mission combines parameters into a vector stream by listing them as its
``topic`` (``ingest.mission``).

The file is streamed with pyarrow in record batches (``ParquetFile.iter_batches``,
``pyarrow.csv.open_csv``), twice: once for the parameters and their times (what ``inspect``
needs), once for the values of the parameters asked for, so memory holds the asked-for columns
and one batch, however long the table. Times are read exactly: ISO-8601 text (UTC) through
pyarrow's parser, seconds as text split at the decimal point (no float rounding), integer ns,
or a timestamp column; counts of TAI or GPS are turned into UTC (``ingest.time_codes``).
A row whose time or value cannot be read is dropped and reported with its row number.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
from numpy.typing import NDArray

from ingest.damage import Damage, Notice
from ingest.errors import FormatError
from ingest.input_files import check_input_file
from ingest.log_reader import LogReader
from ingest.raw_messages import ChannelInfo, RawBatch, in_window
from ingest.stream import Stream, StreamSource
from ingest.table_layout import PARQUET_MAGIC, TableLayout
from ingest.time_codes import NS_PER_S, utc_ns_from_count

#: Rows per record batch: small enough that one batch and its temporaries stay far below the
#: result (a 10M-row table peaks at 460 MB, 240 MB of it the result).
BATCH_ROWS = 1 << 17
ENCODING = 'table'


def _parse_iso(col: pa.Array) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """UTC ns of ISO-8601 text (``Z`` or ``+00:00`` or no zone), and which rows parsed."""
    text = pc.replace_substring_regex(pc.utf8_trim_whitespace(col), r'(Z|[+]00:?00)$', '')
    try:
        ns = pc.cast(text, pa.timestamp('ns')).cast(pa.int64())
        return ns.to_numpy(zero_copy_only=False).astype(np.int64), ~np.asarray(ns.is_null())
    except pa.ArrowInvalid:  # a bad cell: find it (the slow path, only on damage)
        out = np.zeros(len(text), np.int64)
        ok = np.zeros(len(text), np.bool_)
        for i, v in enumerate(text.to_pylist()):
            try:
                out[i] = np.datetime64(v, 'ns').astype(np.int64)
                ok[i] = v is not None and out[i] != np.iinfo(np.int64).min
            except (ValueError, TypeError):
                pass
        return out, ok


#: Decimal seconds as tables write them: a sign, digits, and up to 9 decimals (ns, exactly).
_SECONDS = r'^[+-]?[0-9]{1,18}([.][0-9]{0,9})?$'
#: The most whole seconds whose ns fit an int64 (292 years either side of the epoch).
_MAX_WHOLE_S = 9_223_372_035


def _parse_seconds_text(col: pa.Array) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Ns of decimal seconds written as text, exactly (``1419120018.123456789``).

    Vectorized by pyarrow: whole seconds and the decimals (padded to 9 digits) as integers,
    never through a float (a float has 16 digits: not the ns of 1.4e9 s).
    """
    text = pc.utf8_trim_whitespace(col.cast(pa.string()))
    ok = pc.fill_null(pc.match_substring_regex(text, _SECONDS), False)
    good = pc.if_else(ok, text, '0')
    neg = pc.starts_with(good, '-')
    parts = pc.extract_regex(good, r'^[+-]?(?P<whole>[0-9]+)(?:[.](?P<frac>[0-9]*))?$')
    whole = pc.struct_field(parts, 'whole')
    frac = pc.utf8_rpad(pc.fill_null(pc.struct_field(parts, 'frac'), ''), 9, '0')
    seconds = pc.cast(whole, pa.int64())
    fits = pc.less_equal(seconds, _MAX_WHOLE_S)  # beyond, the ns would overflow an int64
    ok = pc.and_(ok, fits)
    seconds = pc.if_else(fits, seconds, 0)
    ns = pc.add(pc.multiply(seconds, NS_PER_S), pc.cast(frac, pa.int64()))
    ns = pc.if_else(neg, pc.negate(ns), ns)
    return ns.to_numpy(zero_copy_only=False).astype(np.int64), np.asarray(ok)


def _count_ns(col: pa.Array, fmt: str) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """The time column as ns of its own scale (a Unix-style count from the epoch for numbers)."""
    t = col.type
    if pa.types.is_timestamp(t):
        ns = col.cast(pa.timestamp('ns', tz=t.tz)).cast(pa.int64())
        return ns.to_numpy(zero_copy_only=False).astype(np.int64), ~np.asarray(ns.is_null())
    if pa.types.is_string(t) or pa.types.is_large_string(t):
        return _parse_iso(col) if fmt == 'iso' else _parse_seconds_text(col)
    ok = ~np.asarray(col.is_null())
    if pa.types.is_integer(t):
        values = col.fill_null(0).to_numpy().astype(np.int64)
        return (values if fmt == 'ns' else values * NS_PER_S), ok
    values = col.to_numpy(zero_copy_only=False)
    if fmt == 'ns':
        f = values.astype(np.float64)
        ok &= np.isfinite(f)
        return np.where(ok, f, 0.0).astype(np.int64), ok
    f = values.astype(np.float64)
    ok &= np.isfinite(f)
    return np.round(np.where(ok, f, 0.0) * NS_PER_S).astype(np.int64), ok


class TableReader(LogReader):
    """Read a CSV or Parquet parameter table as a log (see the module).

    Args:
        path: The table.
        layout: Its columns and time format.
        strict: Raise on the first damaged row instead of dropping it.

    Raises:
        FormatError: If the file is not a table of the layout (no time column, no parameter
            column in the long form), naming the file and the column.
    """

    format_name = 'table'

    def __init__(self, path: Path | str, layout: TableLayout, *, strict: bool = False) -> None:
        self.path = check_input_file(path, 'log')
        self.strict = strict
        self.warnings: list[Damage | Notice] = []
        with self.path.open('rb') as f:
            self.kind = 'parquet' if f.read(4) == PARQUET_MAGIC else 'csv'
        self.names = self._column_names()
        self.layout = self._resolved(layout)
        self._counts = self._scan()
        if not self._counts:
            raise FormatError(
                self.path, None, 'a table with samples', 'no row with a time and a value'
            )
        self._channels = {
            i: ChannelInfo(i, name, ENCODING, 'table/parameter', '', b'')
            for i, name in enumerate(sorted(self._counts))
        }

    # ----------------------------------------------------------------- the file
    def _column_names(self) -> list[str]:
        try:
            if self.kind == 'parquet':
                return list(pq.ParquetFile(self.path).schema_arrow.names)
            reader = pa_csv.open_csv(self.path)
            return list(reader.schema.names)
        except (pa.ArrowInvalid, OSError) as err:
            raise FormatError(
                self.path, None, f'a readable {self.kind.upper()} table', str(err)
            ) from None

    def _resolved(self, layout: TableLayout) -> TableLayout:
        if layout.time not in self.names:
            raise FormatError(
                self.path,
                None,
                f'a time column {layout.time!r}',
                f'columns {", ".join(self.names)}',
            )
        form = layout.form or ('long' if layout.parameter in self.names else 'wide')
        if form == 'long':
            for col in (layout.parameter, layout.value):
                if col not in self.names:
                    raise FormatError(
                        self.path,
                        None,
                        f'a long-form column {col!r}',
                        f'columns {", ".join(self.names)}',
                    )
        return replace(layout, form=form)

    def _batches(self, columns: list[str]) -> Iterator[pa.RecordBatch]:
        try:
            if self.kind == 'parquet':
                yield from pq.ParquetFile(self.path).iter_batches(
                    batch_size=BATCH_ROWS, columns=columns
                )
                return
            text = [self.layout.time] + (
                [self.layout.parameter] if self.layout.form == 'long' else []
            )
            if self.layout.time_format in (None, 'iso', 'seconds'):
                types = dict.fromkeys(text, pa.string())
            else:
                types = {self.layout.parameter: pa.string()} if self.layout.form == 'long' else {}
            convert = pa_csv.ConvertOptions(include_columns=columns, column_types=types)
            yield from pa_csv.open_csv(
                self.path,
                read_options=pa_csv.ReadOptions(block_size=16 << 20),
                convert_options=convert,
            )
        except (pa.ArrowInvalid, OSError) as err:
            raise FormatError(
                self.path, None, f'a readable {self.kind.upper()} table', str(err)
            ) from None

    def _utc_ns(self, col: pa.Array) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        lay = self.layout
        fmt = lay.time_format or _time_format(col)
        count, ok = _count_ns(col, fmt)
        if fmt != 'iso' and not pa.types.is_timestamp(col.type):
            count = count + lay.epoch_ns
            return utc_ns_from_count(count, lay.scale), ok
        return count, ok

    def _drop(self, first_row: int, bad: NDArray[np.bool_], what: str) -> None:
        rows = np.flatnonzero(bad)
        if rows.size == 0:
            return
        msg = f'row {first_row + int(rows[0]) + 2}: {what}'  # +2: 1-based, after the header
        if self.strict:
            raise FormatError(self.path, None, 'a readable row', msg)
        self.warnings.append(
            Damage(self.path, first_row + int(rows[0]), msg, f'{rows.size} rows', unit='row')
        )

    # ----------------------------------------------------------------- samples
    def _columns(self, values: bool, wanted: set[str] | None) -> list[str]:
        lay = self.layout
        if lay.form == 'wide':
            return [
                lay.time,
                *(n for n in self.names if n != lay.time and (wanted is None or n in wanted)),
            ]
        extra = [lay.raw] if values and lay.raw in self.names else []
        if not values and lay.unit in self.names:
            extra.append(lay.unit)
        return [lay.time, lay.parameter, lay.value, *extra]

    def _rows(
        self, batch: pa.RecordBatch, ok: NDArray[np.bool_], first: int, report: bool
    ) -> Iterator[tuple[str, NDArray[np.int64], dict[str, pa.Array]]]:
        """Per parameter of a batch: its rows with a time and a value, and its value columns."""
        lay = self.layout
        if lay.form == 'wide':
            for name in batch.schema.names:
                if name != lay.time:
                    col = batch.column(name)
                    yield name, np.flatnonzero(~np.asarray(col.is_null()) & ok), {'value': col}
            return
        coded = pc.dictionary_encode(batch.column(lay.parameter))
        codes = np.asarray(coded.indices.fill_null(-1))
        present = ~np.asarray(batch.column(lay.value).is_null())
        cols = {'value': batch.column(lay.value)}
        if lay.raw in batch.schema.names:
            cols['raw'] = batch.column(lay.raw)
        if lay.unit in batch.schema.names:
            cols['unit'] = batch.column(lay.unit)
        for code, name in enumerate(coded.dictionary.to_pylist()):
            mine = (codes == code) & ok
            if report:
                self._drop(first, mine & ~present, f'{name}: no value')
            if name is not None:
                yield name, np.flatnonzero(mine & present), cols

    def _scan(self) -> dict[str, int]:
        """First pass: how many samples each parameter has (and the damaged rows, said once)."""
        counts: dict[str, int] = {}
        self.units: dict[str, str] = {}
        first = 0
        for batch in self._batches(self._columns(False, None)):
            _, ok = self._utc_ns(batch.column(self.layout.time))
            self._drop(first, ~ok, f'time {self.layout.time!r} unreadable')
            for name, rows, cols in self._rows(batch, ok, first, True):
                counts[name] = counts.get(name, 0) + int(rows.size)
                if 'unit' in cols and name not in self.units and rows.size:
                    unit = cols['unit'][int(rows[0])].as_py()
                    if unit:
                        self.units[name] = str(unit).strip()
            first += batch.num_rows
        return {k: v for k, v in counts.items() if v}

    def _fill(
        self, wanted: set[str], values: bool, start_ns: int | None, stop_ns: int | None
    ) -> dict[str, tuple[NDArray[np.int64], dict[str, NDArray]]]:
        """Second pass: each wanted parameter's times (and values) in arrays sized by the scan.

        Filling arrays allocated once keeps the peak at the result's size: no list of pieces
        to concatenate.
        """
        out = {n: (np.empty(self._counts[n], np.int64), {}) for n in wanted if n in self._counts}
        fill = dict.fromkeys(out, 0)
        first = 0
        for batch in self._batches(self._columns(values, wanted)):
            t, ok = self._utc_ns(batch.column(self.layout.time))
            for name, rows, cols in self._rows(batch, ok, first, False):
                if name not in out:
                    continue
                tt = t[rows]
                keep = in_window(tt, start_ns, stop_ns)
                k, m = fill[name], int(keep.sum())
                times, columns = out[name]
                times[k : k + m] = tt[keep]
                for key, col in cols.items() if values else ():
                    if key == 'unit':
                        continue
                    piece = _values(col.take(pa.array(rows[keep])))
                    columns[key] = _room(columns.get(key), times.shape[0], piece.dtype)
                    columns[key][k : k + m] = piece
                fill[name] = k + m
            first += batch.num_rows
        return {
            n: (t[: fill[n]], {k: v[: fill[n]] for k, v in c.items()}) for n, (t, c) in out.items()
        }

    # ----------------------------------------------------------------- LogReader
    @property
    def channels(self) -> dict[int, ChannelInfo]:
        """One channel per parameter, in name order."""
        return dict(self._channels)

    def iter_batches(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[RawBatch]:
        """Each parameter's sample times as a batch of empty messages (for ``inspect``)."""
        names = {c.topic for c in self._channels.values()}
        wanted = names if topics is None else names & set(topics)
        filled = self._fill(wanted, False, start_ns, stop_ns)
        for channel in self._channels.values():
            if channel.topic in filled:
                t = filled[channel.topic][0]
                zeros = np.zeros(t.shape[0], np.int64)
                yield RawBatch(channel, t, t, zeros, np.zeros(0, np.uint8), zeros, zeros)

    def iter_streams(
        self,
        topics: Sequence[str] | None = None,
        fields: Mapping[str, Sequence[str] | None] | Sequence[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[Stream]:
        """Each asked-for parameter's samples as partial streams (``value``, ``raw``)."""
        names = {c.topic for c in self._channels.values()}
        wanted = names if topics is None else names & set(topics)
        for name, (t, cols) in sorted(self._fill(wanted, True, start_ns, stop_ns).items()):
            source = StreamSource(
                self.path, f'{self.kind}-table', name, 'table/parameter', ENCODING
            )
            units = {'value': self.units[name]} if name in self.units else {}
            yield Stream.from_columns(name, t, cols, source, header_stamp_ns=t, units=units)


_NUMBER = re.compile(r'[+-]?\d+(\.\d*)?')


def _time_format(col: pa.Array) -> str:
    """``iso`` for text that reads as a date and timestamps, ``seconds`` for numbers."""
    if pa.types.is_timestamp(col.type):
        return 'iso'
    if pa.types.is_string(col.type) or pa.types.is_large_string(col.type):
        first = next((v for v in col.to_pylist()[:64] if v), '')
        return 'seconds' if _NUMBER.fullmatch(first.strip()) else 'iso'
    return 'seconds'


def _room(column: NDArray | None, n: int, dtype: np.dtype) -> NDArray:
    """``column``, or a new one of ``n`` rows, able to hold values of ``dtype``."""
    if column is None:
        return np.empty(n, dtype)
    wider = np.dtype(object) if np.dtype(dtype).kind == 'O' else np.result_type(column.dtype, dtype)
    return column if wider == column.dtype else column.astype(wider)


def _values(col: pa.Array) -> NDArray:
    """A value column as numbers where they all are, else as text."""
    if pa.types.is_string(col.type) or pa.types.is_large_string(col.type):
        try:
            col = pc.cast(col, pa.float64())
        except pa.ArrowInvalid:
            return np.asarray(col.to_pylist(), dtype=object)
    return col.to_numpy(zero_copy_only=False)


__all__ = ['TableReader']
