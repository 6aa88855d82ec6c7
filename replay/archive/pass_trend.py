"""``marmotte trend``: quantities across the passes of a catalog, as one self-contained page.

From ``passes.parquet`` (``replay.archive.pass_archive``): the gyro bias at the end of each pass,
each sensor's residual RMS, the attitude error against each comparison, and the event
counts, against the passes' start (UTC). Passes that failed are listed with
their error. Plotly figures as in the replay's report (linked in time), no network.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from ingest.atomic import atomic_output
from replay.outputs.linked_plots import LINKED_PLOTS_JS, plotly_js
from replay.outputs.pass_figures import (
    COLOURS,
    SEVERITY_COLOURS,
    figure_of,
    figures_json,
    scatter_trace,
    series_layout,
)
from replay.outputs.report_page import CSS
from sensors.timescales import utc_text


def _trend_figures(good: list[dict[str, Any]]) -> list[Any]:
    """Bias, residual RMS, error RMS and event counts against each pass's start (UTC)."""
    x = [r['start_ns'] * 1e-6 for r in good]

    def col(name: str, scale: float = 1.0) -> list[float | None]:
        return [None if r.get(name) is None else scale * r[name] for r in good]

    def fig(fid: str, title: str, y_title: str, series: list[tuple[str, list, str]]) -> Any:
        traces = [
            scatter_trace(x=x, y=y, name=n, mode='lines+markers', line={'color': c})
            for n, y, c in series
        ]
        layout = series_layout(fid, title, y_title)
        layout['xaxis']['title'] = {'text': 'pass start (UTC)'}
        return figure_of(traces, layout)

    keys = list(good[0])
    sensors = [
        k.removeprefix('residual_rms_deg_') for k in keys if k.startswith('residual_rms_deg_')
    ]
    refs = [k.removeprefix('error_rms_deg_') for k in keys if k.startswith('error_rms_deg_')]
    figs = [
        fig(
            'bias', 'gyro bias at the end of each pass (smoothed)', 'bias (µrad/s)',
            [(f'{a} axis', col(f'bias_final_{a}_rad_s', 1e6), COLOURS[i]) for i, a in enumerate('xyz')],
        )
    ]  # fmt: skip
    if sensors:
        figs.append(
            fig(
                'residuals', 'residual RMS per sensor', 'RMS (deg)',
                [(s, col(f'residual_rms_deg_{s}'), COLOURS[i % len(COLOURS)]) for i, s in enumerate(sensors)],
            )
        )  # fmt: skip
    figs += [
        fig(f'error-{ref}', f'attitude error RMS against {ref}', 'RMS (deg)',
            [(ref, col(f'error_rms_deg_{ref}'), COLOURS[i % len(COLOURS)])])
        for i, ref in enumerate(refs)
    ]  # fmt: skip
    figs.append(
        fig(
            'events', 'events per pass', 'events (count)',
            [(s, col(f'events_{s}'), SEVERITY_COLOURS[s]) for s in ('warning', 'alarm')],
        )
    )  # fmt: skip
    return figs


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
    figures = _trend_figures(good) if good else []
    table = ''.join(
        f'<tr><td class="l">{html.escape(r["pass"])}</td><td class="l">{utc_text(r["start_ns"])}</td><td class="l">{r["status"]}</td>'
        + ''.join(f'<td>{1e6 * r[f"bias_final_{a}_rad_s"]:.2f}</td>' for a in 'xyz')
        + f'<td>{r["events"]}</td></tr>'
        for r in good
    )
    failures = ''.join(
        f'<li><b>{html.escape(r["pass"])}</b>: {html.escape(r["error"])}</li>' for r in failed
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>marmotte trend: {html.escape(catalog.name)}</title>
<link rel="icon" href="data:,"><style>{CSS}</style>
<script>{plotly_js()}</script><script>{LINKED_PLOTS_JS}</script></head><body>
<h1>Trend over {len(good)} passes ({html.escape(str(catalog))})</h1>
<p>Against the start of each pass (UTC). Drag across a plot to zoom (every plot follows);
double-click to reset.</p>
<div id="plots"></div>
<script type="application/json" id="figures">{figures_json(figures)}</script>
<h2>Passes</h2><table><tr><th class="l">pass</th><th class="l">start</th><th class="l">status</th><th>bias x µrad/s</th><th>bias y</th><th>bias z</th><th>events</th></tr>{table}</table>
<h2>Failed</h2><ul>{failures or '<li>none</li>'}</ul>
<script>MarmottePlots.draw(document.getElementById('plots'),
  JSON.parse(document.getElementById('figures').textContent))
  .then(() => {{ document.body.dataset.ready = '1'; }});</script>
</body></html>
"""


def write_trend(catalog: Path, out: Path | None = None) -> Path:
    """Write the trend page (``CATALOG/trend.html`` by default) atomically."""
    out = out or catalog / 'trend.html'
    with atomic_output(out, 'w') as handle:
        handle.write(trend_html(catalog))
    return out


__all__ = ['trend_html', 'write_trend']
