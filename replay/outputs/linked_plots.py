"""Plotly in the report and the console: the library's own script, and plots that move together.

``plotly_js()`` is plotly.js as the installed ``plotly`` package ships it (the report inlines
it, ``marmotte serve`` serves it): no CDN, nothing fetched off the machine. ``LINKED_PLOTS_JS``
draws a list of figures (``replay.outputs.pass_figures``) and links their time axes: zoom or
pan one and every other follows; ``MarmottePlots.showRange(a_ms, b_ms)`` moves them all (an
event's link), ``MarmottePlots.reset()`` shows the whole pass again, and
``MarmottePlots.marker(name, t_ms, colour)`` places a vertical line at one time on every plot
(the console's cursor and playback time).
"""

from __future__ import annotations

from functools import cache


@cache
def plotly_js() -> str:
    """plotly.js (minified) from the installed ``plotly`` package."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


LINKED_PLOTS_JS = r"""
const MarmottePlots = (() => {
  'use strict';
  const plots = [];
  let syncing = 0;
  const config = {responsive: true, displaylogo: false, modeBarButtonsToRemove: ['select2d', 'lasso2d']};
  function follow(src, ev) {
    if (syncing) return;
    let upd = null;
    if ('xaxis.range[0]' in ev) upd = {'xaxis.range': [ev['xaxis.range[0]'], ev['xaxis.range[1]']]};
    else if (ev['xaxis.range']) upd = {'xaxis.range': ev['xaxis.range'].slice()};
    else if (ev['xaxis.autorange']) upd = {'xaxis.autorange': true};
    if (upd) apply(upd, src);
  }
  function apply(upd, src) {
    syncing++;
    return Promise.all(plots.filter(p => p !== src).map(p => Plotly.relayout(p, upd)))
      .finally(() => { syncing--; });
  }
  // One plot per task: the page stays responsive (scrolling, a click) while they are drawn.
  const nextTask = () => new Promise(resolve => setTimeout(resolve, 0));
  async function draw(container, figures) {
    const divs = figures.map(f => {
      const div = document.createElement('div');
      div.className = 'plot';
      div.dataset.id = f.layout.meta.id;
      div.dataset.kind = f.layout.meta.kind;
      div.style.minHeight = f.layout.height + 'px';  // the page does not jump as plots arrive
      container.appendChild(div);
      return div;
    });
    for (let k = 0; k < figures.length; k++) {
      const div = divs[k], f = figures[k];
      await Plotly.newPlot(div, f.data, f.layout, config);
      div.on('plotly_relayout', ev => follow(div, ev));
      if (plots.length) {  // a range chosen while it was waiting applies to it too
        const r = plots[0].layout.xaxis;
        if (r && r.autorange === false) await Plotly.relayout(div, {'xaxis.range': r.range.slice()});
      }
      plots.push(div);
      await nextTask();
    }
  }
  function showRange(a, b) { return apply({'xaxis.range': [a, b]}, null); }
  function reset() { return apply({'xaxis.autorange': true}, null); }
  function marker(name, t, colour) {
    return Promise.all(plots.map(p => {
      const shapes = (p.layout.shapes || []).filter(s => s.name !== name);
      shapes.push({type: 'line', name: name, xref: 'x', yref: 'paper', x0: t, x1: t, y0: 0, y1: 1,
                   line: {color: colour, width: 2}});
      syncing++;
      return Plotly.relayout(p, {shapes: shapes}).finally(() => { syncing--; });
    }));
  }
  function shown(p) {
    const r = p._fullLayout.xaxis.range;
    return r.map(v => typeof v === 'number' ? v : Date.parse(v.replace(' ', 'T') + 'Z'));
  }
  return {draw, showRange, reset, marker, shown, plots};
})();
"""


__all__ = ['LINKED_PLOTS_JS', 'plotly_js']
