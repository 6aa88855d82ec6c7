"""The onboard mode channel against the modes a timeline plans: which transition flew late, which mode was never reached.

The mission names the channel and, for integer codes, their names::

    [compare]
    mode = "aocs_mode"                        # a [streams.*] name: one field, codes or text
    mode_codes = { SAFE = 0, NADIR = 1, STARE = 2 }

Each timeline leg may name its mode (``mode = "NADIR"``) and the ``[slew]`` table the mode
slews fly in; without one, a slew flies in the mode of the leg it leads into (the mode is
commanded when the slew starts). Legs without a mode are not compared.

- **Planned**: runs of the planned mode (consecutive legs of one mode merged), each from its
  planned start.
- **Flown**: runs of the channel's value, each from the first sample carrying it. The change
  happened between that sample and the one before: that interval is the transition's
  ``resolution_s``.
- **Transitions**: for each planned change into mode M at P, the first flown change into M
  after the previous planned change and before the planned run ends (plus the threshold). Its
  delay beyond ``[events] transition_late_s`` plus its resolution is a ``mode_late`` event
  (warning; early when negative); none is a ``mode_missing`` event (alarm).
- **Unplanned modes**: a flown run of a mode that no planned run within the threshold of it
  carries (a safe mode entered, a code the plan does not know) is a ``mode_unplanned`` event
  (alarm), however short.
- **The coding checked against the data**: if no planned mode appears in the channel at all,
  the names and the channel's values do not speak the same language (codes undeclared, other
  names): one ``convention_mismatch`` event (warning) listing both, and no mode events.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ingest.errors import MissionConfigError
from replay.prediction.attitude_timeline import AttitudeTimeline
from replay.shared.events import Event, Severity
from sensors.timescales import utc_text

if TYPE_CHECKING:
    from ingest.mission import Mission
    from ingest.stream import Pass, Stream
    from replay.analysis.replay_types import ReplayResult

#: Flown runs listed in the summary at most (a flickering channel would list thousands).
MAX_RUNS_LISTED = 500


@dataclass(frozen=True)
class ModeRun:
    """A span of one mode, UTC int64 ns; ``mode`` ``None``: not planned (any mode)."""

    mode: str | None
    start_ns: int
    end_ns: int


def mode_labels(stream: Stream, codes: dict[str, int], path: Path) -> tuple[NDArray, NDArray]:
    """The channel's epochs (time order) and its values as mode names (codes named by ``codes``).

    Integer-valued numbers become their code's name, or the code as text where it has none;
    text is kept (trimmed).

    Raises:
        MissionConfigError: A stream of several fields, or numbers that are not integers.
    """
    if len(stream.columns) != 1:
        raise MissionConfigError(
            path,
            '[compare] mode',
            'a stream of one field (the mode)',
            f'{len(stream.columns)} fields',
        )
    (values,) = stream.columns.values()
    order = np.argsort(stream.t_ns, kind='stable')
    t, values = stream.t_ns[order], np.asarray(values)[order]
    if values.dtype.kind in 'US':
        return t, np.char.strip(values.astype(str))
    if values.dtype.kind == 'O':
        return t, np.array([str(v).strip() for v in values])
    numbers = values.astype(np.float64)
    bad = ~(np.isfinite(numbers) & (numbers == np.round(numbers)))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise MissionConfigError(
            path, '[compare] mode', f'integer mode codes in stream {stream.name!r} ({stream.source.path})',
            f'{float(numbers[k]):g} at sample {k}',
        )  # fmt: skip
    names = {v: k for k, v in codes.items()}
    distinct, inverse = np.unique(numbers.astype(np.int64), return_inverse=True)
    labels = np.array([names.get(int(c), str(int(c))) for c in distinct])
    return t, labels[inverse]


def planned_runs(timeline: AttitudeTimeline, end_ns: int) -> list[ModeRun]:
    """The timeline's planned modes as runs up to ``end_ns``, equal neighbours merged."""
    edges = timeline.edges_ns
    stops = [*edges[1:], max(end_ns, edges[-1])]
    merged: list[ModeRun] = []
    for mode, start, stop in zip(timeline.modes, edges, stops, strict=True):
        if stop <= start:
            continue  # a slew that takes no time
        if merged and merged[-1].mode == mode:
            merged[-1] = ModeRun(mode, merged[-1].start_ns, stop)
        else:
            merged.append(ModeRun(mode, start, stop))
    return merged


