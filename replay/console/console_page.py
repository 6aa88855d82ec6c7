"""The operator console ``marmotte serve`` gives at ``/``: one offline page over the replay.

Nothing is fetched but from the server itself: the pass summary, a cursor to scrub (a line
across every plot, with every series' value and unit under it in UTC), the replay's plotly
figures (``console.json``: the report's, linked in time), and the events list, where a click
moves the cursor to the event and every plot around it. When the WebSocket player runs, the
page follows its playback time (the protocol's time messages) with an orange line, the cursor
going with it while it plays (unless unticked), and says what to connect when no Foxglove
client drives it.

The HTTP server answers ``/`` (the page), ``/summary.json`` and ``/console.json`` (the
replay's outputs), ``/player.json`` (the WebSocket port), ``/plotly.min.js`` (from the
installed ``plotly`` package) and ``/linked-plots.js``, and nothing else.
"""

from __future__ import annotations

import json
import threading
from functools import partial
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from replay.outputs.linked_plots import LINKED_PLOTS_JS, plotly_js

CONSOLE_HTML = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>marmotte console</title><link rel="icon" href="data:,">
<script src="plotly.min.js"></script><script src="linked-plots.js"></script>
<style>
body{font-family:system-ui,sans-serif;margin:.8em 1.2em;color:#222}
h1{font-size:1.3em;margin:.2em 0}h2{font-size:1em;margin:1em 0 .3em}
#timeline{display:flex;flex-wrap:wrap;gap:.6em 1em;align-items:center;position:sticky;top:0;background:#fff;padding:.4em 0;z-index:5;border-bottom:1px solid #ddd}
#cursor{flex:1;min-width:200px}#state{font-size:.85em;color:#555;flex-basis:100%}
.plot{width:100%;margin:4px 0}
table{border-collapse:collapse;font-size:.85em;width:100%}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left;overflow-wrap:anywhere}
td.n{text-align:right;white-space:nowrap}
tr.event{cursor:pointer}tr.event:hover{background:#eef}
.alarm{color:#b00;font-weight:600}.warning{color:#a60}
#layout{display:grid;grid-template-columns:minmax(0,1fr) minmax(320px,30em);gap:1em}
#events td:nth-child(2){overflow-wrap:normal;word-break:keep-all}
#side{position:sticky;top:4.5em;align-self:start;max-height:calc(100vh - 5em);overflow-y:auto}
</style></head><body>
<h1 id="title">marmotte console</h1><div id="summary"></div>
<div id="timeline"><span>cursor <b id="now">–</b></span><input id="cursor" type="range" min="0" max="1" step="0.1" value="0">
<span>playback <b id="playback">–</b></span><label><input id="follow" type="checkbox" checked> cursor follows playback</label><button id="reset">whole pass</button><span id="state"></span></div>
<div id="layout"><div id="plots"></div><div id="side"><h2>Events</h2><table id="events"><tr><th>UTC</th><th>kind</th><th>what</th></tr></table>
<h2>At the cursor</h2><table id="readout"></table></div></div>
<script>
"use strict";
let t0ms = 0, duration = 1, cursorT = 0;
const utc = ms => new Date(ms).toISOString().replace('T', ' ').slice(0, 21) + ' UTC';
function unitOf(p) { const m = /\(([^)]*)\)\s*$/.exec(p.layout.yaxis.title.text || ''); return m ? m[1] : ''; }
function valueAt(tr, ms) {
  const x = tr.x, y = tr.y; if (!x || !x.length) return null;
  let lo = 0, hi = x.length - 1; if (ms < x[0]) return null;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (x[mid] <= ms) lo = mid; else hi = mid - 1; }
  const v = y[lo]; return Number.isFinite(v) ? v : null;
}
function readout() {
  const ms = t0ms + cursorT * 1e3;
  document.getElementById('now').textContent = `${utc(ms)} (${cursorT.toFixed(1)} s)`;
  const rows = [];
  for (const p of MarmottePlots.plots) {
    if (p.dataset.kind !== 'series') continue;
    const unit = unitOf(p), what = p.dataset.id.replace('-', ' ');
    for (const tr of p._fullData) {
      if (tr.showlegend === false || tr.name === 'events' || (tr.mode || '').indexOf('lines') < 0 || tr.x.length < 3) continue;
      const v = valueAt(tr, ms), band = tr.fill === 'tonexty';  // a ±3σ band: its half-width
      const text = v === null ? '–' : (band ? '±' + Math.abs(v).toPrecision(4) : v.toPrecision(5));
      rows.push(`<tr><td>${what}</td><td>${tr.name}</td><td class="n">${text} ${unit}</td></tr>`);
    }
  }
  document.getElementById('readout').innerHTML = '<tr><th>plot</th><th>series</th><th>value</th></tr>' + rows.join('');
}
function moveCursor(t) { cursorT = t; document.getElementById('cursor').value = t; readout(); return MarmottePlots.marker('cursor', t0ms + t * 1e3, '#000'); }
async function main() {
  const [summary, data] = await Promise.all([fetch('summary.json').then(r => r.json()), fetch('console.json').then(r => r.json())]);
  t0ms = data.t0_ns * 1e-6; duration = data.duration_s;
  const cursor = document.getElementById('cursor'); cursor.max = duration;
  const p = summary.pass;
  document.getElementById('title').textContent = `${p.mission}: ${p.file.split('/').pop()}`;
  const rows = Object.entries(summary.comparisons).map(([k, c]) => `${k} RMS ${c.angle_deg.rms === null ? '–' : c.angle_deg.rms.toFixed(4)}°`);
  document.getElementById('summary').textContent = `${utc(t0ms)} for ${p.duration_s.toFixed(1)} s, ${p.filter_steps} filter steps, ${summary.events.length} events; ${rows.join(', ')}`;
  await MarmottePlots.draw(document.getElementById('plots'), data.figures);
  const table = document.getElementById('events');
  for (const e of summary.events) {
    const tr = document.createElement('tr'); tr.className = 'event'; const t = (e.start_ns * 1e-6 - t0ms) * 1e-3; tr.dataset.t = t.toFixed(3);
    tr.innerHTML = `<td></td><td class="${e.severity}"></td><td></td>`;
    tr.children[0].textContent = utc(e.start_ns * 1e-6).slice(11, 21); tr.children[1].textContent = e.kind; tr.children[2].textContent = e.message;
    tr.addEventListener('click', () => { moveCursor(t); MarmottePlots.showRange(t0ms + (t - 60) * 1e3, t0ms + (t + 60) * 1e3); });
    table.appendChild(tr);
  }
  cursor.addEventListener('input', () => moveCursor(+cursor.value));
  document.getElementById('reset').addEventListener('click', () => MarmottePlots.reset());
  await moveCursor(0);
  const player = await fetch('player.json').then(r => r.json());
  follow(player.ws_port);
  document.body.dataset.ready = '1';
}
function follow(port) {
  const state = document.getElementById('state'), shown = document.getElementById('playback');
  if (!port) { shown.textContent = 'none'; state.textContent = 'No player: marmotte serve was started without the WebSocket player, so nothing follows playback.'; return; }
  state.textContent = `The player streams replay.mcap at ws://${location.hostname}:${port}: connect Foxglove or Lichtblick there to control playback; the orange line follows its time.`;
  const ws = new WebSocket(`ws://${location.hostname}:${port}`, 'foxglove.sdk.v1'); ws.binaryType = 'arraybuffer';
  shown.textContent = 'connecting';
  let last = 0, lastMs = null;
  ws.onmessage = ev => {
    if (!(ev.data instanceof ArrayBuffer)) return;
    const v = new DataView(ev.data); if (v.getUint8(0) !== 2) return;
    const ms = Number(v.getBigUint64(1, true) / 1000000n);
    shown.textContent = ((ms - t0ms) * 1e-3).toFixed(1) + ' s';
    const now = performance.now(); if (now - last < 250) return; last = now;  // redraw at most 4 per second
    MarmottePlots.marker('playback', ms, '#e69f00');
    // while the player plays (its time moves), the cursor and its readout go with it
    if (lastMs !== null && ms !== lastMs && document.getElementById('follow').checked) moveCursor((ms - t0ms) * 1e-3);
    lastMs = ms;
  };
  ws.onerror = () => { shown.textContent = 'not connected'; state.textContent = `Could not reach the player at ws://${location.hostname}:${port}.`; };
  ws.onclose = () => { if (shown.textContent === 'connecting') shown.textContent = 'not connected'; };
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
            '/plotly.min.js': (plotly_js().encode(), 'text/javascript; charset=utf-8'),
            '/linked-plots.js': (LINKED_PLOTS_JS.encode(), 'text/javascript; charset=utf-8'),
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
