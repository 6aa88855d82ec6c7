"""Simulated passes written to disk: the log (MCAP, ROS 1 or ROS 2 bag), its mission file, the truth.

``write_pass`` builds a scenario by name (``leo``, ``hipparcos``, ``rendezvous``) and
``write_scenario`` writes any scenario object; ``write_leo_series`` writes a series of passes
on one orbit for the archive and the trend.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ingest.atomic import atomic_output
from replay.guidance.plan_files import write_plan_json
from replay.shared.custom_messages import typestore_with_custom_types
from replay.simulation.hipparcos_scenario import HipparcosScenario, simulate_hipparcos
from replay.simulation.mode_channel import MODE_RATE_HZ, mode_channel
from replay.simulation.pass_simulation import (
    SCENARIOS,
    LeoScenario,
    PlantedTruth,
    sample_grid,
    simulate_attitude_sensors,
)
from replay.simulation.rendezvous_scenario import (
    RendezvousScenario,
    rendezvous_mission_extra,
    simulate_rendezvous,
)
from replay.simulation.scenario_mission import leo_mission_toml, mission_toml


def write_pass(
    scenario: str,
    out: Path | str,
    *,
    fmt: str = 'mcap',
    planted: tuple[str, ...] | None = None,
    duration_s: float | None = None,
    seed: int | None = None,
    progress: Callable[[str], None] | None = None,
    three_setpoint: bool = False,
) -> tuple[Path, Path, PlantedTruth]:
    """Simulate a scenario and write the pass, its mission file and what was planted.

    The ``rendezvous`` scenario also writes its guidance plan, ``<stem>.plan.json``.

    Args:
        scenario: ``leo``, ``hipparcos`` or ``rendezvous``.
        out: The pass to write (``.mcap``, ``.bag``, or a ROS 2 bag directory).
        fmt: ``mcap`` (ROS 2 CDR in MCAP), ``rosbag1`` or ``rosbag2``.
        planted: Anomalies among the scenario's ``anomalies`` (default: leo a bias step,
            rendezvous a mis-executed impulse).
        duration_s: Pass length (default 90 min).
        seed: Random seed.
        progress: Called with the name of each step as it begins.
        three_setpoint: ``leo`` only: a side two-axis sun sensor and a ``[reconstruct]`` law
            of three geometric setpoints (Earth roll, pitch, the Sun's azimuth) fed to the
            filter.

    Returns:
        The pass, the mission file (``<stem>.mission.toml`` beside it) and the planted truth
        (also written as ``<stem>.planted.json``).
    """
    classes = {'leo': LeoScenario, 'hipparcos': HipparcosScenario, 'rendezvous': RendezvousScenario}
    if scenario not in classes:
        msg = f'simulate: expected a scenario among {", ".join(SCENARIOS)}, found {scenario!r}'
        raise ValueError(msg)
    cls = classes[scenario]
    kwargs: dict = {}
    if planted is not None:
        unknown = [a for a in planted if a not in cls.anomalies]
        if unknown:
            msg = f'simulate {scenario}: expected anomalies among {", ".join(cls.anomalies)}, found {", ".join(unknown)}'
            raise ValueError(msg)
        kwargs['planted'] = tuple(planted)
    if duration_s is not None:
        if not (np.isfinite(duration_s) and 1.0 <= duration_s <= 30 * 86400):
            msg = f'simulate {scenario}: expected a duration from 1 s to 30 days, found {duration_s!r} s'
            raise ValueError(msg)
        kwargs['duration_s'] = float(duration_s)
    if seed is not None:
        kwargs['seed'] = int(seed)
    if three_setpoint:
        if cls is not LeoScenario:
            msg = f'simulate {scenario}: --three-setpoint is a leo option, found {scenario}'
            raise ValueError(msg)
        kwargs['sensors'] = (*LeoScenario().sensors, 'side_sun')
    sc = cls(**kwargs)
    spans = sc.anomaly_spans_s()
    outside = [a for a in sc.planted if a in spans and not spans[a][1] < sc.duration_s]
    if outside and planted is not None:
        a = outside[0]
        msg = (
            f'simulate {scenario}: {a} is planted at {spans[a][0]:g} s, outside the '
            f'{sc.duration_s:g} s pass: expected --duration above {spans[a][1]:g} s, or --plant without it'
        )
        raise ValueError(msg)
    if outside:  # the default anomalies: only those the pass holds
        sc = dataclasses.replace(sc, planted=tuple(a for a in sc.planted if a not in outside))
    return write_scenario(sc, out, fmt=fmt, progress=progress)


def _parameters(sc: object) -> dict:
    """The scenario's parameters as JSON can hold them (a flown attitude provider by its name)."""
    flown = getattr(sc, 'flown', None)
    if flown is None:
        return asdict(sc)
    doc = asdict(dataclasses.replace(sc, flown=None))
    doc['flown'] = type(flown).__name__
    return doc


def write_scenario(
    sc: LeoScenario,
    out: Path | str,
    *,
    fmt: str = 'mcap',
    progress: Callable[[str], None] | None = None,
) -> tuple[Path, Path, PlantedTruth]:
    """``write_pass`` for a scenario object (any parameters: a series of passes, a study)."""
    step = progress or (lambda _msg: None)
    out = Path(out)
    stem = out.name.split('.')[0]
    step('simulate the sensors')
    store = typestore_with_custom_types()
    if isinstance(sc, RendezvousScenario):
        channels, truth, plan = simulate_rendezvous(sc, store)
        plan_file = write_plan_json(plan, out.parent / f'{stem}.plan.json')
        mission_text = mission_toml(
            sc,
            'ATV-like homing: gyro, sun sensors, star tracker, relative navigation, RDV-DIR plan',
            rendezvous_mission_extra(sc, plan_file.name),
        )
    elif isinstance(sc, HipparcosScenario):
        channels, truth = simulate_hipparcos(sc, store)
        mission_text = mission_toml(
            sc, 'Hipparcos-like scanner: Bois torques, gas jets, gyro, sun sensors, star tracker'
        )
    else:
        channels, truth = simulate_attitude_sensors(sc, store)
        if sc.flown is not None:
            t_mode = sample_grid(sc.t0_ns, sc.duration_s, MODE_RATE_HZ)
            channel = mode_channel(sc.flown, t_mode, store)
            channels += [channel] if channel is not None else []
        mission_text = leo_mission_toml(sc)
    step(f'write the {fmt} pass')
    if fmt == 'mcap':
        from ingest.mcap_writer import open_mcap_writer

        with open_mcap_writer(out) as writer:
            for topic, msgtype, log_ns, rows, _ in channels:
                cid = writer.add_channel(
                    topic, msgtype, store.generate_msgdef(msgtype, ros_version=2)[0]
                )
                order = np.argsort(log_ns, kind='stable')
                writer.add_messages(cid, log_ns[order], rows[order])
    elif fmt in ('rosbag1', 'rosbag2'):
        from ingest.bag_writers import write_rosbag1, write_rosbag2

        records = [
            (topic, msgtype, int(t), row.tobytes())
            for topic, msgtype, log_ns, rows, _ in channels
            for t, row in zip(log_ns, rows, strict=True)
        ]
        (write_rosbag1 if fmt == 'rosbag1' else write_rosbag2)(out, records, store=store)
    else:
        msg = f'simulate: expected a format among mcap, rosbag1, rosbag2, found {fmt!r}'
        raise ValueError(msg)
    mission = out.parent / f'{stem}.mission.toml'
    with atomic_output(mission, 'w') as handle:
        handle.write(mission_text)
    with atomic_output(out.parent / f'{stem}.planted.json', 'w') as handle:
        json.dump({**asdict(truth), 'scenario_parameters': _parameters(sc)}, handle, indent=2)
    return out, mission, truth


def write_leo_series(
    out_dir: Path | str,
    count: int,
    *,
    duration_s: float = 1200.0,
    interval_s: float = 6 * 3600.0,
    bias_drift_rad_s: tuple[float, float, float] = (2e-6, -1e-6, 5e-7),
    seed: int = 100,
) -> tuple[list[Path], Path, list[list[float]]]:
    """A series of clean ``leo`` passes on one orbit, the gyro bias drifting from pass to pass.

    Pass k starts ``k · interval_s`` after the first and its gyro bias is the scenario's plus
    ``k · bias_drift_rad_s``: what a trend across an archive should show.

    Returns:
        The passes (``leo_000.mcap`` …), the series' mission file (``series.mission.toml``,
        valid for every pass) and each pass's true initial bias (rad/s).
    """
    out_dir = Path(out_dir)
    first = LeoScenario()
    t0 = first.t0_ns
    passes, biases = [], []
    for k in range(count):
        # whole seconds of UTC (the series' passes start on the second, no leap second met)
        start = datetime.fromtimestamp(t0 // 10**9 + round(k * interval_s), UTC).strftime(
            '%Y-%m-%dT%H:%M:%SZ'
        )
        bias = tuple(
            float(b + k * d) for b, d in zip(first.gyro_bias, bias_drift_rad_s, strict=True)
        )
        sc = LeoScenario(
            start=start, duration_s=duration_s, gyro_bias=bias, planted=(), seed=seed + k,
            elements_epoch=first.start,
        )  # fmt: skip
        path, mission, _ = write_scenario(sc, out_dir / f'leo_{k:03d}.mcap')
        passes.append(path)
        biases.append(list(bias))
        if k == 0:
            series_mission = out_dir / 'series.mission.toml'
            with atomic_output(series_mission, 'w') as handle:
                handle.write(mission.read_text())
    return passes, series_mission, biases


__all__ = ['write_leo_series', 'write_pass', 'write_scenario']
