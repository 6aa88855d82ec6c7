"""The layout a log without a self-describing format needs: packets' fields, or a table's columns.

A layout file is TOML: ``[time]`` and ``[apid.N]`` tables for CCSDS space packets
(``ingest.packet_layout``), or a ``[table]`` table for a parameter table
(``ingest.table_layout``); a ``.csv`` layout is ccsdspy's packet CSV.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from ingest.errors import MissionConfigError
from ingest.input_files import check_input_file
from ingest.packet_layout import PacketLayouts, layouts_from_table, read_layout_csv
from ingest.table_layout import TableLayout, table_layout_from_table
from ingest.time_codes import TimeCode

Layout = PacketLayouts | TableLayout


def layout_from_document(path: Path, doc: dict) -> Layout:
    """The layout a parsed TOML document declares (errors name ``path`` and the key)."""
    if 'table' in doc:
        extra = sorted(set(doc) - {'table'})
        if extra:
            raise MissionConfigError(
                path, extra[0], 'only [table] in a table layout', 'other tables'
            )
        return table_layout_from_table(path, 'table', doc['table'])
    return layouts_from_table(path, doc)


def read_layout(path: Path | str) -> Layout:
    """Read a layout file: packets (TOML or ccsdspy CSV) or a table (TOML with ``[table]``).

    Raises:
        MissionConfigError: Naming the file and the key or line that is wrong.
    """
    path = Path(path)
    if path.suffix.lower() == '.csv':
        return PacketLayouts(path, TimeCode(), {}, read_layout_csv(path))
    check_input_file(path, 'packet layout')
    try:
        doc = tomllib.loads(path.read_text(encoding='utf-8'))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise MissionConfigError(path, 'TOML', 'a TOML layout', str(err)) from None
    return layout_from_document(path, doc)


__all__ = ['Layout', 'layout_from_document', 'read_layout']
