"""Export decoded columns to Parquet, CSV or NPZ: one table per topic, the time column first."""

from __future__ import annotations

import csv
import json
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ingest.atomic import atomic_output
from ingest.stream import Stream

FORMATS = ('parquet', 'csv', 'npz')


def _safe(topic: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', topic.strip('/')) or 'root'


def _flat_columns(stream: Stream) -> dict[str, np.ndarray]:
    """Columns with the times first; an (N, k) column becomes k columns ``path[i]``."""
    out: dict[str, np.ndarray] = {
        't_ns': stream.t_ns,
        'log_time_ns': stream.log_time_ns,
        'publish_time_ns': stream.publish_time_ns,
    }
    if stream.header_stamp_ns is not None:
        out['header_stamp_ns'] = stream.header_stamp_ns
    for path, col in stream.columns.items():
        if col.dtype == object:
            out[path] = np.array([_jsonable(v) for v in col], dtype=object)
        elif col.ndim == 2:
            for i in range(col.shape[1]):
                out[f'{path}[{i}]'] = col[:, i]
        else:
            out[path] = col
    return out


def _jsonable(value: object) -> object:
    if isinstance(value, str | int | float | bool) or value is None:
        return value
    if isinstance(value, np.ndarray):
        return json.dumps(value.tolist())
    return json.dumps(value, default=lambda o: o.tolist() if isinstance(o, np.ndarray) else str(o))


def export_streams(streams: Sequence[Stream], out: Path | str, fmt: str) -> list[Path]:
    """Write each stream as a table; with several streams ``out`` is a directory.

    Args:
        streams: The streams (one per topic).
        out: Output file (one stream) or directory (several).
        fmt: ``parquet``, ``csv`` or ``npz``.

    Returns:
        The files written (each written atomically).

    Raises:
        ValueError: If the format is unknown.
    """
    if fmt not in FORMATS:
        msg = f'expected an export format in {FORMATS}, found {fmt!r}'
        raise ValueError(msg)
    out = Path(out)
    targets: list[tuple[Stream, Path]]
    if len(streams) == 1 and out.suffix:
        targets = [(streams[0], out)]
    else:
        targets = [(s, out / f'{_safe(s.name)}.{fmt}') for s in streams]
    written = []
    for stream, target in targets:
        cols = _flat_columns(stream)
        if fmt == 'parquet':
            table = pa.table(
                {k: pa.array(v.tolist() if v.dtype == object else v) for k, v in cols.items()}
            )
            meta = {
                b'marmotte.topic': stream.source.topic.encode(),
                b'marmotte.msgtype': stream.source.msgtype.encode(),
                b'marmotte.time_basis': stream.time_basis.value.encode(),
            }
            table = table.replace_schema_metadata(meta)
            with atomic_output(target) as handle:
                pq.write_table(table, handle)
        elif fmt == 'csv':
            with atomic_output(target, 'w') as handle:
                writer = csv.writer(handle)
                writer.writerow(list(cols))
                arrays = list(cols.values())
                for i in range(len(stream)):
                    writer.writerow(
                        [a[i].item() if hasattr(a[i], 'item') else a[i] for a in arrays]
                    )
        else:
            with atomic_output(target) as handle:
                np.savez(
                    handle,
                    **{k: (v if v.dtype != object else v.astype(str)) for k, v in cols.items()},
                )
        written.append(target)
    return written


__all__ = ['FORMATS', 'export_streams']
