"""Which way a recorded quaternion reads: scalar first or last, body_from_gcrf or gcrf_from_body.

A log's attitude stream (a star tracker, an onboard estimate, a truth) carries four numbers;
what they mean is a convention of whoever wrote it. ROS reads a ``QuaternionStamped`` with
``header.frame_id = "gcrf"`` as the body's orientation in GCRF (``gcrf_from_body``); MARMOTTES
and CCSDS write the transform the other way; arrays put the scalar first or last. The gyro
says which: under the right reading, the quaternion's increments over a baseline τ equal the
gyro-integrated ones but for the gyro's (constant) bias,

    d_k = rotvec(ΔR_k · ΔG_k⁻¹) / τ_k ≈ −b,    ΔR_k = R(t_b) R(t_a)⁻¹,  ΔG_k = ∏ exp(−[ω]dt),

with R = ``body_from_gcrf`` under the reading and ΔG the body-frame rotation the gyro's rates
(held from each sample to the next) integrate to. Under a wrong reading d_k follows the
attitude (a conjugated quaternion gives −Rᵀω − ω, a reordered one an unrelated rotation), so
its scatter about its median is of the order of the rate itself. The scatter (a robust RMS,
1.4826 × the median absolute deviation per axis) of each reading is the evidence; a reading
is decided when it fits (scatter ≤ 0.2 × the RMS rate + 1e-4 rad/s) and every other reading
scatters at least ``DECISIVE_RATIO`` times more. Where the attitude hardly changes over the
stream, every reading fits and none is decided: the caller is told so instead of a guess.

Frames: quaternions scalar-last (x, y, z, w) once read; rates in body axes, rad/s.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

DIRECTIONS = ('body_from_gcrf', 'gcrf_from_body')
SCALARS = ('last', 'first')
DECISIVE_RATIO = 3.0
BASELINE_S = 10.0
MIN_BASELINES = 8


@dataclass(frozen=True)
class ReadingEvidence:
    """One reading of a quaternion stream and how well the gyro agrees with it.

    Attributes:
        scalar: ``"first"`` or ``"last"``: where the stream puts the quaternion's scalar.
        direction: ``"body_from_gcrf"`` or ``"gcrf_from_body"``: what the quaternion rotates.
        scatter_rad_s: Robust RMS of the gyro-against-quaternion rate difference about its
            median (the bias), rad/s.
        bias_rad_s: The gyro bias this reading implies: the norm of that median, rad/s.
    """

    scalar: str
    direction: str
    scatter_rad_s: float
    bias_rad_s: float


@dataclass(frozen=True)
class ConventionDecision:
    """What ``detect_convention`` found.

    Attributes:
        scalar, direction: The decided reading (``None`` when undecided).
        decided: Whether the data decide between the readings tried.
        fits: Whether any reading agrees with the gyro at all.
        reason: One sentence on the decision, with its numbers.
        evidence: Every reading tried, best first.
        baselines: How many quaternion increments were compared.
        rms_rate_rad_s: RMS gyro rate over the compared span.
    """

    scalar: str | None
    direction: str | None
    decided: bool
    fits: bool
    reason: str
    evidence: tuple[ReadingEvidence, ...]
    baselines: int
    rms_rate_rad_s: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready, for ``summary.json`` and the log."""
        out = asdict(self)
        out['evidence'] = [asdict(e) for e in self.evidence]
        return out


