"""Guidance plan files: a rendezvous transfer, its planner settings and its impulses.

A plan is read from TOML (what a user writes) or JSON (what ``marmotte plan`` writes; the same
fields plus the computed impulses). SI units, angles in degrees, epochs as UTC ISO strings;
the target orbit's epoch is time 0 of the linear models, every other date is an offset in
seconds from it (or an epoch). Documented in ``docs/guidance-plan.md``::

    [target]                       # the target's osculating orbit at its epoch
    epoch = "2026-03-01T00:00:00"  # UTC
    semi_major_axis_m = 6763e3
    eccentricity = 0.0052
    true_anomaly_deg = 0.0
    inclination_deg = 51.6         # optional (absolute orbits, non-linear reference)
    raan_deg = 0.0
    arg_perigee_deg = 0.0
    mu_m3_s2 = 3.986e14            # optional, default WGS84

    [start]
    offset_s = 7                   # or epoch = "…"
    state_lvlh = [-30e3, 0, 5e3, 8.51, 0, 0]   # m, m/s, the target's LVLH frame

    [end]
    offset_s = 2707
    state_lvlh = [-3.5e3, 0, -100, 0, 0, 0]
    box_lvlh = [40, 40, 40, 0.04, 0.04, 0.04]  # optional terminal box half-widths

    [navigation]                   # optional: the initial state's uncertainty ellipsoid
    semi_axes_lvlh = [2, 2, 2, 0.002, 0.002, 0.002]

    [planner]
    method = "rdv_dir"             # rdv_dir | rdv_ind2 | two_impulse
    impulses = 100                 # rdv_dir: dates, equally spaced, both ends included
    in_plane = true
    max_dv_component_m_s = 5.0     # optional (rdv_dir)

    [[impulse]]                    # impulses already planned (or written by ``marmotte plan``)
    offset_s = 7
    dv = [0.0, 0.0, 2.69]          # m/s
    frame = "lvlh"                 # lvlh | rsw

Errors name the file and the field.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ingest.atomic import atomic_output
from replay.guidance.impulse_planning import ImpulsePlan, TransferProblem
from replay.guidance.relative_motion import TargetOrbit, lvlh_from_rsw
from sensors.orbit import MU_EARTH
from sensors.timescales import utc_ns_from_iso

PLANNERS = ('rdv_dir', 'rdv_ind2', 'two_impulse')


#: The fields each table may hold.
_KEYS = {
    'target': {
        'epoch',
        'semi_major_axis_m',
        'eccentricity',
        'true_anomaly_deg',
        'inclination_deg',
        'raan_deg',
        'arg_perigee_deg',
        'mu_m3_s2',
    },
    'start': {'offset_s', 'epoch', 'state_lvlh'},
    'end': {'offset_s', 'epoch', 'state_lvlh', 'box_lvlh'},
    'navigation': {'semi_axes_lvlh'},
    'planner': {'method', 'impulses', 'in_plane', 'max_dv_component_m_s'},
    'impulse': {'offset_s', 'epoch', 'dv', 'frame'},
    'costs': {'l1_m_s', 'l2_m_s', 'method'},
}


class PlanError(ValueError):
    """A guidance plan file is invalid; the message names the file and the field."""


@dataclass(frozen=True)
class GuidancePlan:
    """A rendezvous transfer and its impulses.

    Attributes:
        epoch_utc_ns: The target orbit's epoch (time 0 of the models), UTC int64 ns.
        epoch_iso: The same, as written.
        orbit: The target's orbit.
        inclination_rad: Target orbit inclination (absolute states only).
        raan_rad: Right ascension of the ascending node.
        arg_perigee_rad: Argument of perigee.
        t1_s: Start, s after the epoch.
        tf_s: End, s after the epoch.
        x1_lvlh: Initial relative state (6,), m and m/s.
        xf_lvlh: Final relative state (6,).
        box_lvlh: Terminal box half-widths (6,), or ``None``.
        uncertainty_lvlh: Semi-axes of the initial uncertainty (6,), or ``None``.
        planner: Planner settings (method, impulses, in_plane, max_dv_component_m_s).
        impulses: The planned impulses, or ``None`` before planning.
    """

    epoch_utc_ns: int
    epoch_iso: str
    orbit: TargetOrbit
    inclination_rad: float
    raan_rad: float
    arg_perigee_rad: float
    t1_s: float
    tf_s: float
    x1_lvlh: NDArray[np.float64]
    xf_lvlh: NDArray[np.float64]
    box_lvlh: NDArray[np.float64] | None = None
    uncertainty_lvlh: NDArray[np.float64] | None = None
    planner: dict[str, Any] = field(default_factory=dict)
    impulses: ImpulsePlan | None = None

    def problem(self) -> TransferProblem:
        """The transfer as the planners take it."""
        return TransferProblem(
            self.orbit,
            self.t1_s,
            self.tf_s,
            self.x1_lvlh,
            self.xf_lvlh,
            in_plane=bool(self.planner.get('in_plane', True)),
        )

    def with_impulses(self, impulses: ImpulsePlan) -> GuidancePlan:
        """The same plan with its impulses set."""
        return GuidancePlan(**{**self.__dict__, 'impulses': impulses})

    def offset_s(self, t_utc_ns: NDArray[np.int64]) -> NDArray[np.float64]:
        """Seconds after the plan's epoch of UTC epochs (int64 ns)."""
        return (np.asarray(t_utc_ns, dtype=np.int64) - self.epoch_utc_ns) * 1e-9

    def as_dict(self) -> dict[str, Any]:
        """The plan as the JSON file holds it (SI, degrees, offsets in s)."""
        out: dict[str, Any] = {
            'target': {
                'epoch': self.epoch_iso,
                'semi_major_axis_m': self.orbit.a_m,
                'eccentricity': self.orbit.e,
                'true_anomaly_deg': float(np.degrees(self.orbit.nu0_rad)),
                'inclination_deg': float(np.degrees(self.inclination_rad)),
                'raan_deg': float(np.degrees(self.raan_rad)),
                'arg_perigee_deg': float(np.degrees(self.arg_perigee_rad)),
                'mu_m3_s2': self.orbit.mu,
            },
            'start': {'offset_s': self.t1_s, 'state_lvlh': self.x1_lvlh.tolist()},
            'end': {'offset_s': self.tf_s, 'state_lvlh': self.xf_lvlh.tolist()},
            'planner': dict(self.planner),
        }
        if self.box_lvlh is not None:
            out['end']['box_lvlh'] = self.box_lvlh.tolist()
        if self.uncertainty_lvlh is not None:
            out['navigation'] = {'semi_axes_lvlh': self.uncertainty_lvlh.tolist()}
        if self.impulses is not None:
            out['impulse'] = [
                {'offset_s': float(t), 'dv': dv.tolist(), 'frame': 'lvlh'}
                for t, dv in zip(self.impulses.t_s, self.impulses.dv_lvlh, strict=True)
            ]
            out['costs'] = {
                'l1_m_s': self.impulses.cost_l1,
                'l2_m_s': self.impulses.cost_l2,
                'method': self.impulses.method,
            }
        return out


