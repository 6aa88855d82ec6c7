"""``console.json``: the replay's time series, thinned for the operator console.

One document beside ``summary.json``, written atomically: for each quantity a time axis (s
from the pass's first filter step) and its values, at most about 3,000 points each (the
minimum and maximum of each bucket kept, so a spike survives the thinning): the attitude as
3-2-1 Cardan angles in LVLH, reconstructed and predicted (deg); the error against each
comparison (deg) with the smoother's 3σ; each sensor's innovation (deg); the gyro bias
(µrad/s). NaN becomes null.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ingest.atomic import atomic_output
from replay.analysis.attitude_comparison import lvlh_cardan_angles
from replay.analysis.replay_types import ReplayResult
from replay.outputs.svg_plot import decimate


def _series(names: list[str], t: NDArray, *ys: NDArray) -> dict[str, Any]:
    """``{'names', 't', 'values'}``: thinned time axis and one list of values per name."""
    t, *ys = decimate(t, *ys)
    cols = [[None if not np.isfinite(v) else round(float(v), 6) for v in y] for y in ys]
    return {'names': names, 't': np.round(t, 3).tolist(), 'values': cols}


def console_series(res: ReplayResult) -> dict[str, Any]:
    """The console's series of one replayed pass (see the module docstring)."""
    t0 = int(res.fi.t_ns[0])
    t = (res.fi.t_ns - t0) * 1e-9
    out: dict[str, Any] = {'t0_ns': t0, 'duration_s': float(t[-1])}
    angles = np.degrees(lvlh_cardan_angles(res.inputs.orbit, res.fi.t_ns, res.smoothed.q))
    cols = [angles[:, i] for i in range(3)]
    names = ['roll', 'pitch', 'yaw']
    if res.predicted_q is not None:
        pred = np.degrees(lvlh_cardan_angles(res.inputs.orbit, res.fi.t_ns, res.predicted_q))
        cols += [pred[:, i] for i in range(3)]
        names += ['roll_predicted', 'pitch_predicted', 'yaw_predicted']
    out['angles'] = _series(names, t, *cols)
    out['errors'] = {}
    for key, c in res.comparisons.items():
        three_sigma = np.degrees(3 * c.sigma.max(axis=1))
        out['errors'][key] = _series(
            ['angle', 'sigma3'], (c.t_ns - t0) * 1e-9, np.degrees(c.angle), three_sigma
        )
    out['residuals'] = {
        name: _series(['deg'], t, np.degrees(np.linalg.norm(v, axis=1)))
        for name, v in res.record.innovations.items()
    }
    b = res.smoothed.bias * 1e6
    out['bias'] = _series(['x', 'y', 'z'], t, b[:, 0], b[:, 1], b[:, 2])
    return out


def write_console_series(res: ReplayResult, path: Path) -> Path:
    """``console.json``, atomically."""
    with atomic_output(path, 'w') as handle:
        json.dump(console_series(res), handle, separators=(',', ':'))
    return path


__all__ = ['console_series', 'write_console_series']
