"""The ``rendezvous`` scenario: an ATV-like homing, with relative navigation and its plan.

The chaser homes from 30 km behind and 5 km above the target to a hold point 3.5 km behind
it in 2700 s, on three impulses planned by RDV-DIR (minimum L1, N = 100) over the
Yamanaka–Ankersen model: the case of Kara-Zaitri's thesis (``../shared/docs/rendezvous.md``).
The relative trajectory is flown with that same linear model, so that what departs from the
plan is the execution alone: a planted mis-executed impulse (an under-burn of one of them).

The chaser holds the target's LVLH attitude (nadir law on the target's orbit, with the
limit cycle of the ``leo`` scenario) and carries a gyro, sun sensors and a star tracker, and
an onboard estimate. Relative navigation (``/relative_navigation``, 1 Hz) is the custom
``marmotte_msgs/msg/RelativeNavigation``: position and velocity of the chaser in the target's
LVLH frame (m, m/s; velocity in the rotating frame) with their 1σ, whose definition is
embedded in the log like any other. The plan is written beside the pass as
``<stem>.plan.json`` (what ``marmotte plan`` writes) and named by the mission file.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ingest.fixed_encoding import encode_stamped, member_columns
from replay.guidance.impulse_planning import ImpulsePlan, rdv_dir
from replay.guidance.plan_comparison import propagate_plan
from replay.guidance.plan_files import GuidancePlan, plan_from_dict
from replay.shared.custom_messages import RELATIVE_NAVIGATION, typestore_with_custom_types
from replay.simulation.pass_simulation import (
    LeoScenario,
    PlantedTruth,
    sample_grid,
    simulate_attitude_sensors,
)


@dataclass(frozen=True)
class RendezvousScenario(LeoScenario):
    """The ``rendezvous`` scenario's parameters (the attitude part as in ``leo``)."""

    start: str = '2026-03-01T00:00:00Z'
    duration_s: float = 2710.0
    a_m: float = 6763e3
    e: float = 0.0052
    i_deg: float = 51.6
    raan_deg: float = 40.0
    sensors: tuple[str, ...] = ('gyro', 'sun', 'star_tracker', 'onboard')
    # the transfer (s after the start, LVLH m and m/s)
    transfer_start_s: float = 7.0
    transfer_end_s: float = 2707.0
    x1_lvlh: tuple[float, ...] = (-30e3, 0.0, 5e3, 8.51, 0.0, 0.0)
    xf_lvlh: tuple[float, ...] = (-3.5e3, 0.0, -100.0, 0.0, 0.0, 0.0)
    box_lvlh: tuple[float, ...] = (40.0, 40.0, 40.0, 0.04, 0.04, 0.04)
    relnav_rate_hz: float = 1.0
    relnav_sigma_m: float = 0.5
    relnav_sigma_m_s: float = 0.005
    # planted anomalies
    bias_step_s: float = 1500.0
    star_dropout_s: tuple[float, float] = (2000.0, 2120.0)
    misexecuted_impulse: int = 2  # 1-based, among the planned impulses
    misexecution_factor: float = 0.9  # executed / planned magnitude
    planted: tuple[str, ...] = ('misexecuted_impulse',)

    name: ClassVar[str] = 'rendezvous'
    anomalies: ClassVar[tuple[str, ...]] = (
        'bias_step',
        'star_tracker_dropout',
        'misexecuted_impulse',
    )

    def plan(self) -> GuidancePlan:
        """The guidance plan with its RDV-DIR impulses (the target's orbit at the start)."""
        plan = plan_from_dict(
            {
                'target': {
                    'epoch': self.start.rstrip('Z'),
                    'semi_major_axis_m': self.a_m,
                    'eccentricity': self.e,
                    'true_anomaly_deg': 0.0,
                    'inclination_deg': self.i_deg,
                    'raan_deg': self.raan_deg,
                    'arg_perigee_deg': 0.0,
                },
                'start': {'offset_s': self.transfer_start_s, 'state_lvlh': list(self.x1_lvlh)},
                'end': {
                    'offset_s': self.transfer_end_s,
                    'state_lvlh': list(self.xf_lvlh),
                    'box_lvlh': list(self.box_lvlh),
                },
                'planner': {'method': 'rdv_dir', 'impulses': 100},
            },
            f'<{self.name} scenario>',
        )
        return plan.with_impulses(rdv_dir(plan.problem(), 100).significant())