def _get(
    table: dict, key: str, where: str, kind: type | tuple[type, ...], default: Any = ...
) -> Any:
    if key not in table:
        if default is ...:
            msg = f'{where}.{key}: missing (required)'
            raise PlanError(msg)
        return default
    value = table[key]
    if (isinstance(value, bool) and kind is not bool) or not isinstance(value, kind):
        msg = f'{where}.{key}: expected {getattr(kind, "__name__", kind)}, found {value!r}'
        raise PlanError(msg)
    return value


def _vector(table: dict, key: str, where: str, size: int, default: Any = ...) -> NDArray | None:
    value = _get(table, key, where, list, default)
    if value is None:
        return None
    if len(value) != size or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        msg = f'{where}.{key}: expected {size} numbers, found {value!r}'
        raise PlanError(msg)
    out = np.array(value, dtype=np.float64)
    if not np.all(np.isfinite(out)):
        msg = f'{where}.{key}: expected finite numbers, found {value!r}'
        raise PlanError(msg)
    return out


def _date(table: dict, where: str, epoch_ns: int) -> float:
    if 'offset_s' in table and 'epoch' in table:
        msg = f'{where}: give offset_s or epoch, not both'
        raise PlanError(msg)
    if 'epoch' in table:
        try:
            return (utc_ns_from_iso(_get(table, 'epoch', where, str)) - epoch_ns) * 1e-9
        except ValueError as exc:
            msg = f'{where}.epoch: expected an ISO UTC date, found {table["epoch"]!r}'
            raise PlanError(msg) from exc
    return float(_get(table, 'offset_s', where, int | float))


def plan_from_dict(data: dict[str, Any], source: str = '<plan>') -> GuidancePlan:
    """Validate a plan's tables; errors name ``source`` and the field."""
    try:
        return _plan_from_dict(data)
    except PlanError as exc:
        msg = f'{source}: {exc}'
        raise PlanError(msg) from None