def flown_runs(t_ns: NDArray[np.int64], labels: NDArray) -> tuple[list[ModeRun], NDArray]:
    """Runs of the channel's value, and each run's resolution (ns since the sample before it)."""
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(t_ns)]])
    step = int(np.median(np.diff(t_ns))) if len(t_ns) > 1 else 0
    runs = [
        ModeRun(
            str(labels[a]), int(t_ns[a]), int(t_ns[b]) if b < len(t_ns) else int(t_ns[-1]) + step
        )
        for a, b in zip(starts, ends, strict=True)
    ]
    resolution = np.where(starts > 0, t_ns[starts] - t_ns[np.maximum(starts - 1, 0)], 0)
    return runs, resolution


def _match(
    planned: ModeRun, after_ns: int, flown: list[ModeRun], resolution: NDArray, late_ns: int
) -> dict[str, Any]:
    """The flown change into ``planned.mode`` (see the module), as a summary row."""
    row: dict[str, Any] = {'mode': planned.mode, 'planned_ns': planned.start_ns}
    for k, run in enumerate(flown):
        if run.mode != planned.mode or run.end_ns <= after_ns:
            continue
        if run.start_ns >= planned.end_ns + late_ns:
            break
        if k > 0 and run.start_ns > after_ns:
            delay = (run.start_ns - planned.start_ns) * 1e-9
            res_s = float(resolution[k]) * 1e-9
            late = abs(delay) > late_ns * 1e-9 + res_s
            status = ('late' if delay > 0 else 'early') if late else 'on time'
            return {**row, 'flown_ns': run.start_ns, 'delay_s': round(delay, 3),
                    'resolution_s': round(res_s, 3), 'status': status}  # fmt: skip
        # already in the mode when the previous change was due (that one was never flown)
        return {**row, 'flown_ns': None, 'delay_s': None, 'resolution_s': None, 'status': 'already'}
    return {**row, 'flown_ns': None, 'delay_s': None, 'resolution_s': None, 'status': 'missing'}


def mode_transitions(
    planned: list[ModeRun], flown: list[ModeRun], resolution: NDArray, late_ns: int
) -> list[dict[str, Any]]:
    """Each planned change of mode within the channel's span, matched to the flown one.

    A change is searched after the previous one as flown (or, if that was not flown, as
    planned), so that a late change is not taken for the next one.
    """
    if not flown:
        return []
    first, last = flown[0].start_ns, flown[-1].end_ns
    rows: list[dict[str, Any]] = []
    after = planned[0].start_ns if planned else first
    for run in planned[1:]:
        if run.mode is not None and first < run.start_ns < last:
            rows.append(_match(run, after, flown, resolution, late_ns))
        flown_ns = rows[-1]['flown_ns'] if rows else None
        after = max(run.start_ns, flown_ns) if flown_ns is not None else run.start_ns
    return rows


def unplanned_runs(planned: list[ModeRun], flown: list[ModeRun], late_ns: int) -> list[ModeRun]:
    """Flown runs of a mode no planned run within ``late_ns`` of them carries."""
    out = []
    for run in flown:
        near = {
            p.mode
            for p in planned
            if p.start_ns < run.end_ns + late_ns and p.end_ns > run.start_ns - late_ns
        }
        if near and None not in near and run.mode not in near:
            out.append(run)
    return out


