"""Checks every scenario's replay must pass: planted anomalies found, the 3σ envelope honest."""

from __future__ import annotations

import numpy as np


def assert_planted_events_within_one_second(res, where: dict[str, tuple[str, int]], capsys) -> None:
    """Each planted anomaly (name → event kind, true epoch) has an event of that kind ≤ 1 s away."""
    t0 = int(res.fi.t_ns[0])
    for name, (kind, t_true) in where.items():
        found = [e for e in res.events if e.kind == kind]
        assert found, name
        err = min(abs(e.start_ns - t_true) for e in found) * 1e-9
        with capsys.disabled():
            print(
                f'\n{name}: planted at {(t_true - t0) * 1e-9:.1f} s, event {kind} {err:.2f} s away'
            )
        assert err <= 1.0, name


def assert_inside_3sigma(res, label: str, capsys, *, every_axis: bool = False) -> None:
    """Against the truth: ≥ 99 % inside the smoother's 3σ ellipsoid and a consistent NEES."""
    c = res.comparisons['truth']
    with capsys.disabled():
        print(
            f'\n{label}: error against truth RMS {np.degrees(np.sqrt(np.mean(c.angle**2))):.4f} deg, '
            f'{100 * c.inside_3sigma:.2f} % inside the 3 sigma ellipsoid, '
            f'{100 * c.inside_3sigma_axes:.2f} % inside 3 sigma on every axis, mean NEES {c.nees.mean():.2f}'
        )
    assert c.inside_3sigma >= 0.99
    if every_axis:
        assert c.inside_3sigma_axes >= 0.99  # the stricter box
    assert 2.5 < c.nees.mean() < 3.5  # χ², 3 degrees of freedom: consistent, not conservative