def _plan_from_dict(data: dict[str, Any]) -> GuidancePlan:
    known = set(_KEYS) | {'primer', 'check', 'planner_notes'}
    for key in data:
        if key not in known:
            msg = f'{key}: unknown table (expected one of {", ".join(sorted(known))})'
            raise PlanError(msg)
    for name in ('target', 'start', 'end'):
        if not isinstance(data.get(name), dict):
            msg = f'[{name}]: missing table'
            raise PlanError(msg)
    for name, keys in _KEYS.items():
        tables = data.get(name, {})
        for k, table in enumerate(tables if isinstance(tables, list) else [tables]):
            if not isinstance(table, dict):
                msg = f'[{name}]: expected a table, found {table!r}'
                raise PlanError(msg)
            for key in table:
                if key not in keys:
                    where = f'[[{name}]] #{k + 1}' if isinstance(tables, list) else f'[{name}]'
                    msg = (
                        f'{where}.{key}: unknown field (expected one of {", ".join(sorted(keys))})'
                    )
                    raise PlanError(msg)
    tgt = data['target']
    epoch_iso = _get(tgt, 'epoch', '[target]', str)
    try:
        epoch_ns = utc_ns_from_iso(epoch_iso)
    except ValueError as exc:
        msg = f'[target].epoch: expected an ISO UTC date, found {epoch_iso!r}'
        raise PlanError(msg) from exc
    a = float(_get(tgt, 'semi_major_axis_m', '[target]', int | float))
    e = float(_get(tgt, 'eccentricity', '[target]', int | float))
    if a <= 0 or not 0 <= e < 1:
        msg = f'[target]: expected semi_major_axis_m > 0 and 0 ≤ eccentricity < 1, found {a}, {e}'
        raise PlanError(msg)
    orbit = TargetOrbit(
        a,
        e,
        float(np.radians(_get(tgt, 'true_anomaly_deg', '[target]', int | float, 0.0))),
        float(_get(tgt, 'mu_m3_s2', '[target]', int | float, MU_EARTH)),
    )
    t1 = _date(data['start'], '[start]', epoch_ns)
    tf = _date(data['end'], '[end]', epoch_ns)
    if not tf > t1:
        msg = f'[end]: expected a date after [start], found {tf} s ≤ {t1} s'
        raise PlanError(msg)
    nav = data.get('navigation', {})
    planner = dict(data.get('planner', {}))
    method = _get(planner, 'method', '[planner]', str, 'rdv_dir')
    if method not in PLANNERS:
        msg = f'[planner].method: expected one of {", ".join(PLANNERS)}, found {method!r}'
        raise PlanError(msg)
    n = _get(planner, 'impulses', '[planner]', int, 100)
    if n < 2:
        msg = f'[planner].impulses: expected at least 2, found {n}'
        raise PlanError(msg)
    _get(planner, 'in_plane', '[planner]', bool, True)
    planner['method'], planner['impulses'] = method, n
    impulses = None
    if 'impulse' in data:
        rows = data['impulse']
        if not isinstance(rows, list):
            msg = '[[impulse]]: expected an array of tables'
            raise PlanError(msg)
        ts, dvs = [], []
        for k, row in enumerate(rows):
            where = f'[[impulse]] #{k + 1}'
            ts.append(_date(row, where, epoch_ns))
            dv = _vector(row, 'dv', where, 3)
            frame = _get(row, 'frame', where, str, 'lvlh')
            if frame not in ('lvlh', 'rsw'):
                msg = f'{where}.frame: expected lvlh or rsw, found {frame!r}'
                raise PlanError(msg)
            if frame == 'rsw':
                dv = lvlh_from_rsw(np.concatenate([np.zeros(3), dv]))[3:]
            dvs.append(dv)
        order = np.argsort(ts, kind='stable')
        impulses = ImpulsePlan(
            np.array(ts)[order],
            np.array(dvs).reshape(-1, 3)[order],
            str(data.get('costs', {}).get('method', 'file')),
        )
    return GuidancePlan(
        epoch_ns,
        epoch_iso,
        orbit,
        float(np.radians(_get(tgt, 'inclination_deg', '[target]', int | float, 51.6))),
        float(np.radians(_get(tgt, 'raan_deg', '[target]', int | float, 0.0))),
        float(np.radians(_get(tgt, 'arg_perigee_deg', '[target]', int | float, 0.0))),
        t1,
        tf,
        _vector(data['start'], 'state_lvlh', '[start]', 6),
        _vector(data['end'], 'state_lvlh', '[end]', 6),
        _vector(data['end'], 'box_lvlh', '[end]', 6, None),
        _vector(nav, 'semi_axes_lvlh', '[navigation]', 6, None) if nav else None,
        planner,
        impulses,
    )


def read_plan(path: Path | str) -> GuidancePlan:
    """Read a plan from TOML or JSON (by content: JSON starts with ``{``)."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        msg = f'{path}: cannot read ({exc.strerror})'
        raise PlanError(msg) from exc
    try:
        data = json.loads(text) if text.lstrip().startswith('{') else tomllib.loads(text)
    except json.JSONDecodeError as exc:
        msg = f'{path}: line {exc.lineno}: invalid JSON ({exc.msg})'
        raise PlanError(msg) from exc
    except tomllib.TOMLDecodeError as exc:
        msg = f'{path}: invalid TOML ({exc})'
        raise PlanError(msg) from exc
    return plan_from_dict(data, str(path))


def write_plan_json(plan: GuidancePlan, path: Path | str) -> Path:
    """Write the plan as JSON, atomically."""
    path = Path(path)
    with atomic_output(path, 'w') as handle:
        handle.write(json.dumps(plan.as_dict(), indent=2) + '\n')
    return path


__all__ = [
    'PLANNERS',
    'GuidancePlan',
    'PlanError',
    'plan_from_dict',
    'read_plan',
    'write_plan_json',
]
