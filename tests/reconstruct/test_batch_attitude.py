"""Batch representations over a Hipparcos-like revolution: jets every ~600 s, attitude angles
from Bois's first-order theory plus rate jumps, star-mapper-like noise."""

from __future__ import annotations

import numpy as np
import pytest

from reconstruct.batch_attitude import fit_shared_harmonics, fit_splines_between_jets
from replay.prediction.bois_theory import HIPPARCOS_C, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE, BoisTheory

NOISE = np.radians(0.05 / 3600)  # 0″.05 per sample
JETS = np.array(
    [610.0, 1190.0, 1830.0, 2400.0, 3020.0, 3610.0, 4180.0, 4790.0, 5400.0, 6010.0, 6620.0, 7200.0]
)


def _revolution(seed=0):
    t = np.arange(0.0, 7668.0, 2.0)
    theory = BoisTheory(250.0, 280.0, HIPPARCOS_C, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE, order=1)
    angles, _ = theory.angles((t * 1e9).astype(np.int64))
    # each jet changes α's rate by a few 0″.1/s (the ±10′ dead band kept by small impulses)
    rng = np.random.default_rng(1)
    kicks = rng.normal(size=JETS.size) * np.radians(0.3 / 3600)
    alpha = angles[:, 0] + np.sum(
        np.clip(t[:, None] - JETS[None, :], 0, None) * kicks[None, :], axis=1
    )
    noise = np.random.default_rng(seed).normal(size=t.size) * NOISE
    return t, alpha, alpha + noise


def test_shared_harmonics_reach_the_noise_level():
    t, truth, observed = _revolution()
    fit = fit_shared_harmonics(t, observed, JETS, HIPPARCOS_OMEGA, harmonics=15)
    # the model holds the first-order theory exactly (harmonics of γ₀ and linear terms):
    # residuals at the noise level, the fitted curve within the noise of the truth
    assert fit.rms == pytest.approx(NOISE, rel=0.1)
    assert np.sqrt(np.mean((fit.fitted - truth) ** 2)) < 0.3 * NOISE


def test_splines_between_jets_are_continuous_and_fit():
    t, _, observed = _revolution()
    fit = fit_splines_between_jets(t, observed, JETS)
    p = fit.parameters.reshape(-1, 4)
    bounds = np.concatenate([[t[0]], JETS, [t[-1]]])
    h = np.diff(bounds)
    ends = p[:, 0] + p[:, 1] * h + p[:, 2] * h**2 + p[:, 3] * h**3
    assert np.allclose(ends[:-1], p[1:, 0], atol=1e-12)  # continuous at every jet
    # a cubic per ~600 s cannot follow the 3γ harmonics (P/3 ≈ 2556 s) exactly: the residual
    # is the model error, reported, and far below the thesis's first-order errors (″)
    assert np.degrees(fit.rms) * 3600 < 1.0


def test_formal_errors_match_a_monte_carlo():
    fits = [
        fit_shared_harmonics(*_revolution(seed)[::2], JETS, HIPPARCOS_OMEGA, harmonics=15)
        for seed in range(60)
    ]
    params = np.array([f.parameters for f in fits])
    spread = params.std(axis=0, ddof=1)
    formal = np.mean([f.formal_errors for f in fits], axis=0)
    ratio = spread / formal
    assert np.all(np.abs(ratio - 1) < 0.35)  # 60 runs: the spread is known to about ±20 %
    assert abs(np.median(ratio) - 1) < 0.1
