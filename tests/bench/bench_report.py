"""Benchmark: ``report.html`` of a 90-minute leo pass, its size and its render in Chromium.

Ours: the report as ``marmotte replay`` writes it (series broken at gaps and thinned to two
samples per pixel column, ``replay.outputs.plot_series``). Peer, in the same run: the same
figures with every sample kept (54,000 per series), as a page that hands plotly the raw series
would be. Printed: each page's size, the time from navigation to every plot drawn in headless
Chromium (first load in each of ``--runs`` fresh browsers, the first contentful paint, and
reloads in a running browser; medians), and ratios.
Goals (#22): under 8 MB, under 3 s.

Run: python tests/bench/bench_report.py [--runs 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def _load(b, page: Path) -> tuple[float, float]:
    """Seconds to every plot drawn, and to the first contentful paint (the verdict's text)."""
    a = time.perf_counter()
    b.open(page.as_uri())
    while b.evaluate('document.body.dataset.ready') != '1':
        time.sleep(0.01)
    drawn = time.perf_counter() - a
    assert b.console_errors() == [], b.console_errors()
    fcp = b.evaluate(
        "performance.getEntriesByName('first-contentful-paint').map(e => e.startTime)[0] || 0"
    )
    return drawn, fcp * 1e-3


def _render_s(page: Path, runs: int) -> tuple[float, float, float]:
    """Median drawn time in fresh browsers, its first paint, and the median of reloads."""
    from tests.headless_browser import Browser

    fresh, paint, warm = [], [], []
    for _ in range(runs):
        with Browser(1280, 900) as b:
            drawn, fcp = _load(b, page)
            fresh.append(drawn)
            paint.append(fcp)
            if len(warm) < runs:
                warm += [_load(b, page)[0] for _ in range(2)]
    return statistics.median(fresh), statistics.median(paint), statistics.median(warm)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=3)
    args = parser.parse_args()
    from replay.analysis.pass_replay import load_replay_inputs, run_replay
    from replay.outputs import pass_figures
    from replay.outputs.plot_series import with_breaks
    from replay.outputs.replay_outputs import summary
    from replay.outputs.report_page import report_html
    from replay.simulation.pass_simulation import ANOMALIES
    from replay.simulation.pass_writer import write_pass

    d = Path(tempfile.mkdtemp(prefix='bench-report-'))
    path, mission, _ = write_pass('leo', d / 'leo.mcap', planted=ANOMALIES)
    res = run_replay(load_replay_inputs(path, mission))
    doc = summary(res)
    pages = {}
    a = time.perf_counter()
    pages['ours'] = report_html(res, doc)
    built = time.perf_counter() - a
    with mock.patch.object(pass_figures, 'plot_ready', lambda t, y, *_a, **_k: with_breaks(t, y)):
        pages['every sample'] = report_html(res, doc)
    print(f'report of a {res.fi.t_ns.size}-step pass, built in {built:.2f} s')
    figures = {}
    for name, text in pages.items():
        page = d / f'{name.replace(" ", "-")}.html'
        page.write_text(text)
        first, paint, warm = _render_s(page, args.runs)
        figures[name] = (page.stat().st_size, first, warm)
        print(
            f'{name:>13}: {page.stat().st_size / 1e6:6.2f} MB; every plot drawn in {first:5.2f} s '
            f'in a fresh browser (text painted at {paint:4.2f} s), {warm:5.2f} s on reload '
            f'(medians of {args.runs} browsers)'
        )
    (s0, f0, w0), (s1, f1, w1) = figures['ours'], figures['every sample']
    print(
        f'ratio every sample / ours: size {s1 / s0:.2f}x, fresh {f1 / f0:.2f}x, reload {w1 / w0:.2f}x'
    )
    print(f'goals: size < 8 MB: {s0 < 8e6}; drawn < 3 s (fresh browser): {f0 < 3.0}')


if __name__ == '__main__':
    main()