@dataclass
class ModeComparison:
    """The onboard mode against the plan: the channel, the rows of the summary, the events."""

    stream: str
    transitions: list[dict[str, Any]]
    flown: list[ModeRun]
    unplanned: list[ModeRun]
    events: list[Event]

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``modes``: transitions, flown runs (at most ``MAX_RUNS_LISTED``)."""
        return {
            'stream': self.stream,
            'transitions': self.transitions,
            'flown': [vars(r) for r in self.flown[:MAX_RUNS_LISTED]],
            'flown_runs': len(self.flown),
            'unplanned': [vars(r) for r in self.unplanned],
        }


def _coding_event(name: str, topic: str, planned: list[ModeRun], flown: list[ModeRun]) -> Event:
    plan = sorted({r.mode for r in planned if r.mode is not None})
    seen = sorted({r.mode for r in flown if r.mode is not None})
    return Event(
        'convention_mismatch', flown[0].start_ns, flown[-1].end_ns, Severity.WARNING, (topic,),
        f'[compare] mode: none of the timeline\'s modes ({", ".join(plan)}) appears in stream '
        f'{name!r}, whose values are {", ".join(seen[:12])}{" …" if len(seen) > 12 else ""}: '
        'declare the codes ([compare] mode_codes) or name the legs\' modes as the channel does',
        {'planned': plan, 'flown': seen},
    )  # fmt: skip


def _events(
    rows: list[dict[str, Any]],
    unplanned: list[ModeRun],
    planned: list[ModeRun],
    topic: str,
    late_s: float,
) -> list[Event]:
    events = []
    for row in rows:
        if row['status'] in ('late', 'early'):
            d = row['delay_s']
            events.append(Event(
                'mode_late', row['flown_ns'], row['flown_ns'], Severity.WARNING, (topic,),
                f'onboard mode {row["mode"]} entered {abs(d):.1f} s {row["status"]} (planned '
                f'{utc_text(row["planned_ns"], 1)}; threshold {late_s:g} s + {row["resolution_s"]:g} s sampling)',
                {'mode': row['mode'], 'delay_s': d, 'planned_ns': row['planned_ns']},
            ))  # fmt: skip
        elif row['status'] == 'missing':
            end = next(p.end_ns for p in planned if p.start_ns == row['planned_ns'])
            events.append(Event(
                'mode_missing', row['planned_ns'], end, Severity.ALARM, (topic,),
                f'onboard mode {row["mode"]} planned from {utc_text(row["planned_ns"], 1)} never flown',
                {'mode': row['mode'], 'planned_ns': row['planned_ns']},
            ))  # fmt: skip
    for run in unplanned:
        events.append(Event(
            'mode_unplanned', run.start_ns, run.end_ns, Severity.ALARM, (topic,),
            f'onboard mode {run.mode} flown for {(run.end_ns - run.start_ns) * 1e-9:.1f} s, '
            'where the timeline plans none of it',
            {'mode': run.mode, 'duration_s': (run.end_ns - run.start_ns) * 1e-9},
        ))  # fmt: skip
    return events


def check_mode_channel(mission: Mission, recorded: Pass) -> None:
    """Before any work: ``[compare] mode`` needs a timeline, and the channel readable codes.

    Raises:
        MissionConfigError: No ``[prediction] timeline``, a channel of several fields or of
            numbers that are not integer codes.
    """
    name = (mission.raw.get('compare') or {}).get('mode')
    if not name:
        return
    if 'timeline' not in (mission.raw.get('prediction') or {}):
        raise MissionConfigError(
            mission.path, '[compare] mode', 'a [prediction] timeline to compare the mode with',
            'no timeline',
        )  # fmt: skip
    if name in recorded:
        codes = (mission.raw.get('compare') or {}).get('mode_codes') or {}
        mode_labels(recorded[name], codes, mission.path)


def compare_modes(res: ReplayResult) -> ModeComparison | None:
    """The ``[compare] mode`` channel against the timeline's modes (``None`` without either).

    Raises:
        MissionConfigError: ``[compare] mode`` without a timeline whose legs name modes.
    """
    compare = res.inputs.config.get('compare') or {}
    name = compare.get('mode')
    if not name:
        return None
    path = res.inputs.mission.path
    timeline = res.predictor
    if not isinstance(timeline, AttitudeTimeline) or all(leg.mode is None for leg in timeline.legs):
        raise MissionConfigError(
            path, '[compare] mode', 'a [prediction] timeline whose legs name their mode',
            'a timeline without modes' if isinstance(timeline, AttitudeTimeline) else 'no timeline',
        )  # fmt: skip
    if name not in res.inputs.recorded:
        return None  # the stream's absence is reported with the other streams'
    stream = res.inputs.recorded[name]
    t, labels = mode_labels(stream, compare.get('mode_codes') or {}, path)
    if t.size == 0:
        return None
    planned = planned_runs(timeline, int(t[-1]))
    flown, resolution = flown_runs(t, labels)
    late_s = float(res.inputs.events['transition_late_s'])
    late_ns = round(late_s * 1e9)
    topic = stream.source.topic
    if not {r.mode for r in planned} & {r.mode for r in flown}:
        return ModeComparison(name, [], flown, [], [_coding_event(name, topic, planned, flown)])
    rows = mode_transitions(planned, flown, resolution, late_ns)
    unplanned = unplanned_runs(planned, flown, late_ns)
    return ModeComparison(
        name, rows, flown, unplanned, _events(rows, unplanned, planned, topic, late_s)
    )


__all__ = [
    'MAX_RUNS_LISTED',
    'ModeComparison',
    'ModeRun',
    'check_mode_channel',
    'compare_modes',
    'flown_runs',
    'mode_labels',
    'mode_transitions',
    'planned_runs',
    'unplanned_runs',
]
