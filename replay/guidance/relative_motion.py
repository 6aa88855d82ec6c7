"""Linear relative motion about a target on a Keplerian orbit (Kara-Zaitri ch. 1 and annex A).

Two local frames, named in every function:

- **LVLH** (CCSDS / Yamanaka–Ankersen, the thesis's chapters 6–8): z from the target towards
  the Earth (R-bar), y opposite to the orbital angular momentum (H-bar), x = y ∧ z (V-bar,
  the velocity direction on a circular orbit).
- **RSW** (Hill, the thesis's chapters 1–4): x radial outwards, y along-track, z along the
  angular momentum. ``x_lvlh = y_rsw``, ``y_lvlh = −z_rsw``, ``z_lvlh = −x_rsw``.

Relative states are ``[x, y, z, vx, vy, vz]`` of the chaser with respect to the target, m and
m/s, the velocity being the one seen in the rotating frame (not the difference of inertial
velocities). Transition matrices act on such states.

The Yamanaka–Ankersen transition matrix (valid for 0 ≤ e < 1) uses the true anomaly as
independent variable; time enters only through J = k²(t − t₀), k² = √(μ/p³). It is applied in
real coordinates through the scaling T(ν): x̃ = ρx, x̃' = −e sin ν · x + ẋ/(k²ρ), ρ = 1 + e cos ν.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sensors.orbit import MU_EARTH

#: Rows of an LVLH state taken from an RSW state (and the signs), for positions and velocities.
_LVLH_FROM_RSW = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


def lvlh_from_rsw(state_rsw: ArrayLike) -> NDArray[np.float64]:
    """Relative states (..., 6) in RSW → LVLH (x_L = y_R, y_L = −z_R, z_L = −x_R)."""
    s = np.asarray(state_rsw, dtype=np.float64)
    return np.concatenate([s[..., :3] @ _LVLH_FROM_RSW.T, s[..., 3:] @ _LVLH_FROM_RSW.T], axis=-1)


def rsw_from_lvlh(state_lvlh: ArrayLike) -> NDArray[np.float64]:
    """Relative states (..., 6) in LVLH → RSW."""
    s = np.asarray(state_lvlh, dtype=np.float64)
    return np.concatenate([s[..., :3] @ _LVLH_FROM_RSW, s[..., 3:] @ _LVLH_FROM_RSW], axis=-1)


def eccentric_from_mean_anomaly(mean: ArrayLike, e: float) -> NDArray[np.float64]:
    """Eccentric anomaly (rad) solving Kepler's equation M = E − e sin E, vectorized."""
    m = np.asarray(mean, dtype=np.float64)
    # Starts from which Newton converges for every e < 1 (M + e sign(sin M) for high e).
    ecc = m + e * np.sin(m) if e < 0.8 else m + e * np.where(np.sin(m) >= 0, 1.0, -1.0)
    for _ in range(60):
        f = ecc - e * np.sin(ecc) - m
        step = f / (1.0 - e * np.cos(ecc))
        ecc = ecc - step
        if float(np.max(np.abs(step), initial=0.0)) < 1e-15:
            break
    return ecc


def true_from_eccentric_anomaly(ecc: ArrayLike, e: float) -> NDArray[np.float64]:
    """True anomaly (rad), continuous with E (same number of revolutions)."""
    ecc = np.asarray(ecc, dtype=np.float64)
    half = np.arctan2(np.sqrt(1 + e) * np.sin(ecc / 2), np.sqrt(1 - e) * np.cos(ecc / 2))
    # ν/2 and E/2 lie in the same half-turn: restore the revolutions E carries.
    turns = np.round((ecc / 2 - half) / np.pi)
    return 2.0 * (half + turns * np.pi)


