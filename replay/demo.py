"""``marmotte demo``: simulate the ``leo`` scenario with a planted gyro bias step and replay it.

The pass (90 minutes at 10 Hz, a ROS 2 MCAP with its mission file) is written into the output
directory, replayed (filter, smoother, nadir prediction, comparison with the simulated truth
and the onboard estimate, events), and the report's path is printed with what was found.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from replay.analysis.pass_replay import REPLAY_STEPS
from replay.outputs.replay_outputs import OUTPUT_STEPS

# simulate and write (2), read the pass (1), then the replay's and the outputs' own steps
DEMO_STEPS = 3 + REPLAY_STEPS + OUTPUT_STEPS


def run_demo(out: Path, progress: Callable[[str], None] | None = None) -> list[str]:
    """Simulate, replay, write the outputs into ``out``; return the lines to print."""
    import numpy as np

    from replay.analysis.pass_replay import load_replay_inputs, run_replay
    from replay.outputs.replay_outputs import write_outputs
    from replay.simulation.pass_writer import write_pass

    say = progress or (lambda _m: None)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    path, mission, truth = write_pass(
        'leo', out / 'leo_pass.mcap', planted=('bias_step',), progress=say
    )
    say('read the pass')
    res = run_replay(load_replay_inputs(path, mission), progress=say)
    written = write_outputs(res, out / 'replay', progress=say)
    planted = truth.anomalies['bias_step']['t_ns']
    t0 = int(res.fi.t_ns[0])
    lines = [
        f'simulated {path} ({path.stat().st_size / 1e6:.1f} MB) with mission file {mission}',
        f'replayed {res.fi.t_ns.size} filter steps in {time.perf_counter() - start:.1f} s (simulation included)',
    ]
    for key, c in res.comparisons.items():
        # the smoother's 3σ bounds its error against the truth, not the other comparisons
        envelope = (
            f', inside the smoother 3σ ellipsoid {100 * c.inside_3sigma:.1f} % of epochs'
            f' (mean NEES {c.nees.mean():.2f})'
            if key == 'truth'
            else ''
        )
        lines.append(
            f'  attitude against {key:<10}: RMS {np.degrees(np.sqrt(np.mean(c.angle**2))):.4f}°, '
            f'max {np.degrees(c.angle.max()):.4f}°{envelope}'
        )
    lines.append(f'gyro bias step planted at {(planted - t0) * 1e-9:.1f} s; events found:')
    for e in res.events:
        lines.append(
            f'  [{e.severity.name.lower()}] {e.kind} at {(e.start_ns - t0) * 1e-9:.1f} s: {e.message}'
        )
    if not res.events:
        lines.append('  none')
    lines.append(f'report: {written["report"]}')
    lines.append(f'summary: {written["summary"]}; smoothed attitude: {written["aem"]}')
    lines.append(
        f'frames, residuals and events for Foxglove, Lichtblick or Rerun: {written["mcap"]}'
    )
    return lines


__all__ = ['run_demo']
