"""The main job: a recorded pass and its mission file → filtered and smoothed attitude, compared.

Stages (each a function, so tests and the console can use one alone):

1. ``load_replay_inputs``: the mission's streams (ingest), its orbit, its filter sensors.
2. ``filter_inputs``: the filter's time grid (every gyro epoch and every measurement epoch in
   the gyro's span; the gyro rate held from its last sample) and, per sensor, the measured
   directions in body axes with their reference directions in GCRF (Sun with parallax, the
   World Magnetic Model field at the spacecraft, nadir, a fixed direction). A star tracker's
   quaternion enters as its three body axes, each a vector measurement with σ√2: per axis of
   rotation the same information as the quaternion with σ.
3. ``run_replay``: MEKF (attitude + gyro bias, χ² gating) and RTS smoother, prediction from
   the mission's law, comparison against truth and onboard estimate when the log has them,
   events (``replay.pass_events``).

Frames: attitudes are ``body_from_gcrf`` scalar-last quaternions; error vectors are rotation
vectors in body axes, rad.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ingest.errors import MissionConfigError
from ingest.mission import Mission, load_mission, read_mission_pass
from ingest.stream import Pass, Stream
from reconstruct.attitude_filter import FilterRecord, FilterSettings, VectorMeasurements, run_mekf
from reconstruct.attitude_smoother import SmoothedPass, rts_smooth
from reconstruct.wahba import svd_wahba
from replay.attitude_laws import InertialLaw, LocalOrbitalLaw, nadir_pointing
from replay.guidance_plan import GuidancePlan, read_plan
from replay.gyro_bias_steps import BiasStep, detect_bias_steps, rate_residuals
from replay.pass_events import event_settings
from replay.plan_comparison import PlanComparison, compare_plan_to_flight
from replay.predicted_attitude import AttitudeProvider, interpolate_attitude
from sensors.dihedral_pair import DihedralPair
from sensors.magnetic_field import bundled_wmm
from sensors.orbit import OrbitSource
from sensors.orbit_config import orbit_from_table
from sensors.quaternions import compose_xyzw, rotate_xyzw, rotvec_from_xyzw
from sensors.scene import Scene
from sensors.targets import MagneticFieldTarget

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])
TARGETS = ('sun', 'magnetic_field', 'nadir', 'direction')


@dataclass(frozen=True)
class SensorSpec:
    """One ``[filter.sensors.NAME]`` table.

    Attributes:
        name: The stream (``[streams.NAME]``) it reads.
        kind: ``vector`` (a unit direction in body axes), ``dihedral_pair`` (two dihedral
            angles, rad, of one target: a two-axis sun sensor, an Earth sensor's roll and
            pitch) or ``quaternion`` (``body_from_gcrf``).
        target: For vectors and dihedral pairs: ``sun``, ``magnetic_field``, ``nadir`` or
            ``direction``.
        sigma: 1σ, rad.
        direction: The GCRF direction for ``target = "direction"``.
        eclipses: The sensor gives nothing in eclipse (an expected outage).
        boresight: Body-axes boresight, for a Sun exclusion.
        sun_exclusion_deg: The sensor is blinded with the Sun this close to its boresight.
        disturbance_threshold: Reject readings whose norm departs from the median by this.
        pair: For ``dihedral_pair``: the two dihedral sensors (their sensitive axes and zero
            references, body axes).
        field_of_view_deg: Half-angle of the field about ``boresight``: the target outside it
            is an expected outage.
    """

    name: str
    kind: str
    target: str | None
    sigma: float
    direction: tuple[float, float, float] | None = None
    eclipses: bool = False
    boresight: tuple[float, float, float] | None = None
    sun_exclusion_deg: float | None = None
    disturbance_threshold: float | None = None
    pair: DihedralPair | None = None
    field_of_view_deg: float | None = None


@dataclass(frozen=True)
class PlanSettings:
    """The mission's ``[plan]`` table: the guidance plan and the navigation to compare with it.

    Attributes:
        plan: The plan, with its impulses (``file``, relative to the mission file).
        navigation: The stream of relative navigation: position then velocity in the
            target's LVLH frame, (N, 6) m and m/s (``navigation``).
        sigma_position_m: Navigation 1σ per position component.
        sigma_velocity_m_s: Navigation 1σ per velocity component.
        misexecution_fraction: Relative Δv magnitude error reported as a mis-executed impulse.
        misexecution_angle_deg: Δv direction error reported as a mis-executed impulse.
    """

    plan: GuidancePlan
    navigation: str
    sigma_position_m: float = 1.0
    sigma_velocity_m_s: float = 0.01
    misexecution_fraction: float = 0.02
    misexecution_angle_deg: float = 2.0


def _plan_settings(mission: Mission) -> PlanSettings | None:
    table = mission.raw.get('plan')
    if table is None:
        return None
    where = '[plan]'
    known = {f for f in PlanSettings.__dataclass_fields__ if f != 'plan'} | {'file'}
    for key in table:
        if key not in known:
            raise MissionConfigError(
                mission.path, f'{where} {key}', f'one of {sorted(known)}', repr(key)
            )
    for key in ('file', 'navigation'):
        if not isinstance(table.get(key), str):
            raise MissionConfigError(
                mission.path, f'{where} {key}', 'a string', repr(table.get(key))
            )
    if table['navigation'] not in mission.streams:
        raise MissionConfigError(
            mission.path,
            f'{where} navigation',
            f'a stream among {sorted(mission.streams)}',
            repr(table['navigation']),
        )
    plan = read_plan(mission.path.parent / table['file'])
    if plan.impulses is None:
        raise MissionConfigError(
            mission.path, f'{where} file', 'a plan with impulses (marmotte plan)', table['file']
        )
    numbers = {k: float(v) for k, v in table.items() if k not in ('file', 'navigation')}
    return PlanSettings(plan, table['navigation'], **numbers)


@dataclass(frozen=True)
class ReplayInputs:
    """What the mission file and the log give."""

    mission: Mission
    recorded: Pass
    orbit: OrbitSource
    gyro: str
    sensors: tuple[SensorSpec, ...]
    settings: FilterSettings
    config: dict[str, Any]
    events: dict[str, float]
    plan: PlanSettings | None = None
    absent: tuple[SensorSpec, ...] = ()
    _values: dict = field(default_factory=dict, compare=False, repr=False)

    def values(self, name: str) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """``sorted_values`` of a stream, computed once (every stage reads the same arrays)."""
        if name not in self._values:
            self._values[name] = sorted_values(self.recorded[name])
        return self._values[name]


def _sensor_specs(mission: Mission) -> tuple[str, tuple[SensorSpec, ...], FilterSettings]:
    table = mission.raw.get('filter')
    path = mission.path
    if not isinstance(table, dict):
        raise MissionConfigError(
            path, '[filter]', 'a table naming the gyro and the sensors', repr(table)
        )
    gyro = table.get('gyro')
    if gyro not in mission.streams:
        raise MissionConfigError(
            path, '[filter] gyro', f'a stream among {sorted(mission.streams)}', repr(gyro)
        )
    known = {
        'gyro_noise',
        'bias_walk',
        'initial_attitude_sigma',
        'initial_bias_sigma',
        'gate_probability',
    }
    for key in table:
        if key not in known | {'gyro', 'sensors'}:
            raise MissionConfigError(
                path, f'[filter] {key}', f'one of {sorted(known | {"gyro", "sensors"})}', repr(key)
            )
    settings = FilterSettings(**{k: float(table[k]) for k in known if k in table})
    specs = []
    for name, t in (table.get('sensors') or {}).items():
        where = f'[filter.sensors.{name}]'
        if name not in mission.streams:
            raise MissionConfigError(
                path, where, f'a stream among {sorted(mission.streams)}', repr(name)
            )
        for key in t:
            if key not in _SENSOR_KEYS:
                raise MissionConfigError(
                    path, f'{where} {key}', f'one of {sorted(_SENSOR_KEYS)}', repr(key)
                )
        kind = t.get('kind')
        if kind not in ('vector', 'dihedral_pair', 'quaternion'):
            raise MissionConfigError(
                path, f'{where} kind', '"vector", "dihedral_pair" or "quaternion"', repr(kind)
            )
        target = t.get('target')
        if kind != 'quaternion' and target not in TARGETS:
            raise MissionConfigError(
                path, f'{where} target', f'one of {list(TARGETS)}', repr(target)
            )
        sigma = t.get('sigma')
        if not isinstance(sigma, int | float) or sigma <= 0:
            raise MissionConfigError(path, f'{where} sigma', 'a positive number (rad)', repr(sigma))
        direction = t.get('direction')
        if target == 'direction' and not (isinstance(direction, list) and len(direction) == 3):
            raise MissionConfigError(
                path, f'{where} direction', 'three GCRF components', repr(direction)
            )
        specs.append(
            SensorSpec(
                name, kind, target, float(sigma),
                tuple(float(x) for x in direction) if direction else None,
                bool(t.get('eclipses', False)),
                tuple(float(x) for x in t['boresight']) if 'boresight' in t else None,
                float(t['sun_exclusion_deg']) if 'sun_exclusion_deg' in t else None,
                float(t['disturbance_threshold']) if 'disturbance_threshold' in t else None,
                _dihedral_pair(t, name, path, where) if kind == 'dihedral_pair' else None,
                float(t['field_of_view_deg']) if 'field_of_view_deg' in t else None,
            )
        )  # fmt: skip
        if 'field_of_view_deg' in t and 'boresight' not in t:
            raise MissionConfigError(
                path, f'{where} boresight', 'a boresight for field_of_view_deg', 'none'
            )
    return str(gyro), tuple(specs), settings


_SENSOR_KEYS = {
    'kind', 'target', 'sigma', 'direction', 'eclipses', 'boresight', 'sun_exclusion_deg',
    'disturbance_threshold', 'sensitive_axes', 'zero_references', 'field_of_view_deg',
}  # fmt: skip


def _dihedral_pair(t: dict, name: str, path: Path, where: str) -> DihedralPair:
    """The two dihedral sensors of a ``kind = "dihedral_pair"`` table (body axes)."""
    from sensors.dihedral import DihedralSensor

    axes, refs = t.get('sensitive_axes'), t.get('zero_references')
    for key, v in (('sensitive_axes', axes), ('zero_references', refs)):
        if not (
            isinstance(v, list)
            and len(v) == 2
            and all(isinstance(a, list) and len(a) == 3 for a in v)
        ):
            raise MissionConfigError(
                path, f'{where} {key}', 'two body-axes vectors [[x, y, z], [x, y, z]]', repr(v)
            )
    try:
        sensors = [
            DihedralSensor(
                f'{name}[{k}]',
                sensitive=np.asarray(axes[k], float),
                zero_reference=np.asarray(refs[k], float),
            )
            for k in range(2)
        ]
        return DihedralPair(*sensors)
    except ValueError as err:
        raise MissionConfigError(
            path, f'{where} sensitive_axes', 'two usable dihedral sensors', str(err)
        ) from err


def load_replay_inputs(log: Path | str, mission_path: Path | str) -> ReplayInputs:
    """Read the mission file and the streams it names from the log."""
    mission = load_mission(mission_path)
    if 'orbit' not in mission.raw:
        raise MissionConfigError(
            mission.path, '[orbit]', 'an orbit table (tle, oem or elements)', 'none'
        )
    orbit = orbit_from_table(mission.raw['orbit'], mission.path)
    gyro, sensors, settings = _sensor_specs(mission)
    events = event_settings(mission)
    plan = _plan_settings(mission)
    # Only the gyro is indispensable: a sensor silent for a whole pass is a finding
    # (sensor_dropout or an expected outage), not a reason to refuse the pass.
    recorded = read_mission_pass(log, mission, optional=set(mission.streams) - {gyro})
    absent = tuple(s for s in sensors if s.name not in recorded)
    sensors = tuple(s for s in sensors if s.name in recorded)
    return ReplayInputs(
        mission, recorded, orbit, gyro, sensors, settings, mission.raw, events, plan, absent
    )


def sorted_values(stream: Stream) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """A stream's epochs and its value columns as an (N, k) array, in time order.

    Columns are taken in the order they were decoded (x, y, z[, w]). Rows recorded out of
    order (a clock jump in the log) are put back in the order of the stream's time basis.
    """
    cols = [np.asarray(v, dtype=np.float64) for v in stream.columns.values()]
    values = np.column_stack(cols) if cols else np.zeros((len(stream), 0))
    order = np.argsort(stream.t_ns, kind='stable')
    return stream.t_ns[order], values[order]


@dataclass
class FilterInputs:
    """The filter's grid and measurements (see the module docstring)."""

    t_ns: NDArray[np.int64]
    gyro: NDArray[np.float64]
    measurements: list[VectorMeasurements]


