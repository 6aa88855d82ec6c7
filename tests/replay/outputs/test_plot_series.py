"""Gaps drawn as breaks and thinning that keeps spikes, against direct counts."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from replay.outputs.plot_series import plot_ready, thin, with_breaks


def test_a_gap_of_six_samples_is_a_break_and_five_missing_samples_are_not():
    t = np.arange(100.0)
    y = np.sin(t)
    y[40:46] = np.nan  # 6 missing: the step across is 7 periods
    y[70:74] = np.nan  # 4 missing: 5 periods, not longer than 5
    tb, yb = with_breaks(t, y)
    nan = np.flatnonzero(np.isnan(yb))
    assert nan.size == 1 and 39 < tb[nan[0]] < 46
    assert np.all(np.diff(tb) > 0)
    assert np.array_equal(yb[np.isfinite(yb)], y[np.isfinite(y)])


def test_thinning_keeps_a_one_sample_spike_and_bounds_the_points():
    rng = np.random.default_rng(1)
    t = np.arange(54_000) * 0.1
    y = rng.normal(0, 1e-3, t.size)
    y[31_337] = 5.0
    y[12_000] = -4.0
    tt, yt = plot_ready(t, y, columns=1000)
    assert tt.size <= 2 * 1000
    assert yt.max() == 5.0 and yt.min() == -4.0
    assert np.all(np.diff(tt) > 0)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(10, 3000),
    holes=st.lists(st.tuples(st.integers(0, 2999), st.integers(1, 40)), max_size=5),
    columns=st.integers(5, 200),
    seed=st.integers(0, 2**31),
)
def test_every_column_keeps_its_extremes_and_every_break_survives(n, holes, columns, seed):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.9, 1.1, n))
    y = rng.normal(size=n)
    for start, length in holes:
        y[start : start + length] = np.nan
    tb, yb = with_breaks(t, y)
    tt, yt = thin(tb, yb, columns)
    assert np.isnan(yt).sum() == np.isnan(yb).sum()
    if tb.size <= 2 * columns:
        assert np.array_equal(tt, tb)
        return
    # per run between breaks and per column: the thinned min and max are the data's
    run = np.cumsum(np.isnan(yb))
    col = np.minimum(((tb - tb[0]) / (tb[-1] - tb[0]) * columns).astype(int), columns - 1)
    kept_run = np.cumsum(np.isnan(yt))
    kept_col = np.minimum(((tt - tb[0]) / (tb[-1] - tb[0]) * columns).astype(int), columns - 1)
    for r, c in set(zip(run[np.isfinite(yb)], col[np.isfinite(yb)], strict=True)):
        inb = (run == r) & (col == c) & np.isfinite(yb)
        ink = (kept_run == r) & (kept_col == c) & np.isfinite(yt)
        assert yt[ink].max() == yb[inb].max() and yt[ink].min() == yb[inb].min()
