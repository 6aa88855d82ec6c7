"""Inline SVG line plots for self-contained HTML pages (the replay report, the trend page).

No script library and no network: each plot is an ``<svg class="plot">`` whose ``data-t0``,
``data-t1`` and ``data-pad`` let ``ZOOM_JS`` narrow every plot of a page to a dragged
interval (one viewBox change per plot) and reset it on double-click.
"""

from __future__ import annotations

import html

import numpy as np
from numpy.typing import NDArray

WIDTH, HEIGHT, PAD = 900, 220, 48


def decimate(x: NDArray, *ys: NDArray, keep: int = 1500):
    """At most ~2·keep points: the min and the max of the first series per bucket, so spikes survive."""
    n = x.size
    if n <= 2 * keep:
        return (x, *ys)
    ref = np.where(np.isfinite(ys[0] if ys else x), ys[0] if ys else x, np.nan)
    starts = np.linspace(0, n, keep, endpoint=False).astype(int)
    bucket = np.repeat(np.arange(keep), np.diff(np.r_[starts, n]))
    # index of each bucket's min and max by sorting on (bucket, value); NaN sorts last
    order = np.lexsort((ref, bucket))
    first = np.r_[0, np.flatnonzero(np.diff(bucket[order])) + 1]
    finite_count = np.add.reduceat(np.isfinite(ref[order]).astype(int), first)
    last = first + np.maximum(finite_count, 1) - 1
    picks = np.unique(np.r_[order[first], order[last]])
    return (x[picks], *(y[picks] for y in ys))


def line_plot(
    title: str, unit: str, t_s: NDArray, series: list[tuple], band=None, *, x_unit: str = 's'
) -> str:
    """An SVG line plot over ``t_s``; ``band`` = (t, upper) draws a ±envelope.

    Each series is ``(name, values, colour)`` or ``(name, values, colour, dasharray)``; the
    x ticks are labelled in ``x_unit``.
    """
    finite = [y[np.isfinite(y)] for _, y, *_ in series]
    vals = np.concatenate(
        [*finite, band[1][np.isfinite(band[1])], -band[1][np.isfinite(band[1])]] if band else finite
    )
    lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
    if hi - lo < 1e-12:
        lo, hi = lo - 1, hi + 1
    t0, t1 = float(t_s[0]), float(t_s[-1]) if t_s[-1] > t_s[0] else float(t_s[0]) + 1

    def px(t):
        return PAD + (np.asarray(t) - t0) / (t1 - t0) * (WIDTH - 2 * PAD)

    def py(y):
        return HEIGHT - 24 - (np.asarray(y) - lo) / (hi - lo) * (HEIGHT - 48)

    parts = [
        f'<svg class="plot" viewBox="0 0 {WIDTH} {HEIGHT}" data-t0="{t0}" data-t1="{t1}" data-pad="{PAD}">'
    ]
    parts.append(
        f'<text x="{PAD}" y="14" class="title">{html.escape(title)} [{html.escape(unit)}]</text>'
    )
    if band is not None:
        bt, bu = decimate(band[0], band[1])
        up = ' '.join(f'{a:.1f},{b:.1f}' for a, b in zip(px(bt), py(bu), strict=True))
        dn = ' '.join(f'{a:.1f},{b:.1f}' for a, b in zip(px(bt[::-1]), py(-bu[::-1]), strict=True))
        parts.append(f'<polygon class="band" points="{up} {dn}"><title>±3σ</title></polygon>')
    for name, y, colour, *dash in series:
        xs, ys = decimate(t_s, y)
        ok = np.isfinite(ys)
        pts = ' '.join(f'{a:.1f},{b:.1f}' for a, b in zip(px(xs[ok]), py(ys[ok]), strict=True))
        style = f' stroke-dasharray="{dash[0]}"' if dash else ''
        parts.append(
            f'<polyline fill="none" stroke="{colour}" stroke-width="1"{style} points="{pts}"><title>{html.escape(name)}</title></polyline>'
        )
    for v in (lo, 0.0, hi) if lo < 0 < hi else (lo, hi):
        parts.append(f'<text x="2" y="{py(v):.1f}" class="tick">{v:.3g}</text>')
        parts.append(
            f'<line x1="{PAD}" x2="{WIDTH - PAD}" y1="{py(v):.1f}" y2="{py(v):.1f}" class="grid"/>'
        )
    for k in range(6):
        tv = t0 + k * (t1 - t0) / 5
        parts.append(
            f'<text x="{px(tv):.1f}" y="{HEIGHT - 6}" class="tick" text-anchor="middle">{tv:.0f} {x_unit}</text>'
        )
    # dashed series share their solid twin's colour: the title says what dashes mean
    legend = ' '.join(
        f'<tspan fill="{c}">■ {html.escape(n)}</tspan>' for n, _, c, *dash in series if not dash
    )
    parts.append(f'<text x="{WIDTH - PAD}" y="14" text-anchor="end" class="legend">{legend}</text>')
    parts.append('</svg>')
    return '\n'.join(parts)


