"""``marmotte trend``: quantities across the passes of a catalog, as one self-contained page.

From ``passes.parquet`` (``replay.archive.pass_archive``): the gyro bias at the end of each pass,
each sensor's residual RMS, the attitude error against each comparison, and the event
counts, against the passes' start (days from the first). Passes that failed are listed with
their error. Inline SVG and the replay report's zoom, no network.
"""

from __future__ import annotations

import html
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ingest.atomic import atomic_output
from replay.outputs.svg_plot import COLOURS, CSS, ZOOM_JS, line_plot


def _utc(t_ns: int) -> str:
    return datetime.fromtimestamp(t_ns // 10**9, UTC).strftime('%Y-%m-%dT%H:%M:%SZ')


def trend_html(catalog: Path) -> str:
    """The trend page of a catalog directory."""
    import pyarrow.parquet as pq

    table = catalog / 'passes.parquet'
    if not table.is_file():
        msg = f'{catalog}: expected a catalog written by marmotte archive (its passes.parquet), found {"no such directory" if not catalog.exists() else "none"}'
        raise ValueError(msg)
    rows: list[dict[str, Any]] = pq.read_table(table).to_pylist()
    good = sorted((r for r in rows if r['status'] != 'failed'), key=lambda r: r['start_ns'])
    failed = [r for r in rows if r['status'] == 'failed']
    plots = []
    if good:
        t0 = good[0]['start_ns']
        days = np.array([(r['start_ns'] - t0) / 86400e9 for r in good])

        def col(name: str) -> np.ndarray:
            return np.array([np.nan if r.get(name) is None else r[name] for r in good], float)

        plots.append(
            line_plot(
                'gyro bias at the end of each pass (smoothed)', 'µrad/s', days,
                [(a, 1e6 * col(f'bias_final_{a}_rad_s'), COLOURS[i]) for i, a in enumerate('xyz')],
                x_unit='d',
            )
        )  # fmt: skip
        keys = list(good[0])
        sensors = [
            k.removeprefix('residual_rms_deg_') for k in keys if k.startswith('residual_rms_deg_')
        ]
        if sensors:
            plots.append(
                line_plot(
                    'residual RMS per sensor', 'deg', days,
                    [(s, col(f'residual_rms_deg_{s}'), COLOURS[i % len(COLOURS)]) for i, s in enumerate(sensors)],
                    x_unit='d',
                )
            )  # fmt: skip
        refs = [k.removeprefix('error_rms_deg_') for k in keys if k.startswith('error_rms_deg_')]
        for i, ref in enumerate(refs):
            plots.append(
                line_plot(
                    f'attitude error RMS against {ref}', 'deg', days,
                    [(ref, col(f'error_rms_deg_{ref}'), COLOURS[i % len(COLOURS)])], x_unit='d',
                )
            )  # fmt: skip
        plots.append(
            line_plot(
                'events per pass', 'count', days,
                [(s, col(f'events_{s}'), c) for s, c in (('warning', '#e69f00'), ('alarm', '#c00000'))],
                x_unit='d',
            )
        )  # fmt: skip
    table = ''.join(
        f'<tr><td class="l">{html.escape(r["pass"])}</td><td class="l">{_utc(r["start_ns"])}</td><td class="l">{r["status"]}</td>'
        + ''.join(f'<td>{1e6 * r[f"bias_final_{a}_rad_s"]:.2f}</td>' for a in 'xyz')
        + f'<td>{r["events"]}</td></tr>'
        for r in good
    )
    failures = ''.join(
        f'<li><b>{html.escape(r["pass"])}</b>: {html.escape(r["error"])}</li>' for r in failed
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>marmotte trend: {html.escape(catalog.name)}</title>
<style>{CSS}</style></head><body>
<h1>Trend over {len(good)} passes ({html.escape(str(catalog))})</h1>
<p>Against the start of each pass, in days from the first. Drag across a plot to zoom; double-click to reset.</p>
{''.join(plots)}
<h2>Passes</h2><table><tr><th class="l">pass</th><th class="l">start</th><th class="l">status</th><th>bias x µrad/s</th><th>bias y</th><th>bias z</th><th>events</th></tr>{table}</table>
<h2>Failed</h2><ul>{failures or '<li>none</li>'}</ul>
<script>{ZOOM_JS}</script>
</body></html>
"""


def write_trend(catalog: Path, out: Path | None = None) -> Path:
    """Write the trend page (``CATALOG/trend.html`` by default) atomically."""
    out = out or catalog / 'trend.html'
    with atomic_output(out, 'w') as handle:
        handle.write(trend_html(catalog))
    return out


__all__ = ['trend_html', 'write_trend']