def simulate_rendezvous(
    sc: RendezvousScenario, store: Any = None
) -> tuple[list[tuple[str, str, NDArray, NDArray, str]], PlantedTruth, GuidancePlan]:
    """Attitude sensors and relative navigation; returns the channels, the truth and the plan."""
    store = store or typestore_with_custom_types()
    channels, truth = simulate_attitude_sensors(sc, store)
    plan = sc.plan()
    imp = plan.impulses
    factors = np.ones(imp.t_s.size)
    if 'misexecuted_impulse' in sc.planted:
        k = sc.misexecuted_impulse - 1
        if not 0 <= k < imp.t_s.size:
            msg = f'simulate: expected an impulse among 1..{imp.t_s.size}, found {sc.misexecuted_impulse}'
            raise ValueError(msg)
        factors[k] = sc.misexecution_factor
        truth.anomalies['misexecuted_impulse'] = {
            't_ns': plan.epoch_utc_ns + round(float(imp.t_s[k]) * 1e9),
            'impulse': sc.misexecuted_impulse,
            'planned_dv_lvlh': imp.dv_lvlh[k].tolist(),
            'factor': sc.misexecution_factor,
        }
    flown = ImpulsePlan(imp.t_s, imp.dv_lvlh * factors[:, None], 'flown')
    t = sample_grid(sc.t0_ns, sc.duration_s, sc.relnav_rate_hz)
    t_s = plan.offset_s(t)
    t, t_s = t[t_s >= plan.t1_s], t_s[t_s >= plan.t1_s]
    state = propagate_plan(plan.orbit, plan.t1_s, plan.x1_lvlh, flown, t_s)
    rng = np.random.default_rng(sc.seed + 1)
    pos = state[:, :3] + rng.normal(0.0, sc.relnav_sigma_m, (t.size, 3))
    vel = state[:, 3:] + rng.normal(0.0, sc.relnav_sigma_m_s, (t.size, 3))
    cols = {
        **member_columns('position', pos),
        **member_columns('velocity', vel),
        'sigma_position': np.full(t.size, sc.relnav_sigma_m),
        'sigma_velocity': np.full(t.size, sc.relnav_sigma_m_s),
    }
    rows = encode_stamped(store.fielddefs, RELATIVE_NAVIGATION, t, cols, 'target_lvlh')
    channels.append(('/relative_navigation', RELATIVE_NAVIGATION, t, rows, 'target_lvlh'))
    channels.append(_truth_relative(store, t, state))
    return channels, truth, plan


def _truth_relative(store: Any, t: NDArray[np.int64], state: NDArray[np.float64]) -> tuple:
    cols = {
        **member_columns('position', state[:, :3]),
        **member_columns('velocity', state[:, 3:]),
        'sigma_position': np.zeros(t.size),
        'sigma_velocity': np.zeros(t.size),
    }
    rows = encode_stamped(store.fielddefs, RELATIVE_NAVIGATION, t, cols, 'target_lvlh')
    return ('/truth/relative_state', RELATIVE_NAVIGATION, t, rows, 'target_lvlh')


def rendezvous_mission_extra(sc: RendezvousScenario, plan_file: str) -> str:
    """The mission-file tables of the relative navigation and the plan."""
    return f"""[streams.relnav]
topic = "/relative_navigation"
field = ["position", "velocity"]
frame = "target_lvlh"

[plan]
file = "{plan_file}"
navigation = "relnav"
sigma_position_m = {sc.relnav_sigma_m}
sigma_velocity_m_s = {sc.relnav_sigma_m_s}
"""


__all__ = ['RendezvousScenario', 'rendezvous_mission_extra', 'simulate_rendezvous']
