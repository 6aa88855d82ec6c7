"""The tables of a mission file that the replay reads, checked: each mistake names the key.

- ``[filter]`` and ``[filter.sensors.NAME]``: the gyro, the noise model, and each sensor the
  filter uses (``SensorSpec``): a unit vector, two dihedral angles of one target, or a
  quaternion, with its noise, target, boresight, exclusions and field of view;
- ``[plan]``: a guidance plan and the relative navigation to compare with it
  (``PlanSettings``);
- ``[prediction]``: the attitude the mission predicts, as a provider: a law (nadir, LVLH,
  QSW, inertial), Bois's analytic theory, or an AEM file;
- ``reference_direction``: the GCRF direction a sensor's target is in.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ingest.errors import MissionConfigError
from ingest.mission import Mission
from reconstruct.attitude_filter import FilterSettings
from replay.analysis.mission_keys_filter import TARGETS
from replay.guidance.plan_files import GuidancePlan, read_plan
from replay.prediction.attitude_laws import InertialLaw, LocalOrbitalLaw, nadir_pointing
from replay.prediction.attitude_provider import AttitudeProvider
from sensors.dihedral_pair import DihedralPair
from sensors.orbit import OrbitSource
from sensors.scene import Scene
from sensors.targets import MagneticFieldTarget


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
        roll_sigma: For ``quaternion``: 1σ about ``boresight``, rad (``sigma`` is then the 1σ
            across it): a star tracker's error covariance is this anisotropic.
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
    roll_sigma: float | None = None

    def quaternion_covariance(self) -> NDArray[np.float64]:
        """A quaternion sensor's error covariance in body axes, rad² (3, 3)."""
        if self.roll_sigma is None:
            return np.eye(3) * self.sigma**2
        b = np.asarray(self.boresight, dtype=np.float64)
        b = b / np.linalg.norm(b)
        along = np.outer(b, b)
        return self.sigma**2 * (np.eye(3) - along) + self.roll_sigma**2 * along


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


def plan_settings(mission: Mission) -> PlanSettings | None:
    """The ``[plan]`` table, or None without one."""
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


def sensor_specs(mission: Mission) -> tuple[str, tuple[SensorSpec, ...], FilterSettings]:
    """The ``[filter]`` table: the gyro's stream, the sensors, the noise model."""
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
        'reinit_after_s',
        'lockout_s',
        'initial_scale_sigma',
        'initial_misalignment_sigma',
    }
    switches = {'scale_factor', 'misalignment', 'estimate_misalignment'}
    for key in switches & set(table):
        if not isinstance(table[key], bool):
            raise MissionConfigError(path, f'[filter] {key}', 'true or false', repr(table[key]))
    known |= switches
    # read by the replay's filter inputs, not by the filter (``reconstruct.gyro_sampling``)
    outside = {'gyro', 'gyro_sample', 'sensors'}
    for key in table:
        if key not in known | outside:
            raise MissionConfigError(
                path, f'[filter] {key}', f'one of {sorted(known | outside)}', repr(key)
            )
    values = {k: table[k] if k in switches else float(table[k]) for k in known if k in table}
    if values.get('lockout_s') == 0.0:
        values['lockout_s'] = None  # 0: no lock-out test
    settings = FilterSettings(**values)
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
        _check_kind_keys(t, kind, target, path, where)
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
                _roll_sigma(t, kind, path, where),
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
    'roll_sigma',
}  # fmt: skip


#: Keys that mean something for one kind of sensor only: elsewhere they would be ignored.
_KIND_ONLY = {
    'target': ('vector', 'dihedral_pair'),
    'eclipses': ('vector', 'dihedral_pair'),
    'disturbance_threshold': ('vector',),
    'sensitive_axes': ('dihedral_pair',),
    'zero_references': ('dihedral_pair',),
}


