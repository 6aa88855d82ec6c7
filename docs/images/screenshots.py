"""Screenshots of the report and the console for docs/outputs.md (headless Chromium).

Replays the planted leo pass, then photographs ``report.html`` and the ``marmotte serve``
console at 1280 and 1920 px wide; the report is cut below its first plots (the page runs on).

Run: python docs/images/screenshots.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def _ready(b) -> None:
    end = time.monotonic() + 60
    while b.evaluate('document.body.dataset.ready') != '1' and time.monotonic() < end:
        time.sleep(0.1)
    time.sleep(1.0)


def _shoot(b, path: Path, height: int) -> None:
    from PIL import Image

    b.screenshot(path)
    img = Image.open(path)
    img.crop((0, 0, img.width, min(img.height, height))).save(path, optimize=True)
    print(path, img.width, min(img.height, height))


def main() -> None:
    """Replay the planted pass and write the four screenshots beside this script."""
    from replay.analysis.pass_replay import load_replay_inputs, run_replay
    from replay.console.console_page import ConsoleServer
    from replay.console.pass_server import Player, load_recording, serve_paths
    from replay.outputs.replay_outputs import write_outputs
    from replay.simulation.pass_simulation import ANOMALIES
    from replay.simulation.pass_writer import write_pass
    from tests.headless_browser import Browser

    d = Path(tempfile.mkdtemp(prefix='marmotte-shots-'))
    path, mission, _ = write_pass('leo', d / 'leo.mcap', planted=ANOMALIES)
    written = write_outputs(run_replay(load_replay_inputs(path, mission)), d / 'out')
    player = Player(load_recording(serve_paths(d / 'out')), port=0)
    server = ConsoleServer(d / 'out', '127.0.0.1', 0, player.port)
    here = Path(__file__).parent
    try:
        for width in (1280, 1920):
            with Browser(width, 1000) as b:
                b.open(Path(written['report']).as_uri())
                _ready(b)
                _shoot(b, here / f'report-{width}.png', 2600)
                b.open(f'http://127.0.0.1:{server.port}/')
                _ready(b)
                b.evaluate(
                    "document.querySelectorAll('tr.event')[0].click()"
                )  # the cursor on the first event, the plots around it
                time.sleep(1.0)
                _shoot(b, here / f'console-{width}.png', 1800)
    finally:
        server.close()
        player.close()


if __name__ == '__main__':
    main()