COLOURS = ('#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b')
CSS = """body{font-family:system-ui,sans-serif;margin:1.5em;color:#222}h1{font-size:1.4em}
h2{font-size:1.1em;margin-top:1.6em}table{border-collapse:collapse;font-size:.9em}
td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}th{background:#f3f3f3}
td.l,th.l{text-align:left}.plot{width:100%;max-width:1000px;display:block;border:1px solid #eee;
margin:4px 0;cursor:crosshair}.title{font-size:12px;font-weight:600}.tick{font-size:10px;fill:#555}
.legend{font-size:11px}.grid{stroke:#ddd;stroke-width:.5}.band{fill:#1f77b4;opacity:.15}
.sev-alarm{color:#b00;font-weight:600}.sev-warning{color:#a60}.sev-info{color:#555}
.sev-ok{color:#176f2c}ul.verdict{font-size:1.05em;line-height:1.5}"""
# Zoom: drag across a plot to narrow every plot's time axis to that interval (one viewBox
# change per plot, so it stays smooth with thousands of points); double-click resets.
ZOOM_JS = """(function(){const plots=[...document.querySelectorAll('svg.plot')];
function setRange(a,b){plots.forEach(p=>{const t0=+p.dataset.t0,t1=+p.dataset.t1,pad=+p.dataset.pad,
w=900-2*pad;const x0=pad+(a-t0)/(t1-t0)*w,x1=pad+(b-t0)/(t1-t0)*w;
p.setAttribute('viewBox',`${x0} 0 ${Math.max(x1-x0,1)} ${+(p.dataset.h||220)}`);p.setAttribute('preserveAspectRatio','none');});}
plots.forEach(p=>{let start=null;const tAt=e=>{const r=p.getBoundingClientRect(),vb=p.viewBox.baseVal;
const x=vb.x+(e.clientX-r.left)/r.width*vb.width,t0=+p.dataset.t0,t1=+p.dataset.t1,pad=+p.dataset.pad;
return t0+(x-pad)/(900-2*pad)*(t1-t0);};
p.addEventListener('mousedown',e=>{start=tAt(e);});
p.addEventListener('mouseup',e=>{if(start===null)return;const end=tAt(e);if(Math.abs(end-start)>1e-3)
setRange(Math.min(start,end),Math.max(start,end));start=null;});
p.addEventListener('dblclick',()=>{plots.forEach(q=>{q.setAttribute('viewBox',`0 0 900 ${+(q.dataset.h||220)}`);
q.removeAttribute('preserveAspectRatio');});});});
document.querySelectorAll('[data-jump]').forEach(a=>a.addEventListener('click',e=>{e.preventDefault();
const t=+a.dataset.jump;setRange(t-60,t+60);plots[0].scrollIntoView();}));})();"""


__all__ = ['COLOURS', 'CSS', 'HEIGHT', 'PAD', 'WIDTH', 'ZOOM_JS', 'decimate', 'line_plot']