def _check_kind_keys(t: dict, kind: str, target: str | None, path: Path, where: str) -> None:
    """A key the sensor's kind (or target) does not use is an error, not silence."""
    for key, kinds in _KIND_ONLY.items():
        if key in t and kind not in kinds:
            raise MissionConfigError(
                path, f'{where} {key}', f'no {key} on a {kind} sensor (only on {" or ".join(kinds)})',
                repr(t[key]),
            )  # fmt: skip
    if 'direction' in t and target != 'direction':
        raise MissionConfigError(
            path, f'{where} direction', 'a direction only with target = "direction"',
            f'{t["direction"]!r} with target {target!r}',
        )  # fmt: skip


def _roll_sigma(t: dict, kind: str, path: Path, where: str) -> float | None:
    """A quaternion sensor's ``roll_sigma``, checked (it needs a boresight)."""
    if 'roll_sigma' not in t:
        return None
    value = t['roll_sigma']
    if kind != 'quaternion':
        raise MissionConfigError(
            path, f'{where} roll_sigma', 'no roll_sigma but on a quaternion sensor', repr(value)
        )
    if not isinstance(value, int | float) or value <= 0:
        raise MissionConfigError(
            path, f'{where} roll_sigma', 'a positive number (rad)', repr(value)
        )
    if 'boresight' not in t:
        raise MissionConfigError(path, f'{where} boresight', 'a boresight for roll_sigma', 'none')
    return float(value)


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


def prediction_provider(
    mission: Mission, orbit: OrbitSource
) -> tuple[str, AttitudeProvider] | None:
    """The ``[prediction]`` law or file as an attitude provider (``None`` without one)."""
    table = mission.raw.get('prediction')
    if not table:
        return None
    path = mission.path
    if 'timeline' in table:
        from replay.analysis.timeline_plan import read_timeline

        def leg_law(leg: dict[str, Any], where: str) -> AttitudeProvider:
            return law_provider(leg, path.parent / table['timeline'], where, orbit)[1]

        return 'timeline', read_timeline(path.parent / table['timeline'], orbit, leg_law)
    return law_provider(table, path, '[prediction] law', orbit)


def law_provider(
    table: dict[str, Any], path: Path, where: str, orbit: OrbitSource
) -> tuple[str, AttitudeProvider]:
    """(name, provider) of a law table (``law`` and its keys, or ``aem = FILE`` beside ``path``)."""
    law = table.get('law')
    from scipy.spatial.transform import Rotation

    offset = Rotation.from_quat(table.get('body_from_local', [0.0, 0.0, 0.0, 1.0]))
    if law == 'nadir':
        return 'nadir', nadir_pointing(orbit, offset)
    if law in ('lvlh', 'qsw'):
        return law, LocalOrbitalLaw(orbit, law, offset)
    if law == 'inertial':
        q = np.asarray(table.get('body_from_gcrf', []), dtype=object)
        ok = q.shape == (4,) and all(isinstance(v, int | float) and np.isfinite(v) for v in q)
        if not ok or abs(np.linalg.norm(q.astype(float)) - 1.0) > 1e-6:
            raise MissionConfigError(
                path, f'{where.removesuffix(" law")} body_from_gcrf', 'a unit quaternion x, y, z, w',
                repr(table.get('body_from_gcrf')),
            )  # fmt: skip
        return 'inertial', InertialLaw(Rotation.from_quat(q.astype(float)))
    if law == 'bois':
        return 'bois', _bois_prediction(table, path)
    if 'aem' in table:
        from replay.ccsds.aem import read_aem
        from replay.prediction.attitude_provider import AemAttitude

        return 'aem', AemAttitude(read_aem(path.parent / table['aem']))
    raise MissionConfigError(
        path,
        where,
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

    from replay.prediction.bois_theory import HIPPARCOS_TORQUE, BoisTheory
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


__all__ = [
    'TARGETS',
    'PlanSettings',
    'SensorSpec',
    'plan_settings',
    'prediction_provider',
    'reference_direction',
    'sensor_specs',
]