def mean_from_true_anomaly(nu: ArrayLike, e: float) -> NDArray[np.float64]:
    """Mean anomaly (rad), continuous with ν."""
    nu = np.asarray(nu, dtype=np.float64)
    half = np.arctan2(np.sqrt(1 - e) * np.sin(nu / 2), np.sqrt(1 + e) * np.cos(nu / 2))
    turns = np.round((nu / 2 - half) / np.pi)
    ecc = 2.0 * (half + turns * np.pi)
    return ecc - e * np.sin(ecc)


@dataclass(frozen=True)
class TargetOrbit:
    """The target's Keplerian orbit, as the linear models need it.

    Attributes:
        a_m: Semi-major axis, m.
        e: Eccentricity, 0 ≤ e < 1.
        nu0_rad: True anomaly at the reference epoch t₀ (time 0 of the models), rad.
        mu: Gravitational parameter, m³/s².
    """

    a_m: float
    e: float
    nu0_rad: float = 0.0
    mu: float = MU_EARTH

    def __post_init__(self) -> None:
        if not (0.0 <= self.e < 1.0) or self.a_m <= 0.0:
            msg = (
                f'target orbit: expected a > 0 and 0 ≤ e < 1, found a = {self.a_m} m, e = {self.e}'
            )
            raise ValueError(msg)

    @property
    def mean_motion(self) -> float:
        """Mean motion n = √(μ/a³), rad/s."""
        return float(np.sqrt(self.mu / self.a_m**3))

    @property
    def period_s(self) -> float:
        """Orbital period, s."""
        return 2 * np.pi / self.mean_motion

    @property
    def k2(self) -> float:
        """The YA rate constant k² = n/(1 − e²)^{3/2} = √(μ/p³), rad/s."""
        return self.mean_motion / (1.0 - self.e**2) ** 1.5

    def true_anomaly(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """ν at times t (s from t₀), continuous across revolutions."""
        m0 = mean_from_true_anomaly(self.nu0_rad, self.e)
        m = m0 + self.mean_motion * np.asarray(t_s, dtype=np.float64)
        return true_from_eccentric_anomaly(eccentric_from_mean_anomaly(m, self.e), self.e)

    def time_of_true_anomaly(self, nu: ArrayLike) -> NDArray[np.float64]:
        """Time (s from t₀) at which the target reaches true anomaly ν (continuous ν)."""
        m0 = mean_from_true_anomaly(self.nu0_rad, self.e)
        return (mean_from_true_anomaly(nu, self.e) - m0) / self.mean_motion

    def radius_and_rates(
        self, t_s: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(r m, ν̇ rad/s, ν̈ rad/s²) of the target at times t."""
        nu = self.true_anomaly(t_s)
        rho = 1 + self.e * np.cos(nu)
        p = self.a_m * (1 - self.e**2)
        nudot = self.k2 * rho**2
        nuddot = -2 * self.k2 * rho * self.e * np.sin(nu) * nudot
        return p / rho, nudot, nuddot


def _scaling(orbit: TargetOrbit, nu: NDArray[np.float64]) -> NDArray[np.float64]:
    """T(ν), (K, 6, 6): real LVLH state → scaled [x̃, ỹ, z̃, x̃', ỹ', z̃']."""
    rho = 1 + orbit.e * np.cos(nu)
    es = orbit.e * np.sin(nu)
    t = np.zeros((nu.size, 6, 6))
    for i in range(3):
        t[:, i, i] = rho
        t[:, 3 + i, i] = -es
        t[:, 3 + i, 3 + i] = 1.0 / (orbit.k2 * rho)
    return t


def _fundamental_in_plane(
    e: float, nu: NDArray[np.float64], j: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Φ_sya,ν of (I.1.103), (K, 4, 4), YA order [x̃_V, z̃_R, x̃'_V, z̃'_R]."""
    c, s = np.cos(nu), np.sin(nu)
    rho = 1 + e * c
    c2, s2 = np.cos(2 * nu), np.sin(2 * nu)
    phi = np.zeros((nu.size, 4, 4))
    phi[:, 0, 0] = 1.0
    phi[:, 0, 1] = -(2 + e * c) * c
    phi[:, 0, 2] = (2 + e * c) * s
    phi[:, 0, 3] = 3 * rho**2 * j
    phi[:, 1, 1] = rho * s
    phi[:, 1, 2] = rho * c
    phi[:, 1, 3] = 2 - 3 * e * rho * j * s
    phi[:, 2, 1] = 2 * rho * s
    phi[:, 2, 2] = 2 * rho * c - e
    phi[:, 2, 3] = 3 * (1 - 2 * e * rho * j * s)
    phi[:, 3, 1] = c + e * c2
    phi[:, 3, 2] = -(s + e * s2)
    phi[:, 3, 3] = -3 * e * ((c + e * c2) * j + s / rho)
    return phi


def _fundamental_in_plane_inverse_at_start(e: float, nu0: float) -> NDArray[np.float64]:
    """Φ_sya,ν₀⁻¹ in closed form (Yamanaka & Ankersen 2002), (4, 4)."""
    rho = 1 + e * np.cos(nu0)
    s, c = rho * np.sin(nu0), rho * np.cos(nu0)
    return np.array(
        [
            [1 - e**2, 3 * e * s * (1 / rho + 1 / rho**2), -e * s * (1 + 1 / rho), -e * c + 2],
            [0.0, -3 * s * (1 / rho + e**2 / rho**2), s * (1 + 1 / rho), c - 2 * e],
            [0.0, -3 * (c / rho + e), c * (1 + 1 / rho) + e, -s],
            [0.0, 3 * rho + e**2 - 1, -(rho**2), e * s],
        ]
    ) / (1 - e**2)


#: Positions of the LVLH state [x, y, z, vx, vy, vz] in the YA in-plane order [x, z, x', z'].
_IN_PLANE = np.array([0, 2, 3, 5])
_OUT_OF_PLANE = np.array([1, 4])


def ya_transition_lvlh(
    orbit: TargetOrbit, t_s: ArrayLike, t0_s: float = 0.0
) -> NDArray[np.float64]:
    """Yamanaka–Ankersen transition matrices from t₀ to each t, LVLH real coordinates.

    Args:
        orbit: The target's orbit (its ν₀ at time 0).
        t_s: Final times, s from the orbit's reference epoch, (K,).
        t0_s: Initial time, s.

    Returns:
        Φ(t, t₀), (K, 6, 6): ``state(t) = Φ @ state(t₀)``.
    """
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    nu = orbit.true_anomaly(t)
    nu0 = float(orbit.true_anomaly(t0_s)[()])
    j = orbit.k2 * (t - t0_s)
    scaled = np.zeros((t.size, 6, 6))
    inner = _fundamental_in_plane(orbit.e, nu, j) @ _fundamental_in_plane_inverse_at_start(
        orbit.e, nu0
    )
    scaled[np.ix_(np.arange(t.size), _IN_PLANE, _IN_PLANE)] = inner
    # Out of plane: ỹ'' = −ỹ in ν.
    dnu = nu - nu0
    cy, sy = np.cos(dnu), np.sin(dnu)
    scaled[:, 1, 1], scaled[:, 1, 4] = cy, sy
    scaled[:, 4, 1], scaled[:, 4, 4] = -sy, cy
    t_end = _scaling(orbit, nu)
    t_start = _scaling(orbit, np.array([nu0]))[0]
    return np.linalg.solve(t_end, scaled @ t_start)


def ya_propagate_lvlh(
    orbit: TargetOrbit, x0_lvlh: ArrayLike, t_s: ArrayLike, t0_s: float = 0.0
) -> NDArray[np.float64]:
    """States Φ(t, t₀) x₀ at many epochs without forming the matrices, LVLH real coordinates.

    Args:
        orbit: The target's orbit.
        x0_lvlh: State at t₀, (6,), or one per output epoch, (K, 6).
        t_s: Output times, s, (K,).
        t0_s: The initial time, s.

    Returns:
        (K, 6) states; the same as ``ya_transition_lvlh(orbit, t, t0) @ x0`` (one matrix-free
        pass: the constants of the motion at t₀, then the fundamental solution at each t).
    """
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    x0 = np.broadcast_to(np.asarray(x0_lvlh, dtype=np.float64), (t.size, 6))
    e, k2 = orbit.e, orbit.k2
    nu0 = float(orbit.true_anomaly(t0_s)[()])
    rho0, es0 = 1 + e * np.cos(nu0), e * np.sin(nu0)
    # Scaled state at t₀ (YA in-plane order x, z, x', z') and its constants of motion.
    q0 = np.stack(
        [
            rho0 * x0[:, 0],
            rho0 * x0[:, 2],
            -es0 * x0[:, 0] + x0[:, 3] / (k2 * rho0),
            -es0 * x0[:, 2] + x0[:, 5] / (k2 * rho0),
        ],
        axis=1,
    )
    const = q0 @ _fundamental_in_plane_inverse_at_start(e, nu0).T
    y0, yp0 = rho0 * x0[:, 1], -es0 * x0[:, 1] + x0[:, 4] / (k2 * rho0)
    nu = orbit.true_anomaly(t)
    j = k2 * (t - t0_s)
    c, sn = np.cos(nu), np.sin(nu)
    rho = 1 + e * c
    c2, s2 = np.cos(2 * nu), np.sin(2 * nu)
    k1, kk2, k3, k4 = const.T
    xs = k1 - (2 + e * c) * c * kk2 + (2 + e * c) * sn * k3 + 3 * rho**2 * j * k4
    zs = rho * sn * kk2 + rho * c * k3 + (2 - 3 * e * rho * j * sn) * k4
    xps = 2 * rho * sn * kk2 + (2 * rho * c - e) * k3 + 3 * (1 - 2 * e * rho * j * sn) * k4
    zps = (c + e * c2) * kk2 - (sn + e * s2) * k3 - 3 * e * ((c + e * c2) * j + sn / rho) * k4
    dnu = nu - nu0
    ys = y0 * np.cos(dnu) + yp0 * np.sin(dnu)
    yps = -y0 * np.sin(dnu) + yp0 * np.cos(dnu)
    es = e * sn
    out = np.empty((t.size, 6))
    out[:, 0], out[:, 1], out[:, 2] = xs / rho, ys / rho, zs / rho
    # ẋ = k² ρ (x̃' + e sin ν · x)
    out[:, 3] = k2 * rho * (xps + es * out[:, 0])
    out[:, 4] = k2 * rho * (yps + es * out[:, 1])
    out[:, 5] = k2 * rho * (zps + es * out[:, 2])
    return out


def hcw_transition_lvlh(n: float, t_s: ArrayLike) -> NDArray[np.float64]:
    """Clohessy–Wiltshire (HCW) transition matrices over t seconds, circular orbit, LVLH.

    Equations in LVLH: ẍ = 2n ż, ÿ = −n² y, z̈ = 3n² z − 2n ẋ.
    """
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    s, c = np.sin(n * t), np.cos(n * t)
    phi = np.zeros((t.size, 6, 6))
    # x (V-bar) and z (R-bar)
    phi[:, 0, 0] = 1.0
    phi[:, 0, 2] = 6 * (n * t - s)
    phi[:, 0, 3] = (4 * s - 3 * n * t) / n
    phi[:, 0, 5] = 2 * (1 - c) / n
    phi[:, 2, 2] = 4 - 3 * c
    phi[:, 2, 3] = 2 * (c - 1) / n
    phi[:, 2, 5] = s / n
    phi[:, 3, 2] = 6 * n * (1 - c)
    phi[:, 3, 3] = 4 * c - 3
    phi[:, 3, 5] = 2 * s
    phi[:, 5, 2] = 3 * n * s
    phi[:, 5, 3] = -2 * s
    phi[:, 5, 5] = c
    # y (H-bar)
    phi[:, 1, 1] = c
    phi[:, 1, 4] = s / n
    phi[:, 4, 1] = -n * s
    phi[:, 4, 4] = c
    return phi


def lvlh_axes_gcrf(r_gcrf: NDArray[np.float64], v_gcrf: NDArray[np.float64]) -> NDArray[np.float64]:
    """LVLH axes as rows, (..., 3, 3): row 0 x, row 1 y, row 2 z, in GCRF."""
    h = np.cross(r_gcrf, v_gcrf)
    z = -r_gcrf / np.linalg.norm(r_gcrf, axis=-1, keepdims=True)
    y = -h / np.linalg.norm(h, axis=-1, keepdims=True)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-2)


def lvlh_rate_gcrf(
    r_gcrf: NDArray[np.float64],
    v_gcrf: NDArray[np.float64],
    a_gcrf: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Angular velocity of the target's LVLH frame in GCRF, rad/s, (..., 3).

    h/r² about the orbit normal, plus (with the target's acceleration a) the rotation about the
    radius that an out-of-plane acceleration gives: r (a·ĥ)/|h| along r̂.
    """
    h = np.cross(r_gcrf, v_gcrf)
    r2 = np.sum(r_gcrf * r_gcrf, axis=-1, keepdims=True)
    omega = h / r2
    if a_gcrf is not None:
        hn = np.linalg.norm(h, axis=-1, keepdims=True)
        rn = np.sqrt(r2)
        along = np.sum(a_gcrf * h, axis=-1, keepdims=True) / hn
        omega = omega + (r_gcrf / rn) * rn * along / hn
    return omega


def relative_state_lvlh(
    r_target: ArrayLike,
    v_target: ArrayLike,
    r_chaser: ArrayLike,
    v_chaser: ArrayLike,
    a_target: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Chaser relative to target in the target's LVLH frame, from two GCRF states, (..., 6).

    The relative velocity is the one seen in the rotating frame: R (Δv − ω ∧ Δr).
    """
    rt, vt = np.asarray(r_target, float), np.asarray(v_target, float)
    rc, vc = np.asarray(r_chaser, float), np.asarray(v_chaser, float)
    axes = lvlh_axes_gcrf(rt, vt)
    omega = lvlh_rate_gcrf(rt, vt, None if a_target is None else np.asarray(a_target, float))
    dr, dv = rc - rt, vc - vt
    dv_rot = dv - np.cross(omega, dr)
    return np.concatenate(
        [np.einsum('...ij,...j->...i', axes, dr), np.einsum('...ij,...j->...i', axes, dv_rot)],
        axis=-1,
    )


def chaser_state_gcrf(
    r_target: ArrayLike,
    v_target: ArrayLike,
    state_lvlh: ArrayLike,
    a_target: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The chaser's GCRF position and velocity from the target's state and a relative state."""
    rt, vt = np.asarray(r_target, float), np.asarray(v_target, float)
    s = np.asarray(state_lvlh, float)
    axes = lvlh_axes_gcrf(rt, vt)
    omega = lvlh_rate_gcrf(rt, vt, None if a_target is None else np.asarray(a_target, float))
    dr = np.einsum('...ji,...j->...i', axes, s[..., :3])
    dv = np.einsum('...ji,...j->...i', axes, s[..., 3:]) + np.cross(omega, dr)
    return rt + dr, vt + dv


__all__ = [
    'TargetOrbit',
    'chaser_state_gcrf',
    'eccentric_from_mean_anomaly',
    'hcw_transition_lvlh',
    'lvlh_axes_gcrf',
    'lvlh_from_rsw',
    'lvlh_rate_gcrf',
    'mean_from_true_anomaly',
    'relative_state_lvlh',
    'rsw_from_lvlh',
    'true_from_eccentric_anomaly',
    'ya_propagate_lvlh',
    'ya_transition_lvlh',
]