def body_from_gcrf_xyzw(
    values: NDArray[np.float64], scalar: str, direction: str
) -> NDArray[np.float64]:
    """Rows of four numbers read as declared → unit ``body_from_gcrf`` quaternions (x, y, z, w).

    Rows that are not finite or have no length stay NaN.
    """
    if scalar not in SCALARS or direction not in DIRECTIONS:
        msg = f'quaternion convention: expected scalar in {SCALARS} and direction in {DIRECTIONS}, found {scalar!r}, {direction!r}'
        raise ValueError(msg)
    q = np.array(values[:, :4], dtype=np.float64)
    if scalar == 'first':
        q = q[:, [1, 2, 3, 0]]
    if direction == 'gcrf_from_body':
        q[:, :3] *= -1.0  # the inverse rotation: conjugate
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    with np.errstate(invalid='ignore', divide='ignore'):
        q = q / norm
    q[~np.isfinite(norm[:, 0]) | (norm[:, 0] == 0)] = np.nan
    return q


def _quat_mul(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hamilton products a ⊗ b of scalar-last quaternions (rotation a after b), row-wise."""
    ax, ay, az, aw = a.T
    bx, by, bz, bw = b.T
    return np.column_stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])  # fmt: skip


def _step_quaternions(w: NDArray[np.float64], dt: NDArray[np.float64]) -> NDArray[np.float64]:
    """exp(−[ω]dt) as scalar-last quaternions: one body_from_gcrf propagation step each."""
    return Rotation.from_rotvec(-w * dt[:, None]).as_quat()


def gyro_attitude(
    t_gyro_ns: NDArray[np.int64], w_body: NDArray[np.float64], t_ns: NDArray[np.int64]
) -> Rotation:
    """G(t): the body rotation the gyro integrates to from its first epoch, at epochs ``t_ns``.

    ``G(t) · body_from_gcrf(t₀) = body_from_gcrf(t)`` for a perfect gyro whose rate is held
    from each sample to the next. The running product is a parallel prefix scan (log₂ N
    vectorized passes) rather than a Python loop over samples.
    """
    dt = np.diff(t_gyro_ns) * 1e-9
    steps = _step_quaternions(w_body[:-1], dt)
    prefix = steps.copy()  # prefix[i] = E_i ⊗ … ⊗ E_0
    shift = 1
    while shift < len(prefix):
        prefix[shift:] = _quat_mul(prefix[shift:], prefix[:-shift])
        shift *= 2
    cumulative = np.vstack([[0.0, 0.0, 0.0, 1.0], prefix])  # at each gyro epoch
    j = np.clip(np.searchsorted(t_gyro_ns, t_ns, side='right') - 1, 0, len(t_gyro_ns) - 1)
    rest = _step_quaternions(w_body[j], (t_ns - t_gyro_ns[j]) * 1e-9)
    return Rotation.from_quat(_quat_mul(rest, cumulative[j]))


def _baseline_pairs(t_ns: NDArray[np.int64], baseline_s: float) -> NDArray[np.int64]:
    """Indices of epochs about ``baseline_s`` apart (the first at or after each grid step)."""
    grid = np.arange(t_ns[0], t_ns[-1], round(baseline_s * 1e9))
    idx = np.unique(np.searchsorted(t_ns, grid))
    return idx[idx < t_ns.size]


def _spans_a_gyro_gap(t_gyro_ns: NDArray[np.int64], ts: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Which intervals [ts[k], ts[k+1]] hold a gyro gap over 5 × its median step."""
    dt = np.diff(t_gyro_ns)
    gap = dt > 5 * np.median(dt)
    gap_start, gap_length = t_gyro_ns[:-1][gap], dt[gap]
    if gap_start.size == 0:
        return np.zeros(ts.size - 1, dtype=bool)
    # a gap starting inside the interval, or one it starts in
    first = np.searchsorted(gap_start, ts[:-1], side='left')
    last = np.searchsorted(gap_start, ts[1:], side='left')
    inside = last > first
    k = np.clip(first - 1, 0, gap_start.size - 1)
    ends = gap_start[k] + gap_length[k]
    before = (first > 0) & (ends > ts[:-1])
    return inside | before


def fit_bound(rms_rate_rad_s: float) -> float:
    """The largest scatter, rad/s, of a reading that fits the gyro: 0.2 × RMS rate + 1e-4."""
    return 0.2 * rms_rate_rad_s + 1e-4


def _scatter(d: NDArray[np.float64]) -> float:
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    return float(np.sqrt(np.sum((1.4826 * mad) ** 2)))


def detect_convention(
    t_gyro_ns: NDArray[np.int64],
    w_body: NDArray[np.float64],
    t_q_ns: NDArray[np.int64],
    values: NDArray[np.float64],
    *,
    scalars: tuple[str, ...] = SCALARS,
    directions: tuple[str, ...] = DIRECTIONS,
    baseline_s: float = BASELINE_S,
    body_from_sensor: Rotation | None = None,
) -> ConventionDecision:
    """The reading of a quaternion stream its gyro agrees with (see the module docstring).

    Args:
        t_gyro_ns: The gyro's epochs, sorted, int64 ns (N,).
        w_body: The gyro's body rates, rad/s (N, 3).
        t_q_ns: The quaternion stream's epochs, sorted, int64 ns (M,).
        values: Its four numbers per row (M, ≥4), in the order recorded.
        scalars: The scalar positions to try (a declared one narrows them).
        directions: The directions to try.
        baseline_s: Increments are compared over about this span (shorter for short streams).
        body_from_sensor: The quaternions are a sensor frame's (a star tracker's ``st_link``):
            each reading gives ``sensor_from_gcrf``, turned into the body's by this mounting.

    Returns:
        The decision with every reading's evidence.
    """
    inside = (t_q_ns >= t_gyro_ns[0]) & (t_q_ns <= t_gyro_ns[-1])
    inside &= np.all(np.isfinite(values[:, :4]), axis=1)
    inside &= np.linalg.norm(np.nan_to_num(values[:, :4]), axis=1) > 0
    t, v = t_q_ns[inside], values[inside]
    readings = [(s, d) for s in scalars for d in directions]
    span_s = (t[-1] - t[0]) * 1e-9 if t.size > 1 else 0.0
    idx = _baseline_pairs(t, min(baseline_s, span_s / (2 * MIN_BASELINES))) if span_s > 0 else t[:0]
    if idx.size < MIN_BASELINES + 1:
        return ConventionDecision(
            None, None, False, False,
            f'{t.size} quaternions inside the gyro span: too few to compare increments '
            f'(at least {MIN_BASELINES + 1} baselines needed)', (), max(idx.size - 1, 0), 0.0,
        )  # fmt: skip
    ts = t[idx]
    g = gyro_attitude(t_gyro_ns, w_body, ts)
    d_gyro = g[1:] * g[:-1].inv()
    tau = np.diff(ts) * 1e-9
    # an increment across a gap of the gyro integrates a rate held over the gap: not evidence
    keep = ~_spans_a_gyro_gap(t_gyro_ns, ts)
    if keep.sum() < MIN_BASELINES:
        return ConventionDecision(
            None, None, False, False,
            f'{int(keep.sum())} quaternion increments without a gyro gap: too few to compare '
            f'(at least {MIN_BASELINES} needed)', (), int(keep.sum()), 0.0,
        )  # fmt: skip
    sel = (t_gyro_ns >= ts[0]) & (t_gyro_ns <= ts[-1])
    rms_rate = float(np.sqrt(np.mean(np.sum(w_body[sel] ** 2, axis=1)))) if sel.any() else 0.0
    evidence = []
    for scalar, direction in readings:
        r = Rotation.from_quat(body_from_gcrf_xyzw(v[idx], scalar, direction))
        if body_from_sensor is not None:
            r = body_from_sensor * r
        d = ((r[1:] * r[:-1].inv()) * d_gyro.inv()).as_rotvec()[keep] / tau[keep, None]
        evidence.append(
            ReadingEvidence(
                scalar, direction, _scatter(d), float(np.linalg.norm(np.median(d, axis=0)))
            )
        )
    evidence.sort(key=lambda e: e.scatter_rad_s)
    return _decide(tuple(evidence), int(keep.sum()), rms_rate)


def _decide(
    evidence: tuple[ReadingEvidence, ...], baselines: int, rms_rate: float
) -> ConventionDecision:
    best = evidence[0]
    bound = fit_bound(rms_rate)
    fits = best.scatter_rad_s <= bound
    tried = ', '.join(
        f'{e.direction}/scalar {e.scalar}: {e.scatter_rad_s:.2e} rad/s' for e in evidence
    )
    if not fits:
        reason = (
            f'no reading agrees with the gyro (best scatter {best.scatter_rad_s:.2e} rad/s '
            f'above the fit bound {bound:.2e}; tried {tried}): a mounting, a time offset '
            'or another gyro?'
        )
        return ConventionDecision(None, None, False, False, reason, evidence, baselines, rms_rate)
    if len(evidence) == 1:
        reason = f'the only reading tried fits the gyro ({tried})'
        return ConventionDecision(best.scalar, best.direction, True, True, reason, evidence, baselines, rms_rate)  # fmt: skip
    second = evidence[1]
    ratio = second.scatter_rad_s / max(best.scatter_rad_s, 1e-300)
    if ratio < DECISIVE_RATIO:
        by_bias = _decide_by_bias(evidence, bound, rms_rate, tried, baselines)
        if by_bias is not None:
            return by_bias
        reason = (
            f'the attitude moves too little to decide (RMS rate {rms_rate:.2e} rad/s; '
            f'{tried}: the next reading is only {ratio:.1f}× the best, '
            f'{DECISIVE_RATIO:.0f}× needed)'
        )
        return ConventionDecision(None, None, False, True, reason, evidence, baselines, rms_rate)
    reason = (
        f'{best.direction}, scalar {best.scalar}: the gyro agrees to {best.scatter_rad_s:.2e} '
        f'rad/s over {baselines} increments, {ratio:.0f}× better than the next reading ({tried})'
    )
    return ConventionDecision(best.scalar, best.direction, True, True, reason, evidence, baselines, rms_rate)  # fmt: skip


def _decide_by_bias(
    evidence: tuple[ReadingEvidence, ...],
    bound: float,
    rms_rate: float,
    tried: str,
    baselines: int,
) -> ConventionDecision | None:
    """Between readings the increments explain alike, the one needing a far smaller bias.

    A spin about an axis fixed both in the body and in GCRF (nadir pointing, an inertial
    spin) makes the conjugated reading's increments differ from the gyro's by a constant,
    which looks like a bias: only its size tells. A reading is taken when it needs a bias
    ``DECISIVE_RATIO`` times smaller than every other fitting reading and below half the
    RMS rate (a gyro whose bias is the size of the motion decides nothing).
    """
    fitting = sorted((e for e in evidence if e.scatter_rad_s <= bound), key=lambda e: e.bias_rad_s)
    if len(fitting) < 2:
        return None
    least, other = fitting[0], fitting[1]
    if least.bias_rad_s * DECISIVE_RATIO > other.bias_rad_s or least.bias_rad_s > 0.5 * rms_rate:
        return None
    reason = (
        f'{least.direction}, scalar {least.scalar}: the increments fit several readings alike '
        f'({tried}); this one needs a gyro bias of {least.bias_rad_s:.2e} rad/s, the next '
        f'{other.bias_rad_s:.2e} rad/s (RMS rate {rms_rate:.2e} rad/s)'
    )
    return ConventionDecision(least.scalar, least.direction, True, True, reason, evidence, baselines, rms_rate)  # fmt: skip


__all__ = [
    'DECISIVE_RATIO',
    'DIRECTIONS',
    'SCALARS',
    'ConventionDecision',
    'ReadingEvidence',
    'body_from_gcrf_xyzw',
    'detect_convention',
    'fit_bound',
    'gyro_attitude',
]
