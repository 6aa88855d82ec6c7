"""Multiplicative error-state Kalman filter (MEKF) for attitude and gyro bias.

State: the attitude ``body_from_ref`` as a quaternion q (scalar last) and the gyro bias b
(rad/s, body axes). Error state δx = [δθ, δb] with R_true = (I − [δθ]×) R (a small rotation in
body axes) and b_true = b + δb. The covariance lives in a filterpy ``KalmanFilter`` (its
``P``, ``Q``, ``F``; updates in the Joseph form, as filterpy does); the step functions below
are the same equations written for speed, and ``tests/`` checks them against filterpy's.

Propagation over dt with the bias-corrected rate ω = ω_meas − b:
  q ← exp(ω dt) applied in body axes;  Φ = [[exp(−[ω]× dt), −dt (I − ½[ω]× dt)], [0, I]];
  Q = [[σ_g² dt + σ_b² dt³/3, −σ_b² dt²/2], [−σ_b² dt²/2, σ_b² dt]]  (σ_g angle random walk,
  rad/√s; σ_b bias random walk, rad/s/√s).
Vector measurement z (unit, body) of a reference direction r (unit, reference frame):
  h = R r, H = [[h]×, 0], innovation y = z − h, covariance S = H P Hᵀ + σ² I.
Every update is gated on the normalized innovation squared ν = yᵀS⁻¹y against the χ²
quantile of ``gate_probability`` (3 degrees of freedom); rejected measurements are recorded
with their reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from sensors.quaternions import compose_xyzw, rotate_xyzw, xyzw_from_rotvec

REASON_ACCEPTED = 0
REASON_GATED = 1
REASON_DISTURBED = 2


def skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """[v]×, (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_matrix(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Matrix of a scalar-last quaternion (active, as scipy's ``as_matrix``)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class FilterSettings:
    """Noise model and gating.

    Attributes:
        gyro_noise: σ_g, angle random walk, rad/√s.
        bias_walk: σ_b, bias random walk, rad/s/√s.
        initial_attitude_sigma: 1σ of the initial attitude, rad.
        initial_bias_sigma: 1σ of the initial bias, rad/s.
        gate_probability: χ² gate (0.999: a measurement is rejected when its normalized
            innovation is beyond the 99.9 % quantile).
    """

    gyro_noise: float = 1e-3
    bias_walk: float = 1e-5
    initial_attitude_sigma: float = 0.1
    initial_bias_sigma: float = 0.01
    gate_probability: float = 0.999


class ErrorCovariance:
    """The 1σ envelopes of anything holding an [δθ, δb] error covariance ``p`` (N, 6, 6)."""

    p: NDArray[np.float64]

    @property
    def attitude_sigma(self) -> NDArray[np.float64]:
        """1σ of the attitude error about each body axis, rad (N, 3)."""
        return np.sqrt(np.diagonal(self.p, axis1=1, axis2=2)[:, :3])

    @property
    def bias_sigma(self) -> NDArray[np.float64]:
        """1σ of the bias, rad/s (N, 3)."""
        return np.sqrt(np.diagonal(self.p, axis1=1, axis2=2)[:, 3:])


@dataclass
class FilterRecord(ErrorCovariance):
    """What the filter recorded, per step (arrays over N steps).

    Attributes:
        t_ns: Step epochs.
        q: Attitude ``body_from_ref`` after the step's updates, (N, 4).
        bias: Gyro bias, (N, 3) rad/s.
        p: Error covariance after the updates, (N, 6, 6).
        p_pred: Covariance after propagation, before the updates, (N, 6, 6).
        q_pred: Attitude after propagation, (N, 4).
        bias_pred: Bias after propagation, (N, 3).
        phi: Transition of the step, (N, 6, 6).
        innovations: Per sensor: (N, 3) innovations (NaN when no measurement).
        nis: Per sensor: (N,) normalized innovation squared.
        decision: Per sensor: (N,) REASON_* code (−1: no measurement, 0 accepted, 1 rejected
            by the χ² gate, 2 rejected as disturbed).
    """

    t_ns: NDArray[np.int64]
    q: NDArray[np.float64]
    bias: NDArray[np.float64]
    p: NDArray[np.float64]
    p_pred: NDArray[np.float64]
    q_pred: NDArray[np.float64]
    bias_pred: NDArray[np.float64]
    phi: NDArray[np.float64]
    innovations: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    nis: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    decision: dict[str, NDArray[np.int8]] = field(default_factory=dict)

    def streams(self, prefix: str = '/filter') -> dict:
        """The record as ``ingest`` streams, for the report and the console.

        The state with its 3σ envelopes, and per sensor the innovations, their normalized
        squares and the gating decisions.
        """
        from pathlib import Path

        from ingest.stream import Stream, StreamSource

        def source(topic):
            return StreamSource(Path('filter'), 'derived', topic, 'marmotte/FilterRecord', 'none')

        out = {
            f'{prefix}/state': Stream.from_columns(
                f'{prefix}/state',
                self.t_ns,
                {
                    'body_from_ref': self.q,
                    'gyro_bias': self.bias,
                    'attitude_3sigma': 3 * self.attitude_sigma,
                    'bias_3sigma': 3 * self.bias_sigma,
                },
                source(f'{prefix}/state'),
                units={'gyro_bias': 'rad/s', 'attitude_3sigma': 'rad', 'bias_3sigma': 'rad/s'},
                frame='body',
            )
        }
        for name in self.innovations:
            topic = f'{prefix}/innovation/{name}'
            out[topic] = Stream.from_columns(
                topic,
                self.t_ns,
                {
                    'innovation': self.innovations[name],
                    'nis': self.nis[name],
                    'decision': self.decision[name],
                },
                source(topic),
                frame='body',
            )
        return out


@dataclass(frozen=True)
class VectorMeasurements:
    """A vector sensor's readings over the pass.

    Attributes:
        name: Sensor name.
        reference: Reference direction(s) in the reference frame, (3,) or (N, 3), unit.
        body: Measured directions in body axes, (N, 3) (normalized here; NaN rows: no reading).
        sigma: 1σ of each component of the unit vector (≈ angle noise, rad).
        disturbance_threshold: Optional: readings whose norm departs from the median by more
            than this fraction are flagged as disturbed and not used (a magnetometer near
            iron, an accelerometer under linear acceleration).
        heading_only: Let the sensor correct only the rotation about ``vertical`` (a
            magnetometer: its errors then cannot tilt the estimate; the vertical comes from
            the accelerometer).
        vertical: The reference frame's vertical, for ``heading_only``.
    """

    name: str
    reference: NDArray[np.float64]
    body: NDArray[np.float64]
    sigma: float
    disturbance_threshold: float | None = None
    heading_only: bool = False
    vertical: tuple[float, float, float] = (0.0, 0.0, 1.0)


def _propagate(q, b, p, w_meas, dt, s: FilterSettings):
    w = w_meas - b
    # body-frame increment: body_{k+1} = exp(−ω dt) body_k for body_from_ref
    dq = xyzw_from_rotvec(-w * dt)
    q = compose_xyzw(dq, q)
    q = q / np.linalg.norm(q)
    rot = rotation_matrix(dq)  # exp(−[ω]× dt)
    phi = np.eye(6)
    phi[:3, :3] = rot
    phi[:3, 3:] = -dt * (np.eye(3) - 0.5 * dt * skew(w))  # −∫ exp(−[ω]×(dt − s)) ds, 2nd order
    g2, b2 = s.gyro_noise**2, s.bias_walk**2
    qd = np.zeros((6, 6))
    qd[:3, :3] = np.eye(3) * (g2 * dt + b2 * dt**3 / 3)
    qd[:3, 3:] = qd[3:, :3] = -np.eye(3) * (b2 * dt**2 / 2)
    qd[3:, 3:] = np.eye(3) * (b2 * dt)
    p = phi @ p @ phi.T + qd
    return q, b, p, phi


def _update(q, b, p, z, ref, sigma, gate, vertical=None):
    h = rotation_matrix(q) @ ref
    hm = np.zeros((3, 6))
    hm[:, :3] = skew(h)
    if vertical is not None:  # heading only: the rotation about the vertical, in body axes
        v = rotation_matrix(q) @ vertical
        hm[:, :3] = hm[:, :3] @ np.outer(v, v)
    y = z - h
    s_mat = hm @ p @ hm.T + np.eye(3) * sigma**2
    s_inv = np.linalg.inv(s_mat)
    nis = float(y @ s_inv @ y)
    if nis > gate:
        return q, b, p, y, nis, REASON_GATED
    k = p @ hm.T @ s_inv
    dx = k @ y
    ikh = np.eye(6) - k @ hm
    p = ikh @ p @ ikh.T + (k @ k.T) * sigma**2  # Joseph form
    # inject: R ← (I − [δθ]×) R, i.e. q ← exp(−δθ) ⊗ q
    q = compose_xyzw(xyzw_from_rotvec(-dx[:3]), q)
    q = q / np.linalg.norm(q)
    return q, b + dx[3:], p, y, nis, REASON_ACCEPTED


def run_mekf(
    t_ns: NDArray[np.int64],
    gyro_body: NDArray[np.float64],
    measurements: list[VectorMeasurements],
    q0_xyzw: NDArray[np.float64],
    *,
    settings: FilterSettings | None = None,
    bias0: NDArray[np.float64] | None = None,
    bias_kick: NDArray[np.float64] | None = None,
    backend: str = 'compiled',
) -> FilterRecord:
    """Run the MEKF over a pass sampled at the gyro's epochs.

    Args:
        t_ns: Epochs, int64 ns, increasing (the gyro's; measurements are given at the same
            epochs, NaN rows where a sensor has no reading).
        gyro_body: Gyro rates, rad/s (N, 3); the rate of step k is applied over [t_k, t_{k+1}).
        measurements: Vector sensors.
        q0_xyzw: Initial ``body_from_ref``.
        settings: Noise model and gating.
        bias0: Initial bias (zero by default).
        bias_kick: Optional (N,) variance, (rad/s)², added to each bias axis when propagating
            into step k: a known or detected bias step re-opens the bias covariance there,
            so the filter follows the step instead of rejecting what shows it.
        backend: ``compiled`` (the numba loop of ``mekf_kernel``) or ``numpy`` (the step
            functions of this module, one Python call per step: the reference).

    Returns:
        The record of every step.
    """
    s = settings or FilterSettings()
    n = len(t_ns)
    gate = float(chi2.ppf(s.gate_probability, 3))
    q = np.asarray(q0_xyzw, float) / np.linalg.norm(q0_xyzw)
    b = np.zeros(3) if bias0 is None else np.asarray(bias0, float).copy()
    p = np.diag([s.initial_attitude_sigma**2] * 3 + [s.initial_bias_sigma**2] * 3)
    rec = FilterRecord(
        np.asarray(t_ns, np.int64),
        np.empty((n, 4)),
        np.empty((n, 3)),
        np.empty((n, 6, 6)),
        np.empty((n, 6, 6)),
        np.empty((n, 4)),
        np.empty((n, 3)),
        np.empty((n, 6, 6)),
    )
    prepared = []
    for m in measurements:
        body = np.asarray(m.body, float)
        norm = np.linalg.norm(body, axis=1)
        unit = body / norm[:, None]
        disturbed = np.zeros(n, dtype=bool)
        if m.disturbance_threshold is not None:
            med = np.nanmedian(norm)
            disturbed = np.abs(norm / med - 1) > m.disturbance_threshold
        ref = np.broadcast_to(np.asarray(m.reference, float), (n, 3))
        ref = ref / np.linalg.norm(ref, axis=1, keepdims=True)
        prepared.append((m, unit, disturbed, ref))
        rec.innovations[m.name] = np.full((n, 3), np.nan)
        rec.nis[m.name] = np.full(n, np.nan)
        rec.decision[m.name] = np.full(n, -1, dtype=np.int8)
    dts = np.diff(np.asarray(t_ns, np.int64)) * 1e-9
    kick = np.zeros(n) if bias_kick is None else np.ascontiguousarray(bias_kick, dtype=np.float64)
    if backend == 'compiled':
        from reconstruct.mekf_kernel import mekf_loop

        units = np.stack([u for _, u, _, _ in prepared]) if prepared else np.zeros((0, n, 3))
        refs = (
            np.ascontiguousarray(np.stack([r for _, _, _, r in prepared]))
            if prepared
            else np.zeros((0, n, 3))
        )
        usable = np.full((len(prepared), n), -1, dtype=np.int8)
        for i, (_, u, dist, _) in enumerate(prepared):
            usable[i, np.isfinite(u[:, 0])] = 0
            usable[i, np.isfinite(u[:, 0]) & dist] = 2
        sig = np.array([m.sigma for m, _, _, _ in prepared], dtype=np.float64)
        heading = np.array([m.heading_only for m, _, _, _ in prepared], dtype=np.bool_)
        vertical = np.asarray(
            prepared[0][0].vertical if prepared else (0.0, 0.0, 1.0), dtype=np.float64
        )
        out = mekf_loop(
            dts, np.ascontiguousarray(gyro_body, dtype=np.float64), np.ascontiguousarray(units),
            refs, usable, sig, heading, vertical, gate, s.gyro_noise**2, s.bias_walk**2, q, b, p,
            kick,
        )  # fmt: skip
        rec.q, rec.bias, rec.p, rec.q_pred, rec.bias_pred, rec.p_pred, rec.phi = out[:7]
        for i, (m, _, _, _) in enumerate(prepared):
            rec.innovations[m.name], rec.nis[m.name], rec.decision[m.name] = (
                out[7][i],
                out[8][i],
                out[9][i],
            )
        return rec
    if backend != 'numpy':
        msg = f'run_mekf: expected backend compiled or numpy, found {backend!r}'
        raise ValueError(msg)
    phi = np.eye(6)
    for k in range(n):
        if k > 0:
            q, b, p, phi = _propagate(q, b, p, gyro_body[k - 1], dts[k - 1], s)
            p[3:, 3:] += np.eye(3) * kick[k]
        rec.q_pred[k], rec.bias_pred[k], rec.p_pred[k], rec.phi[k] = q, b, p, phi
        for m, unit, disturbed, ref in prepared:
            z = unit[k]
            if not np.isfinite(z[0]):
                continue
            if disturbed[k]:
                rec.decision[m.name][k] = REASON_DISTURBED
                continue
            vert = np.asarray(m.vertical, float) if m.heading_only else None
            q, b, p, y, nis, reason = _update(q, b, p, z, ref[k], m.sigma, gate, vert)
            rec.innovations[m.name][k] = y
            rec.nis[m.name][k] = nis
            rec.decision[m.name][k] = reason
        rec.q[k], rec.bias[k], rec.p[k] = q, b, p
    return rec


def predicted_vectors(
    q_xyzw: NDArray[np.float64], reference: NDArray[np.float64]
) -> NDArray[np.float64]:
    """R(q) r for many epochs (body_from_ref)."""
    return rotate_xyzw(q_xyzw, np.broadcast_to(reference, (len(q_xyzw), 3)))


__all__ = [
    'REASON_ACCEPTED',
    'REASON_DISTURBED',
    'REASON_GATED',
    'ErrorCovariance',
    'FilterRecord',
    'FilterSettings',
    'VectorMeasurements',
    'predicted_vectors',
    'rotation_matrix',
    'run_mekf',
    'skew',
]
