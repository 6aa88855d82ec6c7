"""``console.json``: the replay's plots for the operator console (``marmotte serve``).

One document beside ``summary.json``, written atomically: ``t0_ns`` (the first filter step,
UTC ns), ``duration_s`` and ``figures``, the same plotly figures as the report
(``replay.outputs.pass_figures``: UTC date axes, gaps as breaks, at most two samples per pixel
column of a wide screen, events and expected outages marked).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ingest.atomic import atomic_output
from replay.analysis.replay_types import ReplayResult
from replay.outputs.pass_figures import figures_json, pass_figures


def console_document(res: ReplayResult, doc: dict[str, Any], figures: str | None = None) -> str:
    """The console's document as JSON text.

    Args:
        res: The replay.
        doc: Its summary.
        figures: Its figures as ``figures_json`` gives them (made here when not given).
    """
    t0 = int(res.fi.t_ns[0])
    head = json.dumps({'t0_ns': t0, 'duration_s': (int(res.fi.t_ns[-1]) - t0) * 1e-9})
    if figures is None:
        figures = figures_json(pass_figures(res, doc))
    return head[:-1] + ',"figures":' + figures + '}'


def write_console_series(
    res: ReplayResult, doc: dict[str, Any], path: Path, figures: str | None = None
) -> Path:
    """``console.json``, atomically (``figures``: as :func:`console_document` takes them)."""
    with atomic_output(path, 'w') as handle:
        handle.write(console_document(res, doc, figures))
    return path


__all__ = ['console_document', 'write_console_series']
