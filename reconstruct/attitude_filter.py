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
Measurements (``reconstruct.filter_measurements``): unit vectors, measured quaternions with a
full covariance (star trackers, three-setpoint solutions), and dihedral angle pairs (two-axis
sun sensors, Earth sensors). Every update is gated on the normalized innovation squared
ν = yᵀS⁻¹y against the χ² quantile of ``gate_probability`` (as many degrees of freedom as the
measurement has components); rejected measurements are recorded with their reason.

Re-initialization (``reinit_after_s``): when no measurement has been accepted for that long,
after a gap in every sensor or because every reading was rejected (the filter diverged, its
covariance no longer covering its error), the filter recovers at the first epoch k with a
deterministic solution: a measured quaternion, or the SVD solution of Wahba's problem for two
or more directions with Shuster's covariance. It filters the gap again from the last epoch j
with an accepted reading, adding over the gap, as random walks, a bias variance of
``initial_bias_sigma``² (an unmodelled bias change, at an unknown time, is a common cause) and
the attitude variance that makes the jump from its prediction to the solution a typical 3-D
error (``deterministic_attitude.recovery_variance``); epoch k's readings are then ordinary
measurements. The gap's covariance is thus honest about what went unseen, and the smoother
can cross it. Should epoch k's readings still be rejected, the state restarts there from the
solution (its readings recorded as ``REASON_REINIT``).

Lock-out (``lockout_s``, on by default): the other sensors may still be accepted while the
most precise one is rejected reading after reading (a gyro bias step, a drift across a long
outage of the tracker, a misaligned sun sensor pulling the attitude away). The χ² gate
would then keep the filter off its best sensor for good. When that sensor's readings have
all been rejected for ``lockout_s`` (at least ``LOCKOUT_READINGS`` of them), the filter
tests the hypothesis that it drifted: the stretch since that sensor's last accepted
reading is filtered again exactly as for a re-initialization (bias and attitude noise
opened over it), so the sensor's reading at the end decides; if it is still rejected the
state restarts from it. Each is recorded in ``FilterRecord.lockouts`` with the drift it
corrected.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.special import chdtri  # χ² quantiles without importing scipy.stats (0.5 s)

from reconstruct.deterministic_attitude import (
    MIN_DIRECTION_SINE,
    deterministic_attitude,
    first_deterministic_attitude,
    recovery_variance,
    solvable_epochs,
)
from reconstruct.filter_lockout import (
    REASON_ACCEPTED,
    REASON_GATED,
    first_lockout,
    most_precise_sensor,
)
from reconstruct.filter_measurements import (
    DihedralPairMeasurements,
    Measurement,
    QuaternionMeasurements,
    VectorMeasurements,
    model,
    pack,
    rotation_matrix,
    skew,
    vector_model,
)
from reconstruct.gyro_calibration import GyroParameters
from sensors.quaternions import compose_xyzw, rotate_xyzw, rotvec_from_xyzw, xyzw_from_rotvec

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])

