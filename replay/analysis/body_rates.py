"""The flown body rates: the gyro's readings corrected by what the smoother estimated."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from replay.analysis.replay_types import ReplayResult


def body_rates(
    res: ReplayResult, k: NDArray[np.int64], held_at: int | None = None
) -> NDArray[np.float64]:
    """The gyro's rates at filter steps ``k``, corrected: body axes, rad/s.

    With the smoothed bias and, when the filter estimated them, scale factors and
    misalignments (``reconstruct.gyro_calibration``): each step's own, or with ``held_at`` those
    of that one step for all (over a short span the bias is constant, while its estimate may
    move with a manoeuvre the filter's model does not describe).
    """
    from reconstruct.gyro_calibration import GyroParameters

    sm = res.smoothed
    at = k if held_at is None else np.full(k.shape, held_at)
    if sm.calibration is None or not sm.calibration.size:
        return res.fi.gyro[k] - sm.bias[at]
    c = np.hstack([sm.bias[at], sm.calibration[at]])
    return GyroParameters.from_size(c.shape[1]).correct_many(c, res.fi.gyro[k])


__all__ = ['body_rates']
