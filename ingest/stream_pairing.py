"""Several single-valued streams (parameters) combined into one vector stream.

Telemetry parameters arrive one per channel (``GYRO_X``, ``GYRO_Y``, ``GYRO_Z``), sampled
together in principle and not always to the nanosecond. The first stream's epochs are the
vector's; each other stream contributes, at each epoch, either its nearest sample within a
declared tolerance (``pair_within_s``; 0 pairs only equal epochs) or its value interpolated
linearly between the samples around the epoch (``interpolate``, never beyond its first or last
sample). An epoch where some stream has nothing to give is dropped, and counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ingest.stream import Stream


@dataclass(frozen=True)
class Paired:
    """The combined epochs and columns, and how many epochs of the first stream were dropped.

    Attributes:
        t_ns: Epochs, int64 ns (M,).
        columns: One column per input column, M rows each, in input order.
        dropped: Epochs of the first stream without a partner in every other.
    """

    t_ns: NDArray[np.int64]
    columns: dict[str, NDArray[np.float64]]
    dropped: int


def nearest_sample(
    t_ref: NDArray[np.int64], t: NDArray[np.int64]
) -> tuple[NDArray[np.intp], NDArray[np.int64]]:
    """For each reference epoch, the index of the nearest of sorted ``t`` and its distance, ns."""
    right = np.clip(np.searchsorted(t, t_ref), 0, t.shape[0] - 1)
    left = np.clip(right - 1, 0, t.shape[0] - 1)
    pick = np.where(np.abs(t[left] - t_ref) <= np.abs(t[right] - t_ref), left, right)
    return pick, np.abs(t[pick] - t_ref)


def pair_streams(
    streams: list[tuple[Stream, list[str]]], *, tolerance_ns: int = 0, interpolate: bool = False
) -> Paired:
    """Combine streams on the first one's epochs (see the module).

    Args:
        streams: Each stream with the columns it contributes, the first giving the epochs.
        tolerance_ns: Largest distance to a paired sample, ns.
        interpolate: Interpolate instead of pairing.

    Returns:
        The combined epochs and columns, named ``<stream>.<column>``.
    """
    ref = streams[0][0]
    t_ref = ref.t_ns
    if t_ref.shape[0] == 0:
        return Paired(
            t_ref, {f'{s.name}.{n}': np.zeros(0) for s, names in streams for n in names}, 0
        )
    keep = np.ones(t_ref.shape[0], np.bool_)
    columns: dict[str, NDArray[np.float64]] = {}
    for stream, names in streams:
        order = np.argsort(stream.t_ns, kind='stable')
        t = stream.t_ns[order]
        for name in names:
            values = np.asarray(stream.columns[name], dtype=np.float64)[order]
            key = f'{stream.name}.{name}'
            if stream is ref:
                columns[key] = np.asarray(ref.columns[name], dtype=np.float64)
            elif t.shape[0] == 0:
                keep[:] = False
                columns[key] = np.full(t_ref.shape[0], np.nan)
            elif interpolate:
                # relative to the first epoch: float64 holds ns exactly over 100 days, not 50 years
                x = (t - t_ref[0]).astype(np.float64)
                columns[key] = np.interp((t_ref - t_ref[0]).astype(np.float64), x, values)
                keep &= (t_ref >= t[0]) & (t_ref <= t[-1])
            else:
                pick, gap = nearest_sample(t_ref, t)
                columns[key] = values[pick]
                keep &= gap <= tolerance_ns
    return Paired(t_ref[keep], {k: v[keep] for k, v in columns.items()}, int((~keep).sum()))


__all__ = ['Paired', 'nearest_sample', 'pair_streams']