REASON_DISTURBED = 2
REASON_REINIT = 3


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
        reinit_after_s: Re-initialize from a deterministic solution when no measurement has
            been accepted for this long, s (None: never; see the module).
        scale_factor: Also estimate the gyro's three scale-factor errors
            (``reconstruct.gyro_calibration``).
        misalignment: Also estimate its six misalignments.
        initial_scale_sigma: 1σ of the initial scale-factor errors (dimensionless).
        initial_misalignment_sigma: 1σ of the initial misalignments, rad.
        lockout_s: When the most precise sensor (the quaternion sensor of smallest
            covariance) has had every reading rejected for this long, at least
            ``LOCKOUT_READINGS`` of them, test the hypothesis that the filter drifted (see
            the module; None: never).
        estimate_misalignment: For a replay: filter and smooth the pass a second time with
            each vector sensor's estimated misalignment taken out of its readings
            (``replay.analysis.sensor_alignment``; the gyro's own are ``misalignment``).
    """

    gyro_noise: float = 1e-3
    bias_walk: float = 1e-5
    initial_attitude_sigma: float = 0.1
    initial_bias_sigma: float = 0.01
    gate_probability: float = 0.999
    reinit_after_s: float | None = None
    scale_factor: bool = False
    misalignment: bool = False
    initial_scale_sigma: float = 1e-3
    initial_misalignment_sigma: float = 1e-3
    lockout_s: float | None = 30.0
    estimate_misalignment: bool = False

    @property
    def gyro_parameters(self) -> GyroParameters:
        """The layout of the estimated gyro parameters."""
        return GyroParameters(self.scale_factor, self.misalignment)

    def initial_covariance(self) -> NDArray[np.float64]:
        """The error covariance the filter starts from, (nx, nx)."""
        sig = [self.initial_attitude_sigma] * 3 + [self.initial_bias_sigma] * 3
        sig += [self.initial_scale_sigma] * self.gyro_parameters.n_scale
        sig += [self.initial_misalignment_sigma] * (6 if self.misalignment else 0)
        return np.diag(np.square(sig))


class ErrorCovariance:
    """The 1σ envelopes of anything holding an [δθ, δb, δs, δm] error covariance ``p``.

    ``p`` is (N, nx, nx): nx = 6 for attitude and bias, more with gyro calibration.
    """

    p: NDArray[np.float64]

    @property
    def attitude_sigma(self) -> NDArray[np.float64]:
        """1σ of the attitude error about each body axis, rad (N, 3)."""
        return np.sqrt(np.diagonal(self.p, axis1=1, axis2=2)[:, :3])

    @property
    def bias_sigma(self) -> NDArray[np.float64]:
        """1σ of the bias, rad/s (N, 3)."""
        return np.sqrt(np.diagonal(self.p, axis1=1, axis2=2)[:, 3:6])

    @property
    def calibration_sigma(self) -> NDArray[np.float64]:
        """1σ of the scale factors and misalignments when estimated, (N, nx − 6)."""
        return np.sqrt(np.diagonal(self.p, axis1=1, axis2=2)[:, 6:])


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
        innovations: Per sensor: (N, 3) innovations (NaN when no measurement; a dihedral
            pair's two angles in the first two components, the third 0).
        nis: Per sensor: (N,) normalized innovation squared.
        decision: Per sensor: (N,) REASON_* code (−1: no measurement, 0 accepted, 1 rejected
            by the χ² gate, 2 rejected as disturbed, 3 used to re-initialize).
        reinitialized: Epoch indices where the filter re-initialized.
        lockouts: Each lock-out it recovered from: ``epoch`` (index), ``since`` (the index
            of the sensor's last accepted reading), ``sensor``, ``rejected_for_s``,
            ``drift_rad`` (its predicted attitude against the sensor's solution).
        calibration: Scale factors then misalignments, when estimated (N, nx − 6).
        calibration_pred: The same after propagation.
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
    reinitialized: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    lockouts: list[dict] = field(default_factory=list)
    calibration: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    calibration_pred: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))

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


def _propagate(q, c, p, w_meas, dt, s: FilterSettings):
    """One step of the gyro: the attitude turned, its transition and covariance.

    ``c`` holds the gyro parameters (``reconstruct.gyro_calibration``, its length says which).
    """
    layout = GyroParameters.from_size(len(c))
    w = layout.correct(c, w_meas)
    # body-frame increment: body_{k+1} = exp(−ω dt) body_k for body_from_ref
    dq = xyzw_from_rotvec(-w * dt)
    q = compose_xyzw(dq, q)
    q = q / np.linalg.norm(q)
    nx = 3 + len(c)
    phi = np.eye(nx)
    phi[:3, :3] = rotation_matrix(dq)  # exp(−[ω]× dt)
    # −∫ exp(−[ω]×(dt − s)) ds (2nd order) times the rate error's Jacobian in δb, δs, δm
    phi[:3, 3:] = -dt * (np.eye(3) - 0.5 * dt * skew(w)) @ layout.rate_jacobian(c, w)
    g2, b2 = s.gyro_noise**2, s.bias_walk**2
    qd = np.zeros((nx, nx))
    qd[:3, :3] = np.eye(3) * (g2 * dt + b2 * dt**3 / 3)
    qd[:3, 3:6] = qd[3:6, :3] = -np.eye(3) * (b2 * dt**2 / 2)
    qd[3:6, 3:6] = np.eye(3) * (b2 * dt)
    p = phi @ p @ phi.T + qd
    return q, c, p, phi


def _apply(q, b, p, y, hm, rm, gate):
    """Gate, then the Kalman update in the Joseph form and the injection of δx into q, c."""
    if hm.shape[1] < len(p):  # the models give H for [δθ, δb]; the rest is zero
        hm = np.hstack([hm, np.zeros((len(hm), len(p) - hm.shape[1]))])
    s_mat = hm @ p @ hm.T + rm
    s_inv = np.linalg.inv(s_mat)
    nis = float(y @ s_inv @ y)
    if nis > gate:
        return q, b, p, nis, REASON_GATED
    k = p @ hm.T @ s_inv
    dx = k @ y
    ikh = np.eye(len(p)) - k @ hm
    p = ikh @ p @ ikh.T + k @ rm @ k.T  # Joseph form
    # inject: R ← (I − [δθ]×) R, i.e. q ← exp(−δθ) ⊗ q
    q = compose_xyzw(xyzw_from_rotvec(-dx[:3]), q)
    q = q / np.linalg.norm(q)
    return q, b + dx[3:], p, nis, REASON_ACCEPTED


def _update(q, b, p, z, ref, sigma, gate, vertical=None):
    """One unit-vector update (``filter_measurements.vector_model``)."""
    y, hm = vector_model(q, ref, z, vertical)
    q, b, p, nis, reason = _apply(q, b, p, y, hm, np.eye(3) * sigma**2, gate)
    return q, b, p, y, nis, reason


def _segment_numpy(k0, k_end, t_ns, dts, gyro, packed, gates, s, bias_kick, attitude_kick,
                   solvable, reinit_after_ns, t_last_ns, n_scale, q, b, p, out):  # fmt: skip
    """``mekf_kernel.mekf_segment`` in numpy, one Python call per step: the reference."""
    q_out, b_out, p_out, qp_out, bp_out, pp_out, phi_out, innov, nis_out, decision = out
    phi = np.eye(len(p))
    for k in range(k0, k_end):
        if k > 0:
            q, b, p, phi = _propagate(q, b, p, gyro[k - 1], dts[k - 1], s)
            p[3:6, 3:6] += np.eye(3) * bias_kick[k]
            p[:3, :3] += np.eye(3) * attitude_kick[k]
        qp_out[k], bp_out[k], pp_out[k], phi_out[k] = q, b, p, phi
        if reinit_after_ns > 0 and solvable[k] and t_ns[k] - t_last_ns > reinit_after_ns:
            return k, t_last_ns
        for i in range(len(packed.kind)):
            if packed.usable[i, k] < 0:
                continue
            if packed.usable[i, k] == 2:
                decision[i, k] = REASON_DISTURBED
                continue
            y, hm, rm = model(packed, i, k, q)
            m = len(y)
            q, b, p, nis, reason = _apply(q, b, p, y, hm, rm, gates[m - 1])
            innov[i, k] = 0.0
            innov[i, k, :m] = y
            nis_out[i, k] = nis
            decision[i, k] = reason
            if reason == REASON_ACCEPTED:
                t_last_ns = t_ns[k]
        q_out[k], b_out[k], p_out[k] = q, b, p
    return k_end, t_last_ns


def _reset(out, k: int, solution, s: FilterSettings) -> None:
    """Restart epoch k's state from a deterministic solution (the fall-back of a recovery)."""
    q_out, b_out, p_out, _, bp_out, pp_out = out[:6]
    q, p_att, _ = solution
    p = pp_out[k].copy()
    p[:3, :3] = p_att
    p[:3, 3:] = p[3:, :3] = 0.0
    p[3:6, 3:6] = np.maximum(p[3:6, 3:6], np.eye(3) * s.initial_bias_sigma**2)
    q_out[k], b_out[k], p_out[k] = q, bp_out[k], p


def run_mekf(
    t_ns: NDArray[np.int64],
    gyro_body: NDArray[np.float64],
    measurements: list[Measurement],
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
        measurements: Vector, quaternion and dihedral-pair sensors
            (``reconstruct.filter_measurements``); at each epoch the quaternions update
            first, then the angle pairs, then the vectors (in the given order within a kind).
        q0_xyzw: Initial ``body_from_ref``.
        settings: Noise model, gating and re-initialization.
        bias0: Initial bias (zero by default).
        bias_kick: Optional (N,) variance, (rad/s)², added to each bias axis when propagating
            into step k: a known or detected bias step re-opens the bias covariance there,
            so the filter follows the step instead of rejecting what shows it.
        backend: ``compiled`` (the numba loop of ``mekf_kernel``) or ``numpy`` (the step
            functions of this module, one Python call per step: the reference).

    Returns:
        The record of every step.
    """
    if backend not in ('compiled', 'numpy'):
        msg = f'run_mekf: expected backend compiled or numpy, found {backend!r}'
        raise ValueError(msg)
    s = settings or FilterSettings()
    t_ns = np.asarray(t_ns, np.int64)
    n = len(t_ns)
    # the most precise first at each epoch (quaternions, then angle pairs, then vectors): a
    # large correction then comes from the measurement whose model is linear in it
    rank = {QuaternionMeasurements: 0, DihedralPairMeasurements: 1}
    measurements = sorted(measurements, key=lambda m: rank.get(type(m), 2))
    packed = pack(measurements, n)
    ns = len(measurements)
    gates = np.asarray(chdtri([1, 2, 3], 1.0 - s.gate_probability), dtype=np.float64)  # χ² ppf
    q = np.asarray(q0_xyzw, float) / np.linalg.norm(q0_xyzw)
    layout = s.gyro_parameters
    b = np.zeros(layout.size)
    if bias0 is not None:
        b[:3] = bias0
    p = s.initial_covariance()
    nx = len(p)
    out = (
        np.empty((n, 4)), np.empty((n, layout.size)), np.empty((n, nx, nx)), np.empty((n, 4)),
        np.empty((n, layout.size)), np.empty((n, nx, nx)), np.empty((n, nx, nx)),
        np.full((ns, n, 3), np.nan), np.full((ns, n), np.nan), np.full((ns, n), -1, np.int8),
    )  # fmt: skip
    dts = np.diff(t_ns) * 1e-9
    gyro = np.ascontiguousarray(gyro_body, dtype=np.float64)
    kick = np.zeros(n) if bias_kick is None else np.array(bias_kick, dtype=np.float64)
    att_kick = np.zeros(n)
    reinit_ns = 0 if s.reinit_after_s is None else max(1, round(s.reinit_after_s * 1e9))
    solvable = solvable_epochs(packed) if reinit_ns else np.zeros(n, dtype=np.bool_)
    if backend == 'compiled':
        from reconstruct.mekf_kernel import mekf_segment

        def segment(k0, k_end, t_last, q, b, p):
            return mekf_segment(
                k0, k_end, t_ns, dts, gyro, packed.kind, packed.z, packed.reference,
                packed.covariance, packed.planes, packed.usable, packed.heading_only,
                packed.vertical, gates, s.gyro_noise**2, s.bias_walk**2, kick, att_kick, solvable,
                reinit_ns, t_last, layout.n_scale, q, b, p, out,
            )  # fmt: skip
    else:

        def segment(k0, k_end, t_last, q, b, p):
            return _segment_numpy(
                k0, k_end, t_ns, dts, gyro, packed, gates, s, kick, att_kick, solvable,
                reinit_ns, t_last, layout.n_scale, q, b, p, out,
            )  # fmt: skip

    q_out, b_out, p_out, qp_out, bp_out, pp_out = out[:6]
    decision = out[9]

    def state(k):
        return q_out[k].copy(), b_out[k].copy(), p_out[k].copy()

    reinitialized: list[int] = []
    lockouts: list[dict] = []
    precise = most_precise_sensor(measurements)
    lock_ns = 0 if s.lockout_s is None or precise is None else max(1, round(s.lockout_s * 1e9))
    scan_from = 0  # lock-outs are looked for after the last one recovered from
    k0, k_end, t_last = 0, n, int(t_ns[0]) if n else 0
    recovering = -1  # the epoch whose gap is being filtered again, with more noise
    while k0 < n:
        stop, t_last = segment(k0, k_end, t_last, q, b, p)
        if stop == recovering:
            # the gap filtered again: its end's readings must now pass, or the state resets
            used = deterministic_attitude(measurements, packed, stop - 1)
            if used is not None and not np.any(decision[used[2], stop - 1] == REASON_ACCEPTED):
                _reset(out, stop - 1, used, s)
                decision[used[2], stop - 1] = REASON_REINIT
                t_last = int(t_ns[stop - 1])
            recovering, k_end = -1, n
            k0, (q, b, p) = stop, state(stop - 1)
            continue
        lock = None
        if stop >= n:
            lock = first_lockout(decision[precise], t_ns, scan_from, lock_ns) if lock_ns else None
            if lock is None:
                break
            stop, j = lock
            scan_from = stop + 1
            solution = deterministic_attitude(measurements, packed, stop)
            if solution is None:
                k0 = n
                continue
        else:
            solution = deterministic_attitude(measurements, packed, stop)
            solvable[stop] = False  # its readings are measurements again, whatever follows
            if solution is None:  # parallel directions after all: run this epoch as usual
                k0, (q, b, p) = stop, state(stop - 1)
                continue
            j = max(0, int(np.searchsorted(t_ns, t_last, side='right')) - 1)
        # Recover: filter the gap again from the last accepted epoch j, with the bias
        # covariance re-opened there and the attitude noise the jump to the solution asks.
        gap_s = (t_ns[stop] - t_ns[j]) * 1e-9
        jump = -rotvec_from_xyzw(compose_xyzw(solution[0], qp_out[stop] * _CONJ))
        # the bias may have changed anywhere in the gap: a random walk of initial_bias_sigma
        # over it (one kick at its start would make the jump a precise, wrong bias reading)
        spread = dts[j:stop] / gap_s
        kick[j + 1 : stop + 1] += s.initial_bias_sigma**2 * spread
        base = pp_out[stop, :3, :3] + np.eye(3) * (s.initial_bias_sigma * gap_s) ** 2 / 3.0
        extra = recovery_variance(jump, base + solution[1])
        att_kick[j + 1 : stop + 1] += extra * spread
        if lock is None:
            reinitialized.append(stop)
        else:
            lockouts.append({
                'epoch': stop, 'since': j, 'sensor': measurements[precise].name,
                'rejected_for_s': float(gap_s), 'drift_rad': float(np.linalg.norm(jump)),
            })  # fmt: skip
        recovering, k_end = stop + 1, stop + 1
        k0, t_last = j + 1, int(t_ns[j])
        q, b, p = state(j)
    q_pred, phi = out[3], out[6]
    rec = FilterRecord(t_ns, q_out, b_out[:, :3], p_out, pp_out, q_pred, bp_out[:, :3], phi)
    rec.calibration, rec.calibration_pred = b_out[:, 3:], bp_out[:, 3:]
    rec.reinitialized = np.asarray(reinitialized, dtype=np.int64)
    rec.lockouts = lockouts
    for i, m in enumerate(measurements):
        rec.innovations[m.name] = out[7][i]
        rec.nis[m.name] = out[8][i]
        rec.decision[m.name] = out[9][i]
    return rec


def predicted_vectors(
    q_xyzw: NDArray[np.float64], reference: NDArray[np.float64]
) -> NDArray[np.float64]:
    """R(q) r for many epochs (body_from_ref)."""
    return rotate_xyzw(q_xyzw, np.broadcast_to(reference, (len(q_xyzw), 3)))


__all__ = [
    'MIN_DIRECTION_SINE',
    'REASON_ACCEPTED',
    'REASON_DISTURBED',
    'REASON_GATED',
    'REASON_REINIT',
    'DihedralPairMeasurements',
    'ErrorCovariance',
    'FilterRecord',
    'FilterSettings',
    'Measurement',
    'QuaternionMeasurements',
    'VectorMeasurements',
    'deterministic_attitude',
    'first_deterministic_attitude',
    'predicted_vectors',
    'recovery_variance',
    'rotation_matrix',
    'run_mekf',
    'skew',
    'solvable_epochs',
]
