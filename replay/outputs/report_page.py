"""``report.html``: one self-contained page an engineer reads after a pass.

The verdict first (``replay.outputs.pass_verdict``), then the data lost while reading, the
events (a click on one moves every plot to it), expected outages, the attitude error against
each comparison, the plan, how attitude streams were read, sensor misalignment, per-sensor
acceptance, and the plots (``replay.outputs.pass_figures``), drawn by plotly.js inlined from
the installed ``plotly`` package: the page opens offline and fetches nothing.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import numpy as np

from ingest.atomic import atomic_output
from replay.analysis.replay_types import ReplayResult
from replay.outputs.linked_plots import LINKED_PLOTS_JS, plotly_js
from replay.outputs.pass_figures import figures_json, pass_figures
from replay.outputs.pass_verdict import verdict
from sensors.timescales import utc_text

CSS = """body{font-family:system-ui,sans-serif;margin:1.5em auto;padding:0 1.5em;color:#222;
max-width:1600px}h1{font-size:1.4em}h2{font-size:1.1em;margin-top:1.6em}
table{border-collapse:collapse;font-size:.9em;max-width:100%}
td,th{border:1px solid #ccc;padding:2px 8px;text-align:right;overflow-wrap:anywhere}
th{background:#f3f3f3}td.l,th.l{text-align:left}.plot{width:100%;margin:6px 0}
tr.event{cursor:pointer}tr.event:hover{background:#eef}
.sev-alarm{color:#b00;font-weight:600}.sev-warning{color:#a60}.sev-info{color:#555}
.sev-ok{color:#176f2c}ul.verdict{font-size:1.05em;line-height:1.5}"""

#: A click on an event shows it with this margin either side (or a tenth of its span), s.
EVENT_MARGIN_S = 60.0

# plotly.js comes after the text: the verdict and the tables paint before the plots are drawn
_PAGE_JS = """
performance.mark('marmotte-plots-start');
const figures = JSON.parse(document.getElementById('figures').textContent);
MarmottePlots.draw(document.getElementById('plots'), figures).then(() => {
  performance.mark('marmotte-plots-drawn');
  document.body.dataset.ready = '1';
});
for (const row of document.querySelectorAll('tr.event')) {
  row.addEventListener('click', ev => {
    ev.preventDefault();
    MarmottePlots.showRange(+row.dataset.from, +row.dataset.to);
    document.getElementById('plots').scrollIntoView();
  });
}
document.getElementById('whole').addEventListener('click', ev => { ev.preventDefault(); MarmottePlots.reset(); });
"""


def _fmt(x: float | None, spec: str) -> str:
    return '' if x is None else format(x, spec)


def _pct(x: float | None) -> str:
    return '' if x is None else f'{100 * x:.2f} %'


def _events_table(doc: dict[str, Any], t0_ns: int) -> str:
    """The events, each row a link that moves every plot to it."""
    rows = []
    for e in doc['events']:
        s, d = (e['start_ns'] - t0_ns) * 1e-9, (e['end_ns'] - e['start_ns']) * 1e-9
        margin = max(EVENT_MARGIN_S, 0.1 * d) * 1e3
        rows.append(
            f'<tr class="event" data-from="{e["start_ns"] * 1e-6 - margin:.1f}" '
            f'data-to="{e["end_ns"] * 1e-6 + margin:.1f}"><td class="l">{utc_text(e["start_ns"], 1)}</td>'
            f'<td>{s:.1f}</td><td>{d:.1f}</td><td class="l sev-{e["severity"]}">{e["severity"]}</td>'
            f'<td class="l">{html.escape(e["kind"])}</td><td class="l">{html.escape(", ".join(e["channels"]))}</td>'
            f'<td class="l">{html.escape(e["message"])}</td></tr>'
        )  # fmt: skip
    if not rows:
        return "<p>No event above the mission's thresholds.</p>"
    return (
        '<p>Click an event to show it on every plot (<a href="#" id="whole">whole pass</a>).</p>'
        '<table><tr><th class="l">start (UTC)</th><th>from start s</th><th>lasts s</th>'
        '<th class="l">severity</th><th class="l">kind</th><th class="l">channels</th>'
        '<th class="l">what</th></tr>' + ''.join(rows) + '</table>'
    )


def _comparison_table(doc: dict[str, Any]) -> str:
    # the smoother's 3σ judges the smoother against the truth only: another estimate's error
    # (prediction, onboard) is judged against the pointing requirement instead (the verdict)
    rows = ''.join(
        f'<tr><td class="l">{html.escape(k)}</td><td>{_fmt(c["angle_deg"]["rms"], ".4f")}</td>'
        f'<td>{_fmt(c["angle_deg"]["max"], ".4f")}</td>'
        + (
            f'<td>{_pct(c["inside_3sigma"])}</td><td>{_pct(c["inside_3sigma_axes"])}</td><td>{_fmt(c["mean_nees"], ".2f")}</td></tr>'
            if k == 'truth'
            else '<td colspan="3" class="l">judged against the pointing requirement: see the verdict</td></tr>'
        )
        for k, c in doc['comparisons'].items()
    )  # fmt: skip
    return (
        '<h2>Attitude error</h2><table><tr><th class="l">against</th><th>RMS deg</th>'
        '<th>max deg</th><th>inside 3σ ellipsoid</th><th>inside 3σ every axis</th>'
        f'<th>mean NEES</th></tr>{rows}</table><p>Against the truth a consistent smoother has '
        '99.73 % of epochs inside its 3σ ellipsoid, 99.19 % inside ±3σ on every axis at once, '
        'and a mean NEES of 3.</p>'
    )


def _sensor_table(doc: dict[str, Any]) -> str:
    rows = ''.join(
        f'<tr><td class="l">{html.escape(n)}</td><td class="l">{html.escape(str(s["topic"]))}</td>'
        f'<td>{s["count"]}</td><td>{s["rate_hz"]:.2f}</td><td>{s.get("accepted", "")}</td>'
        f'<td>{s.get("rejected_gate", "")}</td><td>{_fmt(s.get("residual_rms_deg"), ".4f")}</td></tr>'
        for n, s in doc['sensors'].items()
    )  # fmt: skip
    return (
        '<h2>Sensors</h2><table><tr><th class="l">stream</th><th class="l">topic</th>'
        '<th>count</th><th>Hz</th><th>accepted</th><th>gated</th><th>residual RMS deg</th>'
        f'</tr>{rows}</table>'
    )


def _readings_section(doc: dict[str, Any]) -> str:
    """How attitude streams were read (conventions, mountings) and sensor misalignments."""
    readings = ''.join(
        f'<li>{html.escape(k)}: {html.escape(c["direction"])}, scalar {html.escape(c["scalar"])} '
        f'({html.escape(c["source"])}): {html.escape(c["detection"]["reason"])}</li>'
        for k, c in doc.get('conventions', {}).items()
    )
    readings += ''.join(
        f'<li>{html.escape(k)}: in frame {html.escape(m["frame"])}, turned into '
        f'{html.escape(m["body_frame"])} with its /tf_static mounting</li>'
        for k, m in doc.get('mountings', {}).items()
    )
    out = f'<h2>Attitude streams read as</h2><ul>{readings}</ul>' if readings else ''
    mis = ''.join(
        f'<tr><td class="l">{html.escape(k)}</td><td>{m["angle_deg"]:.3f}</td><td>'
        + ', '.join(
            f'{x:+.3f} ± {sg:.3f}' for x, sg in zip(m['rotvec_deg'], m['sigma_deg'], strict=True)
        )
        + f'</td><td>{m["readings"]}</td><td>{"yes" if m["applied"] else "no"}</td></tr>'
        for k, m in doc.get('misalignments', {}).items()
    )
    if mis:
        out += (
            '<h2>Sensor misalignment against the body</h2><table><tr><th class="l">sensor</th>'
            '<th>angle deg</th><th>rotation vector x, y, z deg (1σ)</th><th>readings</th>'
            f'<th>taken out</th></tr>{mis}</table>'
        )
    return out


def _timeline_table(doc: dict[str, Any]) -> str:
    """Per leg and slew of an attitude timeline: planned start, errors, settling, delay."""
    legs = doc.get('timeline') or []
    rows = ''.join(
        f'<tr><td class="l">{html.escape(g["name"])}</td><td class="l">{g["kind"]}</td>'
        f'<td class="l">{utc_text(g["start_ns"], 1)}</td><td>{g["epochs"]}</td>'
        f'<td>{_fmt(g["rms_deg"], ".4f")}</td><td>{_fmt(g["max_deg"], ".4f")}</td>'
        f'<td>{_fmt(g.get("settling_s"), ".1f")}</td><td>{_fmt(g.get("delay_s"), "+.2f")}</td></tr>'
        for g in legs
    )  # fmt: skip
    if not rows:
        return ''
    return (
        '<h2>Attitude timeline, leg by leg</h2><table><tr><th class="l">leg</th><th class="l">kind</th>'
        '<th class="l">planned start (UTC)</th><th>epochs</th><th>RMS deg</th><th>max deg</th>'
        f'<th>settling s</th><th>start delay s</th></tr>{rows}</table>'
    )


def _modes_table(doc: dict[str, Any]) -> str:
    """The onboard mode's planned changes as flown, and the modes flown unplanned."""
    modes = doc.get('modes')
    if not modes:
        return ''
    rows = ''.join(
        f'<tr><td class="l">{html.escape(r["mode"])}</td><td class="l">{utc_text(r["planned_ns"], 1)}</td>'
        f'<td class="l">{utc_text(r["flown_ns"], 1) if r["flown_ns"] is not None else ""}</td>'
        f'<td>{_fmt(r["delay_s"], "+.1f")}</td><td>{_fmt(r["resolution_s"], ".1f")}</td>'
        f'<td class="l">{r["status"]}</td></tr>'
        for r in modes['transitions']
    ) + ''.join(
        f'<tr><td class="l">{html.escape(str(r["mode"]))}</td><td class="l">not planned</td>'
        f'<td class="l">{utc_text(r["start_ns"], 1)}</td><td></td><td></td>'
        f'<td class="l">unplanned, {(r["end_ns"] - r["start_ns"]) * 1e-9:.1f} s</td></tr>'
        for r in modes['unplanned']
    )  # fmt: skip
    return (
        f'<h2>Onboard mode ({html.escape(modes["stream"])}) against the timeline</h2><table><tr>'
        '<th class="l">mode</th><th class="l">planned (UTC)</th><th class="l">flown (UTC)</th>'
        f'<th>delay s</th><th>sampling s</th><th class="l">status</th></tr>{rows}</table>'
    )


def _plan_table(plan: dict[str, Any], t0_ns: int) -> str:
    """The impulses planned and executed, and the predicted miss."""
    rows = []
    for imp in plan['impulses']:
        planned = np.linalg.norm(imp['planned_dv_lvlh_m_s'])
        if imp['observed']:
            flown = (
                f'<td>{(imp["executed_t_ns"] - t0_ns) * 1e-9:.1f}</td><td>{np.linalg.norm(imp["executed_dv_lvlh_m_s"]):.4f}</td>'
                f'<td>{100 * imp["magnitude_ratio"]:.1f} %</td><td>{imp["direction_error_deg"]:.2f}</td>'
            )
        else:
            flown = '<td colspan="4" class="l">not observable (no data after it)</td>'
        rows.append(
            f'<tr><td>{imp["index"]}</td><td>{(imp["planned_t_ns"] - t0_ns) * 1e-9:.1f}</td><td>{planned:.4f}</td>{flown}</tr>'
        )
    miss = plan['predicted_miss_lvlh']
    return (
        '<h2>Plan</h2><table><tr><th>impulse</th><th>planned s</th><th>planned m/s</th>'
        '<th>executed s</th><th>executed m/s</th><th>ratio</th><th>direction error deg</th></tr>'
        + ''.join(rows)
        + '</table>'
        + f"<p>Predicted miss at the plan's end (LVLH): position [{miss[0]:.1f}, {miss[1]:.1f}, {miss[2]:.1f}] m, "
        f'velocity [{miss[3]:.4f}, {miss[4]:.4f}, {miss[5]:.4f}] m/s; {100 * plan["outside_box_fraction"]:.1f} % '
        'of the navigation outside the terminal box.</p>'
    )


def _head_section(res: ReplayResult, doc: dict[str, Any]) -> str:
    """Title, span in UTC, verdict and the data lost while reading."""
    p = doc['pass']
    found = ''.join(
        f'<li class="sev-{level}">{html.escape(text)}</li>'
        for level, text in verdict(doc, float(res.inputs.events['pointing_error_deg']))
    )
    damage = ''.join(f'<li>{html.escape(w)}</li>' for w in p['warnings'])
    end_ns = p['start_ns'] + round(p['duration_s'] * 1e9)
    return (
        f'<h1>Replay of {html.escape(Path(p["file"]).name)} ({html.escape(p["mission"])})</h1>'
        f'<p>{utc_text(p["start_ns"])} to {utc_text(end_ns)} ({p["duration_s"]:.1f} s), '
        f'{p["filter_steps"]} filter steps, format {html.escape(p["format"])}. Plots: drag to '
        'zoom (every plot follows), double-click for the whole pass.</p>'
        f'<h2>Verdict</h2><ul class="verdict">{found}</ul>'
        + (
            f'<h2 class="sev-warning">Data lost or doubtful while reading the pass</h2><ul>{damage}</ul>'
            if damage
            else ''
        )
    )


def report_html(res: ReplayResult, doc: dict[str, Any], figures: str | None = None) -> str:
    """The self-contained report page.

    Args:
        res: The replay.
        doc: Its summary.
        figures: Its figures as ``figures_json`` gives them (made here when not given).
    """
    t0 = int(res.fi.t_ns[0])
    outages = ''.join(
        f'<li>{html.escape(o["channel"])}: {html.escape(o["reason"])}, from '
        f'{utc_text(o["start_ns"], 1)} ({(o["start_ns"] - t0) * 1e-9:.1f} s) for {o["duration_s"]:.1f} s</li>'
        for o in doc['expected_outages']
    )  # fmt: skip
    body = (
        _head_section(res, doc)
        + f'<h2>Events</h2>{_events_table(doc, t0)}'
        + f'<h2>Expected outages</h2><ul>{outages or "<li>none</li>"}</ul>'
        + _comparison_table(doc)
        + _timeline_table(doc)
        + _modes_table(doc)
        + (_plan_table(doc['plan'], t0) if 'plan' in doc else '')
        + _readings_section(doc)
        + _sensor_table(doc)
    )
    if figures is None:
        figures = figures_json(pass_figures(res, doc))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>marmotte replay: {html.escape(doc['pass']['mission'])}</title>
<link rel="icon" href="data:,"><style>{CSS}</style></head><body>
{body}
<h2>Plots</h2><div id="plots"></div>
<script type="application/json" id="figures">{figures}</script>
<script>{plotly_js()}</script><script>{LINKED_PLOTS_JS}</script>
<script>{_PAGE_JS}</script>
</body></html>
"""


def write_report(
    res: ReplayResult, doc: dict[str, Any], path: Path, figures: str | None = None
) -> Path:
    """``report.html``, atomically (``figures``: as :func:`report_html` takes them)."""
    with atomic_output(path, 'w') as handle:
        handle.write(report_html(res, doc, figures))
    return path


__all__ = ['report_html', 'write_report']
