"""An orbit from position/velocity samples: a GNSS stream of the log, or an OEM's data lines.

Inside the samples the state is the piecewise cubic Hermite interpolant of positions and
velocities (one polynomial per interval, matching both at each end: at 1 Hz in LEO its error
is ~1e-4 m, at 60 s ~1 m). Past either end it is propagated from the last sample under the
central term and J2 for at most ``extrapolate_s``. A gap between two samples longer than
``max_gap_s`` is not bridged: the state there is NaN, and ``gaps_ns`` lists the gaps so the
replay can report them as an expected outage of every sensor whose reference needs the
orbit.

Samples given in ITRF (an Earth-fixed GNSS solution) are rotated to GCRF at each epoch with
the full IAU 2006/2000A rotation (``sensors.earth_rotation``, no interpolation grid), the
velocity gaining the Earth's rotation: ``v_gcrf = gcrf_from_itrf (v_itrf + ω⊕ × r_itrf)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicHermiteSpline

from sensors.earth_rotation import EARTH_ROTATION_RATE, itrf_from_gcrf
from sensors.errors import OutOfRangeError
from sensors.orbit import KeplerJ2Orbit

ORBIT_FRAMES = ('gcrf', 'itrf')


def gcrf_state_from_itrf(
    t_ns: NDArray[np.int64], r_itrf: NDArray[np.float64], v_itrf: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Earth-fixed positions (m) and velocities (m/s, relative to the rotating Earth) in GCRF.

    Polar motion and UT1 − UTC are taken as zero (no Earth orientation parameters); the
    transport term uses the Earth's rotation vector along ITRF z.
    """
    gcrf_from_itrf = itrf_from_gcrf(t_ns, grid_s=None).inv()
    omega = np.array([0.0, 0.0, EARTH_ROTATION_RATE])
    inertial_itrf = v_itrf + np.cross(omega, r_itrf)
    return gcrf_from_itrf.apply(r_itrf), gcrf_from_itrf.apply(inertial_itrf)


def _clean_samples(
    t_ns: NDArray[np.int64], r: NDArray[np.float64], v: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Finite samples at strictly increasing epochs (a repeated epoch keeps its first sample)."""
    ok = np.all(np.isfinite(r), axis=1) & np.all(np.isfinite(v), axis=1)
    t_ns, r, v = t_ns[ok], r[ok], v[ok]
    order = np.argsort(t_ns, kind='stable')
    t_ns, r, v = t_ns[order], r[order], v[order]
    keep = np.r_[True, np.diff(t_ns) > 0]
    return t_ns[keep], r[keep], v[keep]


@dataclass
class SampledOrbit:
    """GCRF samples (m, m/s) interpolated, with gaps and extrapolation as the module says.

    Attributes:
        t_ns: Sample epochs, strictly increasing, int64 ns (K,).
        r_gcrf: Positions, m (K, 3).
        v_gcrf: Velocities, m/s (K, 3).
        extrapolate_s: How far past the first and last samples the state is propagated.
        max_gap_s: The longest interval between two samples that is interpolated.
    """

    t_ns: NDArray[np.int64]
    r_gcrf: NDArray[np.float64]
    v_gcrf: NDArray[np.float64]
    extrapolate_s: float = 60.0
    max_gap_s: float = 120.0
    _spline: CubicHermiteSpline | None = field(default=None, repr=False)

    @classmethod
    def from_samples(
        cls,
        t_ns: ArrayLike,
        r: ArrayLike,
        v: ArrayLike,
        *,
        frame: str = 'gcrf',
        extrapolate_s: float = 60.0,
        max_gap_s: float = 120.0,
    ) -> SampledOrbit:
        """Samples in ``frame`` (``gcrf`` or ``itrf``); NaN rows and repeated epochs dropped.

        Raises:
            ValueError: Fewer than two usable samples, or an unknown frame.
        """
        if frame not in ORBIT_FRAMES:
            msg = f'orbit samples: expected a frame among {ORBIT_FRAMES}, found {frame!r}'
            raise ValueError(msg)
        t, rr, vv = _clean_samples(
            np.asarray(t_ns, dtype=np.int64), np.asarray(r, float), np.asarray(v, float)
        )
        if t.size < 2:
            msg = f'orbit samples: expected at least two finite samples, found {t.size}'
            raise ValueError(msg)
        if frame == 'itrf':
            rr, vv = gcrf_state_from_itrf(t, rr, vv)
        return cls(t, rr, vv, float(extrapolate_s), float(max_gap_s))

    @property
    def span_ns(self) -> tuple[int, int]:
        """The epochs the state is defined over (samples and extrapolation), ns."""
        margin = round(self.extrapolate_s * 1e9)
        return int(self.t_ns[0]) - margin, int(self.t_ns[-1]) + margin

    @property
    def gaps_ns(self) -> list[tuple[int, int]]:
        """The intervals between samples longer than ``max_gap_s`` (the state is NaN inside)."""
        d = np.diff(self.t_ns)
        big = np.flatnonzero(d > self.max_gap_s * 1e9)
        return [(int(self.t_ns[i]), int(self.t_ns[i + 1])) for i in big]

    def uncovered(self, t_ns: ArrayLike) -> NDArray[np.bool_]:
        """Which epochs fall outside ``span_ns``."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        lo, hi = self.span_ns
        return (t < lo) | (t > hi)

    def state_gcrf(self, t_ns: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Position (N, 3) m and velocity (N, 3) m/s; NaN inside the gaps.

        Raises:
            OutOfRangeError: Epochs beyond the extrapolation (its mask says which).
        """
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        bad = self.uncovered(t)
        if bad.any():
            what = 'orbit samples'
            raise OutOfRangeError(what, bad, f'{self.span_ns} ns')
        r = np.full((t.size, 3), np.nan)
        v = np.full((t.size, 3), np.nan)
        inside = (t >= self.t_ns[0]) & (t <= self.t_ns[-1])
        if inside.any():
            x = (t[inside] - self.t_ns[0]) * 1e-9
            r[inside], v[inside] = self.spline(x), self.spline(x, 1)
            k = np.clip(np.searchsorted(self.t_ns, t[inside]), 1, self.t_ns.size - 1)
            gap = (self.t_ns[k] - self.t_ns[k - 1]) > self.max_gap_s * 1e9
            rows = np.flatnonzero(inside)[gap]
            r[rows] = np.nan
            v[rows] = np.nan
        for end, sel in ((0, t < self.t_ns[0]), (-1, t > self.t_ns[-1])):
            if sel.any():
                kepler = KeplerJ2Orbit.from_state(
                    int(self.t_ns[end]), self.r_gcrf[end], self.v_gcrf[end]
                )
                r[sel], v[sel] = kepler.state_gcrf(t[sel])
        return r, v

    @property
    def spline(self) -> CubicHermiteSpline:
        """The Hermite interpolant over seconds since the first sample (built once)."""
        if self._spline is None:
            x = (self.t_ns - self.t_ns[0]) * 1e-9
            self._spline = CubicHermiteSpline(x, self.r_gcrf, self.v_gcrf, axis=0)
        return self._spline


__all__ = ['ORBIT_FRAMES', 'SampledOrbit', 'gcrf_state_from_itrf']
