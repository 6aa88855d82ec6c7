"""The value types the replay's stages share: its inputs, the filter's inputs and its result.

They stand apart from ``pass_replay`` (which builds them) so that the stages reading them
(``pass_events``, ``setpoint_solutions``, the outputs) import no module that imports them back.

Frames: attitudes are ``body_from_gcrf`` scalar-last quaternions; times are UTC int64 ns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ingest.mission import Mission
from ingest.stream import Pass, Stream
from reconstruct.attitude_filter import FilterRecord, FilterSettings, Measurement
from reconstruct.attitude_smoother import SmoothedPass
from replay.analysis.attitude_comparison import Comparison
from replay.analysis.gyro_bias_steps import BiasStep
from replay.analysis.mission_tables import PlanSettings, SensorSpec
from replay.guidance.plan_comparison import PlanComparison
from replay.prediction.attitude_provider import AttitudeProvider
from sensors.orbit import OrbitSource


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
    # how each attitude stream was read (replay.analysis.attitude_streams.StreamConvention)
    conventions: dict[str, Any] = field(default_factory=dict, compare=False)
    # streams read in a sensor frame of /tf_static (replay.analysis.sensor_frames.Mounting)
    mountings: dict[str, Any] = field(default_factory=dict, compare=False)

    def values(self, name: str) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """``sorted_values`` of a stream, computed once (every stage reads the same arrays)."""
        if name not in self._values:
            self._values[name] = sorted_values(self.recorded[name])
        return self._values[name]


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
    measurements: list[Measurement]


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
    setpoints: Any = (
        None  # replay.analysis.setpoint_solutions.SetpointSolutions, with [reconstruct]
    )
    events: list = field(default_factory=list)
    expected_outages: list[dict] = field(default_factory=list)
    # per vector sensor (reconstruct.sensor_misalignment.Misalignment), and whether the
    # pass was filtered again with them taken out
    misalignments: dict[str, Any] = field(default_factory=dict)
    misalignment_applied: bool = False
    # per leg and slew of a timeline prediction (replay.analysis.timeline_comparison)
    legs: list[dict[str, Any]] = field(default_factory=list)
    # the onboard mode against the timeline's (replay.analysis.mode_comparison.ModeComparison)
    modes: Any = None


__all__ = ['FilterInputs', 'ReplayInputs', 'ReplayResult', 'sorted_values']
