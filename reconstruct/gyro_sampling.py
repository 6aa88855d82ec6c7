"""What a gyro sample is, and the rate the filter applies over each of its steps.

The filter (``attitude_filter.run_mekf``) applies one rate over each step [t_k, t_k+1). A gyro
sample can be:

- ``interval_start``: the mean rate over the interval that *starts* at its epoch (until the
  next sample) — the filter's own convention, applied as it is;
- ``interval_end``: the mean rate over the interval that *ends* at its epoch (since the
  previous sample) — what most IMUs output and strapdown integrators assume (VQF, Madgwick):
  the rate over [t_k, t_k+1) is the next sample;
- ``instant``: the rate at its epoch — over a step, the mean of the samples at both ends.

Taking one for another shifts the attitude by one sample: at 2 rad/s and 286 Hz, 0.4°.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

GYRO_SAMPLINGS = ('interval_start', 'interval_end', 'instant')


def _check(sample: str) -> None:
    if sample not in GYRO_SAMPLINGS:
        msg = f'gyro sampling: expected one of {", ".join(GYRO_SAMPLINGS)}, found {sample!r}'
        raise ValueError(msg)


def gyro_over_steps(rates: NDArray[np.float64], sample: str) -> NDArray[np.float64]:
    """The rate over [t_k, t_k+1) for each sample epoch k, (N, 3) (the last one repeated)."""
    _check(sample)
    if sample == 'interval_start':
        return rates
    later = np.concatenate([rates[1:], rates[-1:]])
    return later if sample == 'interval_end' else 0.5 * (rates + later)


def rates_on_grid(
    t_gyro: NDArray[np.int64], rates: NDArray[np.float64], grid: NDArray[np.int64], sample: str
) -> NDArray[np.float64]:
    """The rate over each step [grid_k, grid_k+1) of a grid finer than the gyro's, (M, 3).

    Every grid epoch lies within the gyro's span. A step inside the gyro interval
    [t_j, t_j+1) takes that interval's rate: sample j (``interval_start``), sample j + 1
    (``interval_end``) or their mean (``instant``).
    """
    _check(sample)
    j = np.clip(np.searchsorted(t_gyro, grid, side='right') - 1, 0, len(t_gyro) - 1)
    return gyro_over_steps(rates, sample)[j]


__all__ = ['GYRO_SAMPLINGS', 'gyro_over_steps', 'rates_on_grid']
