"""Bois's analytic theory against numerical integration of the same Hipparcos model."""

from __future__ import annotations

import numpy as np
import pytest

from replay.prediction.bois_theory import (
    HIPPARCOS_C,
    HIPPARCOS_OMEGA,
    HIPPARCOS_TORQUE,
    BoisTheory,
    FourierTorque,
    first_order,
    fit_to_angles,
    integrate_euler_state,
)

#: A and B are not in the thesis: assumed (C > max(A, B)), as the notes' §7.3 does.
A_ASSUMED, B_ASSUMED = 250.0, 280.0
ARCSEC = np.degrees(1) * 3600


def _errors(order, scale, t_s, A=A_ASSUMED, B=B_ASSUMED):
    model = HIPPARCOS_TORQUE.scaled(scale)
    theory = BoisTheory(A, B, HIPPARCOS_C, HIPPARCOS_OMEGA, model, order=order)
    angles, rates = theory.angles((np.asarray(t_s) * 1e9).astype(np.int64))
    numeric, _ = integrate_euler_state(A, B, HIPPARCOS_C, model, angles[0], rates[0], t_s)
    return np.abs(numeric - angles)


def test_secular_rates_do_not_depend_on_a_and_b():
    # notes F9: ε n_α1 C = 6.6475e-3, ε n_β1 C = 7.5812e-3 (SI) with the Hipparcos model
    for a, b in ((250.0, 280.0), (150.0, 160.0)):
        sa, sb, _ = first_order(a, b, HIPPARCOS_C, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE)
        assert sa.n * HIPPARCOS_C == pytest.approx(6.6475e-3, rel=1e-4)
        assert sb.n * HIPPARCOS_C == pytest.approx(7.5812e-3, rel=1e-4)
        # "42 and 37 times weaker than ω"
        assert HIPPARCOS_OMEGA / sa.n == pytest.approx(42.0, abs=0.5)
        assert HIPPARCOS_OMEGA / sb.n == pytest.approx(37.0, abs=0.5)


def test_first_order_solves_the_first_order_equations():
    """F6: the series substituted in (22)–(23) leave machine-precision residuals, random data."""
    rng = np.random.default_rng(2)
    A, B, C, w = 1.0, 1.3, 2.0, 0.7
    model = FourierTorque(
        0.3,
        -0.2,
        *(np.r_[0.0, rng.normal(size=5)] for _ in range(4)),
        np.r_[0.0, rng.normal(size=9)],
        np.r_[0.0, rng.normal(size=9)],
    )
    theory = BoisTheory(A, B, C, w, model, order=1, gamma_bar=0.4)
    t = np.linspace(0, 30, 301)
    h = 1e-3

    def rates_at(x):
        return theory.angles((x * 1e9).astype(np.int64))[1]

    ad, bd, _ = rates_at(t).T
    # second derivatives by central differences of the analytic rates (error ~ h² ≈ 1e-6)
    add, bdd, gdd = ((rates_at(t + h) - rates_at(t - h)) / (2 * h)).T
    g0 = w * t + 0.4
    n = model.torque(g0)
    r1 = (
        A * np.cos(g0) * add
        + A * np.sin(g0) * bdd
        + w * (-A + B - C) * (np.sin(g0) * ad - np.cos(g0) * bd)
        - n[:, 0]
    )
    r2 = (
        -B * np.sin(g0) * add
        + B * np.cos(g0) * bdd
        + w * (A - B - C) * (np.cos(g0) * ad + np.sin(g0) * bd)
        - n[:, 1]
    )
    r3 = C * gdd - n[:, 2]
    assert max(np.abs(r1).max(), np.abs(r2).max(), np.abs(r3).max()) < 1e-4


@pytest.mark.parametrize('order', [1, 2])
def test_error_scales_as_the_torque_to_the_order_plus_one(order, capsys):
    t = np.linspace(0.0, 600.0, 61)
    scales = np.array([0.4, 0.2, 0.1, 0.05])
    errs = np.array([_errors(order, s, t).max() for s in scales])
    slopes = np.diff(np.log(errs)) / np.diff(np.log(scales))
    with capsys.disabled():
        print(
            f'\norder {order}: max error over 600 s for torque scales {scales.tolist()}: {np.round(errs * ARCSEC, 5).tolist()}″, log-log slopes {np.round(slopes, 3).tolist()}'
        )
    assert np.all(np.abs(slopes - (order + 1)) <= 0.2)


def test_errors_at_10_and_600_seconds_beside_the_thesis(capsys):
    """Thesis (first order): 0″.001 → 18″ in α, 0″.0002 → 4″ in β, 0″.04 → 6′.8 in γ, over
    10 s → 600 s. Ours with the assumed A = 250, B = 280 kg·m² (C = 341)."""
    t = np.array([0.0, 10.0, 600.0])
    rows = []
    for order in (1, 2):
        e = _errors(order, 1.0, t) * ARCSEC
        rows.append(e)
        with capsys.disabled():
            print(
                f'\norder {order} (A=250, B=280, C=341 kg·m²): 10 s α {e[1, 0]:.4f}″ β {e[1, 1]:.5f}″ γ {e[1, 2]:.5f}″; 600 s α {e[2, 0]:.2f}″ β {e[2, 1]:.2f}″ γ {e[2, 2]:.2f}″'
            )
    with capsys.disabled():
        print(
            'thesis, first order: 10 s α 0.001″ β 0.0002″ γ 0.04″; 600 s α 18″ β 4″ γ 408″ (6′.8)'
        )
    first = rows[0]
    # the same orders of magnitude as the thesis's (A, B unknown): within a factor 10
    for ours, thesis in zip(
        [first[1, 0], first[1, 1], first[1, 2], first[2, 0], first[2, 1], first[2, 2]],
        [0.001, 0.0002, 0.04, 18, 4, 408],
        strict=True,
    ):
        assert thesis / 10 < ours < thesis * 10
    # order 2 improves γ at 600 s by more than 10 (the thesis: γ is the angle order 2 fixes)
    assert rows[1][2, 2] < first[2, 2] / 10


def test_fitting_n_gamma1_and_the_initial_conditions():
    """Data from the numerical model over 600 s: the fitted second-order theory follows it to
    a fraction of the unfitted one's error."""
    t = np.linspace(0.0, 600.0, 121)
    t_ns = (t * 1e9).astype(np.int64)
    theory = BoisTheory(
        A_ASSUMED, B_ASSUMED, HIPPARCOS_C, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE, order=2
    )
    ang, rates = theory.angles(t_ns)
    data, _ = integrate_euler_state(
        A_ASSUMED,
        B_ASSUMED,
        HIPPARCOS_C,
        HIPPARCOS_TORQUE,
        ang[0],
        rates[0] * [1.0, 1.0, 1.0 + 2e-7],
        t,
    )
    before = np.max(np.abs(data - ang))
    _, residuals, params = fit_to_angles(theory, t_ns, data)
    assert np.max(np.abs(residuals)) < before / 5
    assert params['n_gamma1'] != 0.0


def test_inertia_hypothesis_is_checked():
    with pytest.raises(ValueError, match='C > max'):
        BoisTheory(300.0, 200.0, 250.0, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE)