def reference_direction(spec: SensorSpec, scene: Scene) -> NDArray[np.float64]:
    """The unit GCRF direction a vector or dihedral-pair sensor sees, (N, 3)."""
    if spec.target == 'sun':
        v = scene.sun_gcrf - scene.r_gcrf
    elif spec.target == 'magnetic_field':
        v = MagneticFieldTarget().field_gcrf(scene)
    elif spec.target == 'nadir':
        v = -scene.r_gcrf
    else:
        v = np.broadcast_to(np.asarray(spec.direction, float), (len(scene), 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def filter_inputs(inputs: ReplayInputs) -> FilterInputs:
    """The filter's grid, gyro rates and vector measurements (with references) on it."""
    t_g, w_g = inputs.values(inputs.gyro)
    readings = {s.name: inputs.values(s.name) for s in inputs.sensors}
    lo, hi = t_g[0], t_g[-1]
    grid = np.unique(
        np.concatenate([t_g, *[t[(t >= lo) & (t <= hi)] for t, _ in readings.values()]])
    )
    gyro = w_g[np.searchsorted(t_g, grid, side='right') - 1]
    n = grid.size
    rows = {
        name: np.searchsorted(grid, t[(t >= lo) & (t <= hi)]) for name, (t, _) in readings.items()
    }
    need_field = [s for s in inputs.sensors if s.target == 'magnetic_field']
    scene_all = Scene.from_orbit(
        inputs.orbit, grid, magnetic_model=bundled_wmm() if need_field else None
    )
    measurements = []
    for spec in inputs.sensors:
        t, v = readings[spec.name]
        inside = (t >= lo) & (t <= hi)
        v = v[inside]
        r = rows[spec.name]
        sigma = spec.sigma
        if spec.kind in ('vector', 'dihedral_pair'):
            body = np.full((n, 3), np.nan)
            if spec.kind == 'vector':
                body[r] = v[:, :3]
            else:
                # a pair's two angles become the target's direction, with the angles' σ times
                # the largest sensitivity met (conservative: see sensors.dihedral_pair)
                body[r] = spec.pair.direction_body(v[:, :2])
                worst = np.nanmax(spec.pair.sensitivity(v[:, :2]), initial=1.0)
                sigma = spec.sigma * max(1.0, float(worst))
            ref = np.tile([1.0, 0.0, 0.0], (n, 1))
            ref[r] = reference_direction(spec, scene_all.take(r))
            measurements.append(
                VectorMeasurements(spec.name, ref, body, sigma, spec.disturbance_threshold)
            )
        else:
            q = v[:, :4] / np.linalg.norm(v[:, :4], axis=1, keepdims=True)
            for i, axis in enumerate('xyz'):
                e = np.zeros(3)
                e[i] = 1.0
                body = np.full((n, 3), np.nan)
                body[r] = rotate_xyzw(q, np.broadcast_to(e, (len(q), 3)))
                measurements.append(
                    VectorMeasurements(f'{spec.name}.{axis}', e, body, spec.sigma * np.sqrt(2.0))
                )
    return FilterInputs(grid, gyro, measurements)


def initial_attitude(fi: FilterInputs) -> NDArray[np.float64]:
    """``body_from_gcrf`` at the first epoch with two or more directions (SVD Wahba solution)."""
    have = np.stack([np.isfinite(m.body[:, 0]) for m in fi.measurements])
    count = have.sum(axis=0)
    k = int(np.argmax(count >= 2)) if (count >= 2).any() else -1
    if k < 0:
        msg = 'replay: expected an epoch with two directions to start the filter from, found none'
        raise ValueError(msg)
    b, r, wts = [], [], []
    for m in fi.measurements:
        if np.isfinite(m.body[k, 0]):
            b.append(m.body[k] / np.linalg.norm(m.body[k]))
            ref = np.broadcast_to(m.reference, m.body.shape)[k]
            r.append(ref / np.linalg.norm(ref))
            wts.append(1.0 / m.sigma**2)
    return np.asarray(svd_wahba(np.array(b), np.array(r), np.array(wts)).as_quat()).reshape(4)


def prediction_provider(inputs: ReplayInputs) -> tuple[str, AttitudeProvider] | None:
    """The ``[prediction]`` law or file as an attitude provider (``None`` without one)."""
    table = inputs.config.get('prediction')
    if not table:
        return None
    path = inputs.mission.path
    law = table.get('law')
    if law == 'nadir':
        return 'nadir', nadir_pointing(inputs.orbit)
    if law in ('lvlh', 'qsw'):
        return law, LocalOrbitalLaw(inputs.orbit, law)
    if law == 'inertial':
        from scipy.spatial.transform import Rotation

        q = table.get('body_from_gcrf')
        return 'inertial', InertialLaw(Rotation.from_quat(q))
    if law == 'bois':
        return 'bois', _bois_prediction(table, path)
    if 'aem' in table:
        from replay.ccsds_aem import read_aem
        from replay.predicted_attitude import AemAttitude

        return 'aem', AemAttitude(read_aem(path.parent / table['aem']))
    raise MissionConfigError(
        path,
        '[prediction] law',
        '"nadir", "lvlh", "qsw", "inertial", "bois" or aem = FILE',
        repr(law),
    )


_BOIS_KEYS = {
    'law', 'order', 'torque', 'inertia_kg_m2', 'spin_rate_rad_s', 'epoch', 'gamma_bar_rad',
    'n_gamma1_rad_s', 'gcrf_from_oxyz',
}  # fmt: skip


def _bois_prediction(table: dict[str, Any], path: Path) -> AttitudeProvider:
    """Bois's analytic theory from a ``[prediction] law = "bois"`` table."""
    from scipy.spatial.transform import Rotation

    from replay.bois_theory import HIPPARCOS_TORQUE, BoisTheory
    from sensors.timescales import utc_ns_from_iso

    for key in table:
        if key not in _BOIS_KEYS:
            raise MissionConfigError(
                path, f'[prediction] {key}', f'one of {sorted(_BOIS_KEYS)}', repr(key)
            )
    if table.get('torque', 'hipparcos') != 'hipparcos':
        raise MissionConfigError(path, '[prediction] torque', '"hipparcos"', repr(table['torque']))
    inertia = table.get('inertia_kg_m2')
    if not (isinstance(inertia, list) and len(inertia) == 3):
        raise MissionConfigError(
            path, '[prediction] inertia_kg_m2', '[A, B, C] in kg·m²', repr(inertia)
        )
    q = table.get('gcrf_from_oxyz', [0.0, 0.0, 0.0, 1.0])
    try:
        return BoisTheory(
            float(inertia[0]), float(inertia[1]), float(inertia[2]),
            float(table['spin_rate_rad_s']), HIPPARCOS_TORQUE,
            t0_ns=int(utc_ns_from_iso(str(table['epoch']))), order=int(table.get('order', 1)),
            n_gamma1=float(table.get('n_gamma1_rad_s', 0.0)),
            gamma_bar=float(table.get('gamma_bar_rad', 0.0)),
            gcrf_from_oxyz=Rotation.from_quat(q),
        )  # fmt: skip
    except KeyError as err:
        raise MissionConfigError(path, f'[prediction] {err.args[0]}', 'a value', 'none') from err
    except ValueError as err:
        raise MissionConfigError(path, '[prediction]', 'a valid Bois theory', str(err)) from err


def attitude_error(q_ref: NDArray[np.float64], q_est: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector (body axes, rad) of ``q_ref ⊗ q_est⁻¹``: how far the estimate is off."""
    return rotvec_from_xyzw(compose_xyzw(q_ref, q_est * _CONJ))


def lvlh_cardan_angles(
    orbit: OrbitSource, t_ns: NDArray[np.int64], body_from_gcrf: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Roll, pitch, yaw of the body in LVLH, rad (N, 3): the 3-2-1 Cardan angles.

    ``lvlh_from_body = Rz(yaw) · Ry(pitch) · Rx(roll)``, LVLH as the nadir law defines it
    (z towards the Earth's centre, y opposite the orbital momentum). An Earth-pointing
    spacecraft on its law reads (0, 0, 0). At pitch ±90° roll and yaw are one rotation:
    roll then reads 0 and yaw carries it.

    Args:
        orbit: The spacecraft's orbit (GCRF).
        t_ns: Epochs, UTC int64 ns.
        body_from_gcrf: Attitude quaternions (x, y, z, w), (N, 4); NaN rows give NaN angles.
    """
    from scipy.spatial.transform import Rotation

    lvlh_from_gcrf = LocalOrbitalLaw(orbit, 'lvlh').attitude(t_ns).body_from_gcrf_xyzw
    body_from_lvlh = compose_xyzw(
        np.asarray(body_from_gcrf, dtype=np.float64), lvlh_from_gcrf * _CONJ
    )
    out = np.full((len(t_ns), 3), np.nan)
    ok = np.all(np.isfinite(body_from_lvlh), axis=1)
    if ok.any():
        with warnings.catch_warnings():
            # at pitch ±90° scipy folds roll into yaw and warns once per call: expected here
            warnings.filterwarnings('ignore', 'Gimbal lock detected', UserWarning)
            out[ok] = Rotation.from_quat(body_from_lvlh[ok]).inv().as_euler('ZYX')[:, ::-1]
    return out


# χ² quantile of 3 degrees of freedom at 99.73 %: the 3-D region that ±3σ is in one dimension
CHI2_3DOF_3SIGMA = 14.156


@dataclass
class Comparison:
    """An attitude series compared with the reconstruction at its epochs.

    Attributes:
        name: The reference (``prediction``, ``truth``, ``onboard``).
        t_ns: Epochs, UTC int64 ns, (N,).
        error: Rotation vector from the reconstruction to the reference, body axes, rad (N, 3).
        cov: The smoother's attitude-error covariance at the same epochs, rad² (N, 3, 3).
    """

    name: str
    t_ns: NDArray[np.int64]
    error: NDArray[np.float64]
    cov: NDArray[np.float64]

    @property
    def sigma(self) -> NDArray[np.float64]:
        """The smoother's 1σ about each body axis, rad (N, 3)."""
        return np.sqrt(np.diagonal(self.cov, axis1=1, axis2=2))

    @property
    def angle(self) -> NDArray[np.float64]:
        """Total error angle, rad."""
        return np.linalg.norm(self.error, axis=1)

    @property
    def nees(self) -> NDArray[np.float64]:
        """Normalized estimation error squared, eᵀ P⁻¹ e (χ² with 3 degrees of freedom)."""
        return np.einsum(
            'ni,ni->n', self.error, np.linalg.solve(self.cov, self.error[..., None])[..., 0]
        )

    @property
    def inside_3sigma(self) -> float:
        """Fraction of epochs inside the smoother's 3σ ellipsoid (NEES ≤ 14.16).

        That is the 3-D region holding 99.73 % of a consistent estimate's errors, as ±3σ does
        in one dimension.
        """
        ok = self.nees <= CHI2_3DOF_3SIGMA
        return float(ok.mean()) if ok.size else float('nan')

    @property
    def inside_3sigma_axes(self) -> float:
        """Fraction of epochs inside ±3σ about every body axis at once.

        A box, stricter than the ellipsoid: 99.19 % for a consistent estimate with
        uncorrelated axes.
        """
        ok = np.all(np.abs(self.error) <= 3 * self.sigma, axis=1)
        return float(ok.mean()) if ok.size else float('nan')


@dataclass
class ReplayResult:
    """Everything the outputs are written from."""

    inputs: ReplayInputs
    fi: FilterInputs
    record: FilterRecord
    smoothed: SmoothedPass
    prediction_name: str | None
    predicted_q: NDArray[np.float64] | None
    bias_steps: list[BiasStep] = field(default_factory=list)
    comparisons: dict[str, Comparison] = field(default_factory=dict)
    plan: PlanComparison | None = None
    predictor: AttitudeProvider | None = None
    setpoints: Any = None  # replay.setpoint_solutions.SetpointSolutions, with [reconstruct]
    events: list = field(default_factory=list)
    expected_outages: list[dict] = field(default_factory=list)


def find_bias_steps(inputs: ReplayInputs) -> list[BiasStep]:
    """Gyro bias steps against the first quaternion sensor (none without one)."""
    quat = [s for s in inputs.sensors if s.kind == 'quaternion']
    if not quat:
        return []
    t_g, w_g = inputs.values(inputs.gyro)
    t_q, q = inputs.values(quat[0].name)
    t_r, r = rate_residuals(t_g, w_g, t_q, q[:, :4])
    return detect_bias_steps(
        t_r,
        r,
        window_s=inputs.events['bias_window_s'],
        threshold_rad_s=inputs.events['bias_step_rad_s'],
    )


def bias_step_kicks(
    inputs: ReplayInputs, t_ns: NDArray[np.int64]
) -> tuple[list[BiasStep], NDArray[np.float64]]:
    """The gyro bias steps and the bias variance (rad/s)² to add at each filter step.

    At a step the filter's bias covariance is re-opened by the step's size and three times
    its noise, so the filter follows it instead of rejecting what shows it.
    """
    steps = find_bias_steps(inputs)
    kick = np.zeros(t_ns.size)
    for st in steps:
        k = min(int(np.searchsorted(t_ns, st.t_ns)), t_ns.size - 1)
        kick[k] += float(np.sum(st.step_rad_s**2)) + 9 * st.noise_rad_s**2
    return steps, kick


def _compare(
    name: str,
    values: tuple[NDArray[np.int64], NDArray[np.float64]],
    res_t: NDArray[np.int64],
    q_s: NDArray[np.float64],
    cov: NDArray[np.float64],
) -> Comparison:
    """A recorded attitude series (epochs, quaternions) against the smoothed attitude."""
    t, v = values
    inside = (t >= res_t[0]) & (t <= res_t[-1])
    t, q = t[inside], v[inside, :4]
    est, _ = interpolate_attitude(res_t, q_s, t, method='LINEAR')
    k = np.clip(np.searchsorted(res_t, t), 0, len(res_t) - 1)
    return Comparison(name, t, attitude_error(q, est), cov[k])


def compare_with_plan(inputs: ReplayInputs) -> PlanComparison:
    """The relative navigation against the mission's guidance plan (impulses estimated)."""
    cfg = inputs.plan
    t, v = inputs.values(cfg.navigation)
    if v.shape[1] < 6:
        raise MissionConfigError(
            inputs.mission.path, f'[streams.{cfg.navigation}] field',
            'position and velocity (6 columns)', f'{v.shape[1]} columns',
        )  # fmt: skip
    inside = (t >= cfg.plan.epoch_utc_ns + round(cfg.plan.t1_s * 1e9)) & np.all(
        np.isfinite(v[:, :3]), axis=1
    )
    return compare_plan_to_flight(
        cfg.plan, t[inside], v[inside, :3], v[inside, 3:6],
        sigma_position_m=cfg.sigma_position_m, sigma_velocity_m_s=cfg.sigma_velocity_m_s,
        misexecution_fraction=cfg.misexecution_fraction,
        misexecution_angle_rad=np.radians(cfg.misexecution_angle_deg),
    )  # fmt: skip


REPLAY_STEPS = 6  # the steps run_replay announces to ``progress``


def run_replay(inputs: ReplayInputs, progress: Callable[[str], None] | None = None) -> ReplayResult:
    """Filter, smooth, predict, compare and find events (see the module docstring).

    ``progress`` is called with the name of each step as it begins.
    """
    from replay.pass_events import find_events

    step = progress or (lambda _msg: None)
    step('filter inputs')
    fi = filter_inputs(inputs)
    q0 = initial_attitude(fi)
    step('bias steps')
    steps, kick = bias_step_kicks(inputs, fi.t_ns)
    step('filter')
    rec = run_mekf(fi.t_ns, fi.gyro, fi.measurements, q0, settings=inputs.settings, bias_kick=kick)
    step('smoother')
    sm = rts_smooth(rec)
    step('prediction and comparisons')
    pred = prediction_provider(inputs)
    pred_q = None
    if pred is not None:
        pred_q = pred[1].attitude(fi.t_ns).body_from_gcrf_xyzw
    res = ReplayResult(inputs, fi, rec, sm, pred[0] if pred else None, pred_q, steps)
    res.predictor = pred[1] if pred else None
    cov = sm.p[:, :3, :3]
    if pred_q is not None:
        res.comparisons['prediction'] = Comparison(
            'prediction', fi.t_ns, attitude_error(pred_q, sm.q), cov
        )
    for key in ('truth', 'onboard'):
        name = (inputs.config.get('compare') or {}).get(key)
        if name and name in inputs.recorded:
            res.comparisons[key] = _compare(name, inputs.values(name), fi.t_ns, sm.q, cov)
    if 'reconstruct' in inputs.config:
        from replay.setpoint_solutions import solve_setpoints

        step('three-setpoint solutions')
        res.setpoints = solve_setpoints(inputs, fi.t_ns, sm)
        res.comparisons['three_setpoint'] = res.setpoints.comparison
    if inputs.plan is not None:
        step('plan comparison')
        res.plan = compare_with_plan(inputs)
    step('events')
    res.events, res.expected_outages = find_events(res)
    return res


__all__ = [
    'CHI2_3DOF_3SIGMA',
    'REPLAY_STEPS',
    'Comparison',
    'FilterInputs',
    'PlanSettings',
    'ReplayInputs',
    'ReplayResult',
    'SensorSpec',
    'attitude_error',
    'bias_step_kicks',
    'compare_with_plan',
    'filter_inputs',
    'find_bias_steps',
    'initial_attitude',
    'load_replay_inputs',
    'lvlh_cardan_angles',
    'prediction_provider',
    'reference_direction',
    'run_replay',
    'sorted_values',
]
