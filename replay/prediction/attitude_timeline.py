"""Predicted attitude as operations plan it: legs of attitude laws, joined by slews.

A timeline is legs, each an ``AttitudeProvider`` (any law of ``replay.prediction``) from its
planned start to the next leg's, and one slew rule for the transitions. A transition starts at
the next leg's planned start and ends when the slew does:

- ``eigenaxis``: rest-to-rest bang-coast-bang about the eigenaxis (``attitude_slews``), from
  the outgoing leg's attitude at the start to the incoming leg's at the end, in the minimum
  time for the rate and acceleration limits. The incoming attitude depends on when the slew
  ends, so the duration is found by a fixed point (it converges in a few iterations because
  laws turn far slower than slews). Its end rates are zero: suited to inertial legs.
- ``smooth``: the cubic in the rotation vector that matches both ends' attitude and rate, over
  ``duration_s`` or, by default, the shortest cubic within the limits when both ends are at
  rest: T = max(1.5 φ/ω̂, √(6 φ/α̂)) (its peak rate is 1.5 φ/T, its peak acceleration 6 φ/T²).

``attitude(t_ns)`` answers as every provider does (NaN before the first leg), vectorized: each
leg and slew is evaluated once on its epochs. ``segment(t_ns)`` says which leg or slew each
epoch belongs to.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_provider import AttitudeProvider, AttitudeState, make_continuous_nan
from replay.prediction.attitude_slews import EigenaxisSlew, SmoothSlew

SLEW_KINDS = ('eigenaxis', 'smooth')
_FIXED_POINT_STEPS = 8
_FIXED_POINT_TOL_S = 1e-3


@dataclass(frozen=True)
class Leg:
    """One leg: a law from its planned start (UTC int64 ns), and the onboard mode it flies in."""

    name: str
    start_ns: int
    provider: AttitudeProvider
    mode: str | None = None


@dataclass(frozen=True)
class SlewRule:
    """How legs are joined: ``eigenaxis`` or ``smooth``, the limits (rad/s, rad/s²), a duration.

    ``mode``: the onboard mode slews fly in (``None``: the mode of the leg a slew leads into).
    """

    kind: str = 'eigenaxis'
    max_rate: float = np.radians(1.0)
    max_accel: float = np.radians(0.05)
    duration_s: float | None = None
    mode: str | None = None


@dataclass(frozen=True)
class Transition:
    """A slew between two legs: its epochs (UTC int64 ns) and its attitude profile."""

    name: str
    start_ns: int
    end_ns: int
    slew: EigenaxisSlew | SmoothSlew = field(repr=False)

    @property
    def angle(self) -> float:
        """The rotation the slew performs, rad."""
        d = Rotation.from_quat(self.slew.q1) * Rotation.from_quat(self.slew.q0).inv()
        return float(d.magnitude())


def _state(provider: AttitudeProvider, t_ns: int) -> tuple[NDArray, NDArray]:
    s = provider.attitude(np.array([t_ns], dtype=np.int64))
    return s.body_from_gcrf_xyzw[0], s.omega_body[0]


def _slew(
    rule: SlewRule, out: Leg, into: Leg, start_ns: int, end_ns: int, duration_s: float | None = None
) -> EigenaxisSlew | SmoothSlew:
    q0, w0 = _state(out.provider, start_ns)
    q1, w1 = _state(into.provider, end_ns)
    if rule.kind == 'eigenaxis':
        return EigenaxisSlew(q0, q1, rule.max_rate, rule.max_accel)
    phi = float((Rotation.from_quat(q1) * Rotation.from_quat(q0).inv()).magnitude())
    shortest = max(1.5 * phi / rule.max_rate, np.sqrt(6 * phi / rule.max_accel), 1e-3)
    return SmoothSlew(q0, q1, w0, w1, duration_s or rule.duration_s or shortest)


def _transition(rule: SlewRule, out: Leg, into: Leg) -> Transition:
    """The slew into ``into``, its duration by the fixed point of the module."""
    start = into.start_ns
    duration = 0.0
    for _ in range(_FIXED_POINT_STEPS):
        slew = _slew(rule, out, into, start, start + round(duration * 1e9))
        new = slew.duration
        done = abs(new - duration) < _FIXED_POINT_TOL_S
        duration = new
        if done or rule.duration_s is not None:
            break
    end = start + round(duration * 1e9)
    # the smooth slew spans exactly [start, end] so that it meets the leg where the leg begins
    final = _slew(rule, out, into, start, end, (end - start) * 1e-9)
    return Transition(f'slew {out.name} → {into.name}', start, end, final)


class AttitudeTimeline:
    """Legs joined by slews, as one ``AttitudeProvider`` (see the module).

    Raises:
        ValueError: Legs that start at the same epoch or out of order, a slew that runs past
            the next leg's start, an unknown slew kind; the message names the legs.
    """

    def __init__(self, legs: list[Leg], rule: SlewRule | None = None) -> None:
        self.rule = rule or SlewRule()
        if self.rule.kind not in SLEW_KINDS:
            msg = f'expected a slew kind among {", ".join(SLEW_KINDS)}, found {self.rule.kind!r}'
            raise ValueError(msg)
        if not legs:
            msg = 'expected at least one leg, found none'
            raise ValueError(msg)
        for a, b in itertools.pairwise(legs):
            if b.start_ns <= a.start_ns:
                msg = f'legs {a.name!r} and {b.name!r}: expected increasing starts, found {a.start_ns} then {b.start_ns}'
                raise ValueError(msg)
        self.legs = list(legs)
        self.transitions = [_transition(self.rule, a, b) for a, b in itertools.pairwise(legs)]
        for k, tr in enumerate(self.transitions[:-1]):
            nxt = self.legs[k + 2]
            if tr.end_ns > nxt.start_ns:
                msg = f'{tr.name}: expected to end before leg {nxt.name!r} starts, found it ends {(tr.end_ns - nxt.start_ns) * 1e-9:.3f} s after'
                raise ValueError(msg)

    @property
    def names(self) -> list[str]:
        """Leg and slew names in time order: leg 0, slew 0→1, leg 1, and so on."""
        out = [self.legs[0].name]
        for tr, leg in zip(self.transitions, self.legs[1:], strict=True):
            out += [tr.name, leg.name]
        return out

    @property
    def edges_ns(self) -> list[int]:
        """Where each of ``names`` begins, UTC int64 ns: leg 0, slew 0→1, leg 1, and so on."""
        edges = [self.legs[0].start_ns]
        for tr in self.transitions:
            edges += [tr.start_ns, tr.end_ns]
        return edges

    @property
    def modes(self) -> list[str | None]:
        """The onboard mode of each of ``names``: a leg's, a slew's (the rule's, or the next leg's)."""
        out: list[str | None] = [self.legs[0].mode]
        for leg in self.legs[1:]:
            out += [self.rule.mode if self.rule.mode is not None else leg.mode, leg.mode]
        return out

    def segment(self, t_ns: ArrayLike) -> NDArray[np.int64]:
        """Index into ``names`` of each epoch's leg or slew (−1 before the first leg)."""
        t = np.asarray(t_ns, dtype=np.int64)
        edges = np.asarray(self.edges_ns, dtype=np.int64)
        return np.searchsorted(edges, t, side='right').astype(np.int64) - 1

    def mode_at(self, t_ns: ArrayLike) -> NDArray[np.object_]:
        """The planned onboard mode at each epoch (``None`` before the first leg or unnamed)."""
        seg = self.segment(t_ns)
        table = np.array([None, *self.modes], dtype=object)
        return table[seg + 1]

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:
        """Attitude and rate at UTC epochs (int64 ns); NaN before the first leg."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        q = np.full((t.size, 4), np.nan)
        w = np.full((t.size, 3), np.nan)
        seg = self.segment(t)
        for k in np.unique(seg[seg >= 0]).tolist():
            rows = np.flatnonzero(seg == k)
            if k % 2 == 0:
                s = self.legs[k // 2].provider.attitude(t[rows])
                q[rows], w[rows] = s.body_from_gcrf_xyzw, s.omega_body
            else:
                tr = self.transitions[k // 2]
                q[rows], w[rows] = tr.slew((t[rows] - tr.start_ns) * 1e-9)
        return AttitudeState(t, make_continuous_nan(q), w)  # one hemisphere, as every law


def timeline_aem(timeline: AttitudeTimeline, t_ns: ArrayLike, **metadata: object):
    """The timeline's attitude at ``t_ns`` as a CCSDS AEM, one segment per leg and per slew.

    Each segment holds its epochs of ``t_ns`` and its planned bounds (so that segments meet),
    quaternions with angular velocities (``QUATERNION/ANGVEL``, Hermite), its name as a
    comment. ``metadata``: keywords of ``replay.ccsds.aem.aem_from_attitude``.
    """
    from replay.ccsds.aem import Aem, aem_from_attitude

    t = np.unique(np.asarray(t_ns, dtype=np.int64))
    edges = timeline.edges_ns
    bounds = list(zip(edges, [*edges[1:], int(t[-1])], strict=True))
    segments, header = [], None
    for name, (lo, hi) in zip(timeline.names, bounds, strict=True):
        epochs = np.unique(np.r_[lo, t[(t > lo) & (t < hi)], hi]) if hi > lo else np.array([lo])
        if epochs.size < 2 or hi <= t[0] or lo >= t[-1]:
            continue
        state = timeline.attitude(epochs)
        if not state.valid.all():
            continue
        aem = aem_from_attitude(
            epochs, state.body_from_gcrf, omega_spacecraft=state.omega_body,
            comments=[f'{name}: predicted by the attitude timeline'], **metadata,
        )  # fmt: skip
        segments.append(aem.segments[0])
        header = aem.header
    if header is None:
        msg = 'expected epochs inside the timeline, found none'
        raise ValueError(msg)
    return Aem(2.0, header, [], segments)


__all__ = ['SLEW_KINDS', 'AttitudeTimeline', 'Leg', 'SlewRule', 'Transition', 'timeline_aem']
