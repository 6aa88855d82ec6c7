"""Whole passes: measured streams of three control sensors → an attitude series with statuses.

The three sensors' setpoints are built for all epochs at once (vectorized sensor models),
then each epoch is resolved from the previous solution: the extrapolated attitude first
(MARMOTTES §5's shortcut over blocks of epochs, ``block_shortcut``: vectorized for geometric
laws, a compiled chain for laws with kinematic setpoints), the full family scan when it fails. Each candidate is re-measured
with the sensors and must read the setpoint value (this resolves the half-plane of dihedral,
right-ascension and Cardan plane cones) and be usable (field of view, inhibitions).

Epochs are those of the first control sensor; the others' values are interpolated to them
(angles unwrapped first, so interpolation never crosses ±π).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct.block_shortcut import shortcut_block, shortcut_chain
from reconstruct.chain_kernel import GEOMETRIC, KINEMATIC, MIN_RATE_STEP_S
from reconstruct.filter_measurements import wrap_angle
from reconstruct.observability import singular_values
from reconstruct.resolver import (
    Geometric,
    Kinematic,
    PreviousState,
    Setpoint,
    ThreeSetpointResolver,
)
from reconstruct.status import SolutionStatus
from sensors.cones import WholeSphere
from sensors.controllability import usability
from sensors.quaternions import compose_xyzw, make_continuous, rotvec_from_xyzw
from sensors.scene import Scene
from sensors.sensor import Sensor
from sensors.setpoints import GeometricSetpoint, KinematicSetpoint


@dataclass(frozen=True)
class AttitudeSeries:
    """The resolution of a pass (arrays over N epochs).

    Attributes:
        t_ns: Epochs, int64 ns.
        body_from_gcrf_xyzw: Attitude quaternions, scalar last, one hemisphere (NaN where none).
        omega_body: Mean rotation vector since the previous epoch, satellite frame, rad/s.
        status: ``SolutionStatus`` codes.
        candidates: Number of accepted solutions at each epoch.
        residuals: Residual of each control setpoint at the chosen attitude, (N, 3).
        sensors: Names of the three control sensors.
        singular: Singular values σ1 ≥ σ2 ≥ σ3 of the setpoints' rows at the solution
            (``reconstruct.observability``), (N, 3); NaN where unsolved.
    """

    t_ns: NDArray[np.int64]
    body_from_gcrf_xyzw: NDArray[np.float64]
    omega_body: NDArray[np.float64]
    status: NDArray[np.uint8]
    candidates: NDArray[np.int64]
    residuals: NDArray[np.float64]
    sensors: tuple[str, str, str]
    singular: NDArray[np.float64] | None = None

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def condition(self) -> NDArray[np.float64]:
        """σ1/σ3: how much a residual is amplified into attitude error (NaN where unknown)."""
        if self.singular is None:
            return np.full(len(self), np.nan)
        with np.errstate(divide='ignore', invalid='ignore'):
            return self.singular[:, 0] / self.singular[:, 2]

    @property
    def solved(self) -> NDArray[np.bool_]:
        """Epochs with an attitude (solved or ambiguous)."""
        return (self.status == SolutionStatus.SOLVED) | (self.status == SolutionStatus.AMBIGUOUS)


_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])
#: A control's readings further apart than this many median steps are a gap (not bridged).
GAP_FACTOR = 5.0


def interpolate_values(
    t_ns: NDArray[np.int64],
    src_t_ns: NDArray[np.int64],
    values: NDArray[np.float64],
    *,
    angle: bool,
) -> NDArray[np.float64]:
    """Values at ``t_ns`` by linear interpolation; NaN outside the source span and in its gaps.

    A gap is a step between two source samples longer than ``GAP_FACTOR`` times the median
    step (a sensor out of view for part of the orbit): nothing is made up across it.
    """
    if src_t_ns.size == 0:
        return np.full(t_ns.shape, np.nan)
    v = np.unwrap(values) if angle else values
    x = (src_t_ns - src_t_ns[0]).astype(np.float64)
    xi = (t_ns - src_t_ns[0]).astype(np.float64)
    out = np.interp(xi, x, v, left=np.nan, right=np.nan)
    if src_t_ns.size > 2:
        steps = np.diff(src_t_ns)
        right = np.clip(np.searchsorted(src_t_ns, t_ns, side='left'), 1, src_t_ns.size - 1)
        exact = src_t_ns[right] == t_ns
        wide = steps[right - 1] > GAP_FACTOR * np.median(steps)
        out[wide & ~exact] = np.nan
    return wrap_angle(out) if angle else out


def _reads_and_usable(
    sensor: Sensor,
    setpoint: GeometricSetpoint,
    rows: NDArray[np.int64],
    expected: NDArray[np.float64],
    scene: Scene,
    att: Rotation,
) -> NDArray[np.bool_]:
    """Candidates at which the sensor reads ``expected`` and can be used.

    ``rows`` index the setpoint's epochs, one per candidate; ``scene`` holds those epochs.
    Candidates already meet the setpoint's cone: for a sensor whose setpoint is exact only its
    sector (a dihedral's half-plane) remains to check, otherwise the sensor is re-measured.
    """
    if sensor.setpoint_is_exact:
        ok = np.ones(len(att), dtype=bool)
        if setpoint.sector_body is not None:
            seen = att.apply(setpoint.target_gcrf[rows])
            ok = np.einsum('ij,ij->i', seen, setpoint.sector_body[rows]) >= 0.0
    else:
        ok = np.abs(wrap_angle(sensor.measure(scene, att) - expected)) <= max(
            sensor.precision, 1e-9
        )
    if _may_be_unusable(sensor):
        usable, _ = usability(sensor, scene, att)
        ok &= usable
    return ok


def _acceptor(sensor: Sensor, setpoint, value: float, scene: Scene, i: int):
    """Accept candidates at epoch i that re-measure the setpoint value and can use the sensor."""

    def accept(att: Rotation) -> NDArray[np.bool_]:
        rows = np.full(len(att), i)
        return _reads_and_usable(
            sensor, setpoint, rows, np.full(len(att), value), scene.take(rows), att
        )

    return accept


def _block_accept(
    sensors: Sequence[Sensor],
    setpoints: Sequence[GeometricSetpoint],
    values: NDArray[np.float64],
    scene: Scene,
    rows: NDArray[np.int64],
    att: Rotation,
) -> NDArray[np.bool_]:
    """Vectorized re-measure and usability check of candidate attitudes at the given epochs."""
    sub = None
    ok = np.ones(rows.size, dtype=bool)
    for j, sensor in enumerate(sensors):
        if isinstance(setpoints[j], KinematicSetpoint):
            continue  # a rate the chain met exactly; nothing to re-measure
        if not sensor.setpoint_is_exact or _may_be_unusable(sensor):
            sub = scene.take(rows) if sub is None else sub
        ok &= _reads_and_usable(sensor, setpoints[j], rows, values[rows, j], sub, att)
    return ok


def _may_be_unusable(sensor: Sensor) -> bool:
    """False for a sensor that sees its whole sphere uninhibited (hidden targets are masked apart)."""
    return not (
        isinstance(sensor.field_of_view, WholeSphere)
        and sensor.sun_inhibition is None
        and sensor.moon_inhibition is None
        and sensor.earth_inhibition is None
    )


def _solve_one(
    i,
    sensors,
    setpoints,
    values,
    scene,
    resolver,
    prev_att,
    prev_omega,
    prev_t,
    out: AttitudeSeries,
):
    """The full resolution at epoch i, written into ``out``; returns the next index and state."""
    quats, omegas, status, counts, res = (
        out.body_from_gcrf_xyzw,
        out.omega_body,
        out.status,
        out.candidates,
        out.residuals,
    )
    if not all(bool(sp.valid[i]) and np.isfinite(values[i, j]) for j, sp in enumerate(setpoints)):
        status[i] = SolutionStatus.ILL_POSED
        return i + 1, prev_att, prev_omega, prev_t
    row: list[Setpoint] = []
    for j, (sensor, sp) in enumerate(zip(sensors, setpoints, strict=True)):
        if isinstance(sp, KinematicSetpoint):
            row.append(Kinematic.from_setpoint(sp, i, threshold=max(sensor.threshold, 1e-12)))
        else:
            row.append(
                Geometric.from_setpoint(
                    sp,
                    i,
                    threshold=max(sensor.threshold, 1e-12),
                    accept=_acceptor(sensor, sp, float(values[i, j]), scene, i),
                )
            )
    prev = None
    if prev_att is not None and prev_t is not None:
        h = (int(scene.t_ns[i]) - prev_t) * 1e-9
        prev = PreviousState(prev_att, prev_omega, h) if h != 0 else None
    if prev is None and any(isinstance(s, Kinematic) for s in row):
        status[i] = SolutionStatus.NO_SOLUTION
        return i + 1, prev_att, prev_omega, prev_t
    sol = resolver.solve(row, prev)
    status[i] = sol.status
    counts[i] = len(sol.candidates)
    if sol.body_from_gcrf is not None:
        q = sol.body_from_gcrf.as_quat()
        if i > 0 and np.isfinite(quats[i - 1, 0]) and q @ quats[i - 1] < 0:
            q = -q
        quats[i] = q
        res[i] = sol.residuals
        if prev is not None and abs(prev.h) >= MIN_RATE_STEP_S:
            omegas[i] = sol.omega_body  # (a 1 ns step from the initial attitude gives no rate)
            prev_omega = sol.omega_body
        prev_att = sol.body_from_gcrf
        prev_t = int(scene.t_ns[i])
    return i + 1, prev_att, prev_omega, prev_t


def _hidden_epochs(sensors: Sequence[Sensor], scene: Scene) -> NDArray[np.bool_]:
    """Epochs where a control sensor's target is hidden (eclipsed Sun, station below its mask).

    The sensor cannot be used whatever the attitude there: no need to scan for solutions.
    """
    hidden = np.zeros(len(scene), dtype=bool)
    targets_seen: list = []
    for sensor in sensors:
        target = getattr(sensor, 'target', None)
        # once per distinct target: two Sun sensors share one eclipse test
        if target is not None and not any(
            target is t or repr(target) == repr(t) for t in targets_seen
        ):
            targets_seen.append(target)
            hidden |= ~target.visible(scene)
    return hidden


@dataclass(frozen=True)
class _LawArrays:
    """The three setpoints as the shortcuts take them: (N, 3, 3) targets and axes, (N, 3) values."""

    kinds: NDArray[np.int64]
    targets: NDArray[np.float64]
    axes: NDArray[np.float64]
    values: NDArray[np.float64]
    thresholds: NDArray[np.float64]

    @property
    def geometric(self) -> bool:
        return bool(np.all(self.kinds == GEOMETRIC))


def _law_arrays(sensors: Sequence[Sensor], setpoints: Sequence) -> _LawArrays:
    n = len(setpoints[0])
    kinds = np.array(
        [KINEMATIC if isinstance(sp, KinematicSetpoint) else GEOMETRIC for sp in setpoints]
    )
    targets = np.zeros((n, 3, 3))
    values = np.empty((n, 3))
    for j, sp in enumerate(setpoints):
        if kinds[j] == GEOMETRIC:
            targets[:, j] = sp.target_gcrf
            values[:, j] = sp.half_angle
        else:
            values[:, j] = sp.rate
    axes = np.stack([sp.axis_body for sp in setpoints], axis=1)
    thresholds = np.array([max(s.threshold, 1e-12) for s in sensors])
    return _LawArrays(kinds, targets, axes, values, thresholds)


@dataclass
class _Cursor:
    """The state a block starts from: the last solved attitude, its rate, its epoch."""

    att: Rotation | None
    omega: NDArray[np.float64]
    t_ns: int | None
    mean_omega: NDArray[np.float64] | None = None
    block: int = 64


def _try_block(
    i: int,
    rows: NDArray[np.int64],
    law: _LawArrays,
    accept,
    cursor: _Cursor,
    series: AttitudeSeries,
) -> int:
    """Solve ``rows`` by the shortcut from ``cursor``; write the accepted prefix; its length."""
    assert cursor.att is not None
    assert cursor.t_ns is not None
    t = series.t_ns[rows]
    if law.geometric:
        k, qs, block_res, block_omega = shortcut_block(
            cursor.att, cursor.omega, cursor.t_ns, t, law.targets[rows], law.axes[rows],
            law.values[rows], law.thresholds, accept, cursor.mean_omega,
        )  # fmt: skip
    else:
        k, qs, block_res, block_omega = shortcut_chain(
            cursor.att, cursor.omega, cursor.t_ns, t, law.kinds, law.targets[rows],
            law.axes[rows], law.values[rows], law.thresholds, accept,
        )  # fmt: skip
    if k == 0:
        cursor.block = max(cursor.block // 2, 16)
        return 0
    taken = rows[:k]
    q = make_continuous(np.concatenate([cursor.att.as_quat()[None], qs]))
    quats = series.body_from_gcrf_xyzw
    if i > 0 and np.isfinite(quats[i - 1, 0]) and q[0] @ quats[i - 1] < 0:
        q = -q
    quats[taken] = q[1:]
    series.status[taken] = SolutionStatus.SOLVED
    series.candidates[taken] = 1
    series.omega_body[taken] = block_omega
    series.residuals[taken] = block_res
    span = (int(t[k - 1]) - cursor.t_ns) * 1e-9
    whole = rotvec_from_xyzw(compose_xyzw(q[0], q[-1] * _CONJ))
    # The block's mean rate, when it turned well short of π (no aliasing).
    ok = np.linalg.norm(whole) < 1.0 and span >= MIN_RATE_STEP_S
    cursor.mean_omega = whole / span if ok else None
    cursor.att = Rotation.from_quat(q[-1])
    last = series.omega_body[taken[-1]]
    if np.all(np.isfinite(last)):  # (none over a 1 ns step from the initial attitude)
        cursor.omega = last
    cursor.t_ns = int(t[k - 1])
    # Grow while whole blocks pass; after a failure, size the next block from where this one
    # failed (the trouble is likely near) rather than only halving.
    b = cursor.block
    cursor.block = min(b * 2, 4096) if k == rows.size else max(min(b // 2, 2 * k), 16)
    return k


def resolve_pass(
    sensors: Sequence[Sensor],
    values: NDArray[np.float64],
    scene: Scene,
    *,
    initial: Rotation | None = None,
    initial_omega_body: NDArray[np.float64] | None = None,
    initial_t_ns: int | None = None,
    resolver: ThreeSetpointResolver | None = None,
) -> AttitudeSeries:
    """Resolve a pass: the shortcut over blocks of epochs, the full scan where it fails.

    Args:
        sensors: The three control sensors.
        values: Their readings at the scene's epochs, (N, 3), SI (rad, rad/s).
        scene: Epochs, orbit and environment, N epochs.
        initial: Attitude before the first epoch (needed with kinematic sensors; otherwise it
            only guides the choice at the first epoch).
        initial_omega_body: Rotation vector at the start (zero by default).
        initial_t_ns: The epoch of ``initial`` (UTC int64 ns), before the first epoch; by
            default 1 ns before it (then a kinematic setpoint cannot be met at the first
            epoch: a rotation over 1 ns is below float resolution).
        resolver: Resolution settings.

    Returns:
        The attitude series.
    """
    resolver = resolver or ThreeSetpointResolver()
    n = len(scene)
    setpoints: list[GeometricSetpoint | KinematicSetpoint] = [
        s.setpoint(values[:, j], scene) for j, s in enumerate(sensors)
    ]
    series = AttitudeSeries(
        scene.t_ns, np.full((n, 4), np.nan), np.full((n, 3), np.nan),
        np.full(n, SolutionStatus.NO_SOLUTION, dtype=np.uint8), np.zeros(n, dtype=np.int64),
        np.full((n, 3), np.nan), tuple(s.name for s in sensors),  # type: ignore[arg-type]
    )  # fmt: skip
    omega0 = np.zeros(3) if initial_omega_body is None else np.asarray(initial_omega_body, float)
    if initial is not None and initial_t_ns is None:
        initial_t_ns = int(scene.t_ns[0]) - 1
    cursor = _Cursor(initial, omega0, None if initial is None else initial_t_ns)
    valid_rows = np.all(np.column_stack([sp.valid for sp in setpoints]), axis=1) & np.all(
        np.isfinite(values), axis=1
    )
    hidden = _hidden_epochs(sensors, scene)
    series.status[hidden & valid_rows] = SolutionStatus.NOT_CONTROLLABLE
    law = _law_arrays(sensors, setpoints)
    i = 0
    while i < n:
        if hidden[i] and valid_rows[i]:
            i += 1
            continue
        if cursor.att is not None and cursor.t_ns is not None and valid_rows[i]:
            stop = i + cursor.block
            invalid = np.flatnonzero(~valid_rows[i:stop] | hidden[i:stop])
            if invalid.size:
                stop = i + int(invalid[0])
            rows = np.arange(i, min(stop, n))

            def accept(
                local: NDArray[np.int64], att: Rotation, rows: NDArray[np.int64] = rows
            ) -> NDArray[np.bool_]:
                return _block_accept(sensors, setpoints, values, scene, rows[local], att)  # type: ignore[arg-type]

            k = _try_block(i, rows, law, accept, cursor, series)
            if k:
                i += k
                continue
        i, cursor.att, cursor.omega, cursor.t_ns = _solve_one(
            i, sensors, setpoints, values, scene, resolver, cursor.att, cursor.omega,
            cursor.t_ns, series,
        )  # fmt: skip
    return _with_singular_values(series, law, initial)


def _with_singular_values(
    series: AttitudeSeries, law: _LawArrays, initial: Rotation | None
) -> AttitudeSeries:
    """The series with its observability (the step into each epoch from the epoch before)."""
    q = series.body_from_gcrf_xyzw
    first = initial.as_quat()[None] if initial is not None else np.full((1, 4), np.nan)
    q_prev = np.concatenate([first, q[:-1]])
    sv = singular_values(law.kinds, law.targets, law.axes, q, q_prev)
    return dataclasses.replace(series, singular=sv)


__all__ = ['AttitudeSeries', 'interpolate_values', 'resolve_pass']
