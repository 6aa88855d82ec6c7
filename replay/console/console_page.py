"""The operator console ``marmotte serve`` gives at ``/``: one offline page over the replay.

Plain HTML and JavaScript, nothing fetched but from the server itself: the pass summary,
a timeline to scrub (a cursor across every plot, with the values under it), the attitude in
LVLH against the prediction, the errors against each comparison with the smoother's 3σ,
each sensor's innovation, the gyro bias, and the events list, where a click moves the
timeline to the event and narrows the plots around it. When the WebSocket player runs, the
page follows its playback time (the protocol's time messages) with a second marker.

The HTTP server answers ``/`` (the page), ``/summary.json`` and ``/console.json`` (the
replay's outputs) and ``/player.json`` (the WebSocket port), and nothing else.
"""

from __future__ import annotations

import json
import threading
from functools import partial
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

CONSOLE_HTML = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>marmotte console</title><link rel="icon" href="data:,">
<style>
body{font-family:system-ui,sans-serif;margin:1em 1.5em;color:#222}
h1{font-size:1.3em;margin:.2em 0}h2{font-size:1em;margin:1em 0 .3em}
#timeline{display:flex;gap:1em;align-items:center;position:sticky;top:0;background:#fff;padding:.4em 0;z-index:1}
#cursor{flex:1}#readout{font-family:monospace;font-size:.85em;white-space:pre}
.plot{width:100%;max-width:1100px;height:170px;display:block;border:1px solid #eee;margin:4px 0}
.title{font-size:11px;font-weight:600}.tick{font-size:9px;fill:#555}
table{border-collapse:collapse;font-size:.85em}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}
tr.event{cursor:pointer}tr.event:hover{background:#eef}
.alarm{color:#b00;font-weight:600}.warning{color:#a60}
#layout{display:grid;grid-template-columns:minmax(0,3fr) minmax(260px,1fr);gap:1em}
</style></head><body>
<h1 id="title">marmotte console</h1><div id="summary"></div>
<div id="timeline"><span>t = <b id="now">0.0</b> s</span><input id="cursor" type="range" min="0" max="1" step="0.1" value="0">
<span>playback <b id="playback">–</b></span><button id="reset">whole pass</button></div>
<div id="layout"><div id="plots"></div><div><h2>Events</h2><table id="events"><tr><th>t s</th><th>kind</th><th>what</th></tr></table>
<h2>At the cursor</h2><div id="readout"></div></div></div>
<script>
"use strict";
const W = 1100, H = 170, PAD = 40, COLOURS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b'];
let view = [0, 1], plots = [], cursorT = 0;
const svgNS = 'http://www.w3.org/2000/svg';
function el(tag, attrs, parent) { const e = document.createElementNS(svgNS, tag); for (const k in attrs) e.setAttribute(k, attrs[k]); if (parent) parent.appendChild(e); return e; }
function plot(title, unit, series) {
  const svg = el('svg', {class: 'plot', viewBox: `0 0 ${W} ${H}`, preserveAspectRatio: 'none'});
  document.getElementById('plots').appendChild(svg);
  const p = {svg, series, title, unit};
  plots.push(p); return p;
}
function draw(p) {
  const svg = p.svg; while (svg.firstChild) svg.removeChild(svg.firstChild);
  let lo = Infinity, hi = -Infinity;
  for (const s of p.series) s.t.forEach((t, i) => { const v = s.v[i]; if (t >= view[0] && t <= view[1] && v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
  if (!isFinite(lo)) { lo = 0; hi = 1; } if (hi - lo < 1e-12) { lo -= 1; hi += 1; }
  p.lo = lo; p.hi = hi;
  const px = t => PAD + (t - view[0]) / (view[1] - view[0]) * (W - 2 * PAD), py = v => H - 18 - (v - lo) / (hi - lo) * (H - 36);
  el('text', {x: PAD, y: 12, class: 'title'}, svg).textContent = `${p.title} [${p.unit}]`;
  [lo, hi].forEach(v => { el('text', {x: 2, y: py(v), class: 'tick'}, svg).textContent = v.toPrecision(3); });
  p.series.forEach((s, k) => {
    const pts = [];
    s.t.forEach((t, i) => { if (t >= view[0] && t <= view[1] && s.v[i] !== null) pts.push(`${px(t).toFixed(1)},${py(s.v[i]).toFixed(1)}`); });
    el('polyline', {points: pts.join(' '), fill: 'none', stroke: s.colour || COLOURS[k % 6], 'stroke-width': 1, 'stroke-dasharray': s.dash || ''}, svg);
  });
  p.cursor = el('line', {y1: 14, y2: H - 14, stroke: '#000', 'stroke-width': 1, class: 'cursor'}, svg);
  p.playback = el('line', {y1: 14, y2: H - 14, stroke: '#e69f00', 'stroke-width': 2, visibility: 'hidden'}, svg);
  p.px = px; placeCursor();
}
function placeCursor() {
  for (const p of plots) if (p.cursor) { const x = p.px(cursorT); p.cursor.setAttribute('x1', x); p.cursor.setAttribute('x2', x); }
  document.getElementById('now').textContent = cursorT.toFixed(1);
  const lines = [];
  for (const p of plots) for (const s of p.series) {
    let i = 0; while (i < s.t.length - 1 && s.t[i + 1] <= cursorT) i++;
    if (s.t.length) lines.push(`${(p.title + ' ' + s.name).padEnd(44).slice(0, 44)} ${s.v[i] === null ? '–' : s.v[i].toPrecision(5)}`);
  }
  document.getElementById('readout').textContent = lines.join('\n');
}
function setView(a, b) { view = [Math.max(0, a), Math.min(duration, b)]; plots.forEach(draw); }
let duration = 1;
function series(block, names, dash) { return block.names.map((n, k) => ({name: n, t: block.t, v: block.values[k], dash: dash && dash(n)})); }
async function main() {
  const [summary, data] = await Promise.all([fetch('summary.json').then(r => r.json()), fetch('console.json').then(r => r.json())]);
  duration = data.duration_s; view = [0, duration];
  const cursor = document.getElementById('cursor'); cursor.max = duration;
  const p = summary.pass;
  document.getElementById('title').textContent = `${p.mission}: ${p.file.split('/').pop()}`;
  const rows = Object.entries(summary.comparisons).map(([k, c]) => `${k} RMS ${c.angle_deg.rms === null ? '–' : c.angle_deg.rms.toFixed(4)}°`);
  document.getElementById('summary').textContent = `${p.duration_s.toFixed(1)} s, ${p.filter_steps} filter steps, ${summary.events.length} events; ${rows.join(', ')}`;
  const ang = data.angles;
  plot('attitude in LVLH (dashed: predicted)', 'deg', ang.names.map((n, k) => ({name: n, t: ang.t, v: ang.values[k], colour: COLOURS[k % 3], dash: n.endsWith('predicted') ? '4 3' : ''})));
  for (const [k, e] of Object.entries(data.errors)) plot(`error against ${k}`, 'deg', series(e));
  for (const [k, r] of Object.entries(data.residuals)) plot(`innovation ${k}`, 'deg', series(r).map(s => ({...s, name: k})));
  plot('gyro bias', 'µrad/s', series(data.bias));
  plots.forEach(draw);
  const table = document.getElementById('events');
  for (const e of summary.events) {
    const tr = document.createElement('tr'); tr.className = 'event'; const t = (e.start_ns - data.t0_ns) * 1e-9; tr.dataset.t = t.toFixed(3);
    tr.innerHTML = `<td>${t.toFixed(1)}</td><td class="${e.severity}"></td><td></td>`;
    tr.children[1].textContent = e.kind; tr.children[2].textContent = e.message;
    tr.addEventListener('click', () => { cursorT = t; cursor.value = t; setView(t - 60, t + 60); });
    table.appendChild(tr);
  }
  cursor.addEventListener('input', () => { cursorT = +cursor.value; placeCursor(); });
  document.getElementById('reset').addEventListener('click', () => setView(0, duration));
  const player = await fetch('player.json').then(r => r.json());
  if (player.ws_port) follow(player.ws_port, data.t0_ns);
  document.body.dataset.ready = '1';
}
function follow(port, t0) {
  const ws = new WebSocket(`ws://${location.hostname}:${port}`, 'foxglove.sdk.v1'); ws.binaryType = 'arraybuffer';
  ws.onmessage = ev => {
    if (!(ev.data instanceof ArrayBuffer)) return;
    const v = new DataView(ev.data); if (v.getUint8(0) !== 2) return;
    const t = Number(v.getBigUint64(1, true) - BigInt(t0)) * 1e-9;
    document.getElementById('playback').textContent = t.toFixed(1) + ' s';
    for (const p of plots) if (p.playback) { const x = p.px(t); p.playback.setAttribute('x1', x); p.playback.setAttribute('x2', x); p.playback.setAttribute('visibility', 'visible'); }
  };
  ws.onerror = () => { document.getElementById('playback').textContent = 'not connected'; };
}
main().catch(err => { document.getElementById('summary').textContent = 'could not load the replay: ' + err; });
</script></body></html>
"""


#: Requests served at once; more connections are closed without a thread.
MAX_REQUESTS = 16
#: A request's line and headers must arrive within this long (a half-open one is dropped).
READ_TIMEOUT_S = 10.0


class _CappedServer(ThreadingHTTPServer):
    """At most ``MAX_REQUESTS`` threads: a connection beyond is closed, not queued."""

    daemon_threads = True
    request_queue_size = 128  # the listen backlog: a burst waits there, not in SYN retries

    def __init__(self, *args, **kwargs) -> None:
        self._slots = threading.BoundedSemaphore(MAX_REQUESTS)
        self.dropped = 0
        super().__init__(*args, **kwargs)

    def process_request(self, request, client_address) -> None:
        if not self._slots.acquire(blocking=False):
            self.dropped += 1
            self.shutdown_request(request)
            return
        try:
            super().process_request(request, client_address)
        except BaseException:
            self._slots.release()
            raise

    def process_request_thread(self, request, client_address) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            self._slots.release()


class _Handler(BaseHTTPRequestHandler):
    """Serves the page and the replay's documents; nothing else."""

    timeout = READ_TIMEOUT_S  # the socket's: a client that stops sending is let go

    def __init__(self, *args, routes: dict[str, tuple[bytes, str]], **kwargs) -> None:
        self.routes = routes
        super().__init__(*args, **kwargs)

    def do_GET(self) -> None:
        path = self.path.split('?', 1)[0]
        body = self.routes.get('/index.html' if path == '/' else path)
        if body is None:
            self.send_error(404, 'not part of the console')
            return
        data, kind = body
        self.send_response(200)
        self.send_header('Content-Type', kind)
        self.send_header('Content-Length', str(len(data)))
        self.send_header('Cache-Control', 'no-store')
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, format: str, *args) -> None:
        """Quiet: the console's requests are not the operator's business."""


class ConsoleServer:
    """The console's HTTP server, on its own thread.

    Args:
        replay_dir: A replay directory (``summary.json`` and ``console.json``).
        host: Address to bind.
        port: Port (0: any free port).
        ws_port: The WebSocket player's port, for the page to follow (None: none).
    """

    def __init__(self, replay_dir: Path, host: str, port: int, ws_port: int | None) -> None:
        docs = {}
        for name in ('summary.json', 'console.json'):
            path = replay_dir / name
            if not path.exists():
                msg = f'{replay_dir}: expected {name} (a replay directory written by marmotte replay), found none'
                raise FileNotFoundError(msg)
            docs[f'/{name}'] = (path.read_bytes(), 'application/json')
        routes = {
            '/index.html': (CONSOLE_HTML.encode(), 'text/html; charset=utf-8'),
            '/player.json': (json.dumps({'ws_port': ws_port}).encode(), 'application/json'),
            **docs,
        }
        self.httpd = _CappedServer((host, port), partial(_Handler, routes=routes))
        self.port = self.httpd.server_address[1]
        self._thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop serving."""
        self.httpd.shutdown()
        self.httpd.server_close()


__all__ = ['CONSOLE_HTML', 'MAX_REQUESTS', 'READ_TIMEOUT_S', 'ConsoleServer']
