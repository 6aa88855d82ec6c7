"""Orbit sources: each answers ``state_gcrf(t_ns) -> (r_gcrf m, v_gcrf m/s)`` for many epochs.

- ``KeplerJ2Orbit``: osculating elements at an epoch, propagated numerically under the central
  term and J2 (scipy DOP853, rtol 1e-11, atol 1e-6 m), evaluated through the dense output
  (at many epochs by a compiled loop over the same polynomials).
- ``InterpolatedOrbit``: position/velocity samples (from telemetry or an ephemeris file),
  interpolated per interval by cubic Hermite polynomials that match both.
- ``TleOrbit``: a two-line element set through ``sgp4``, converted from TEME to GCRF with
  erfa's equation of the equinoxes and IAU 2006/2000A precession–nutation.
- ``read_oem``: a CCSDS OEM (KVN) file as an ``InterpolatedOrbit`` per segment.

Epochs are recorded UTC int64 ns. Positions are Earth-centred GCRF in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import erfa
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

from sensors.errors import OutOfRangeError, SensorConfigError
from sensors.orbit_kernels import dop853_dense
from sensors.timescales import (
    tt_jd2_from_utc_ns,
    utc_jd2_from_utc_ns,
    utc_ns_from_iso,
    utc_ns_from_tai_ns,
)

MU_EARTH = 3.986004418e14  # m^3/s^2 (EGM2008 / WGS84)
R_EARTH = 6_378_137.0  # m, WGS84 equatorial radius
J2_EARTH = 1.08262668e-3  # EGM2008 unnormalised C20 with sign flipped


class OrbitSource(Protocol):
    """Anything that gives the spacecraft's GCRF position and velocity at epochs."""

    def state_gcrf(self, t_ns: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Position (N, 3) m and velocity (N, 3) m/s in GCRF at recorded UTC epochs."""
        ...


def state_from_elements(
    a_m: float,
    e: float,
    i_rad: float,
    raan_rad: float,
    argp_rad: float,
    mean_anomaly_rad: float,
    mu: float = MU_EARTH,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Cartesian state from classical Keplerian elements (elliptic orbits).

    Returns:
        Position (3,) m and velocity (3,) m/s in the frame the elements refer to.
    """
    ecc_anom = mean_anomaly_rad
    for _ in range(50):  # Newton on Kepler's equation
        step = (ecc_anom - e * np.sin(ecc_anom) - mean_anomaly_rad) / (1 - e * np.cos(ecc_anom))
        ecc_anom -= step
        if abs(step) < 1e-15:
            break
    cos_e, sin_e = np.cos(ecc_anom), np.sin(ecc_anom)
    b = a_m * np.sqrt(1 - e * e)
    r_pf = np.array([a_m * (cos_e - e), b * sin_e, 0.0])
    n = np.sqrt(mu / a_m**3)
    edot = n / (1 - e * cos_e)
    v_pf = np.array([-a_m * sin_e * edot, b * cos_e * edot, 0.0])
    co, so = np.cos(raan_rad), np.sin(raan_rad)
    ci, si = np.cos(i_rad), np.sin(i_rad)
    cw, sw = np.cos(argp_rad), np.sin(argp_rad)
    frame_from_perifocal = np.array(
        [
            [co * cw - so * sw * ci, -co * sw - so * cw * ci, so * si],
            [so * cw + co * sw * ci, -so * sw + co * cw * ci, -co * si],
            [sw * si, cw * si, ci],
        ]
    )
    return frame_from_perifocal @ r_pf, frame_from_perifocal @ v_pf


def two_body_j2_acceleration(
    r: NDArray[np.float64], mu: float = MU_EARTH, j2: float = J2_EARTH, r_eq: float = R_EARTH
) -> NDArray[np.float64]:
    """Acceleration (3, ...) m/s² of the central term plus J2 at GCRF positions (3, ...) m.

    The Earth's axis is taken along GCRF z (its precession moves it by < 0.3° since J2000, a
    J2-size effect of relative order 1e-6 on the acceleration).
    """
    x, y, z = r
    rn = np.sqrt(x * x + y * y + z * z)
    k = 1.5 * j2 * mu * r_eq**2 / rn**5
    zz = 5.0 * z * z / (rn * rn)
    ax = -mu * x / rn**3 + k * x * (zz - 1.0)
    ay = -mu * y / rn**3 + k * y * (zz - 1.0)
    az = -mu * z / rn**3 + k * z * (zz - 3.0)
    return np.array([ax, ay, az])


@dataclass(frozen=True)
class KeplerJ2Orbit:
    """An orbit from a GCRF state at an epoch, propagated under the central term and J2.

    Build it with ``KeplerJ2Orbit.from_elements`` or ``KeplerJ2Orbit.from_state``; then
    ``propagated(start_ns, stop_ns)`` integrates once over a span and evaluates anywhere in it.
    """

    epoch_ns: int
    r0_gcrf: NDArray[np.float64]
    v0_gcrf: NDArray[np.float64]
    j2: float = J2_EARTH
    # Integrations done, by direction: (span end s, dense solution). A replay asks for the
    # state at the pass's epochs some eight times (filter inputs, scenes, prediction,
    # events); each asks the longest integration that covers it instead of integrating again.
    _integrations: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def from_elements(
        cls,
        epoch_ns: int,
        a_m: float,
        e: float,
        i_rad: float,
        raan_rad: float,
        argp_rad: float,
        mean_anomaly_rad: float,
        *,
        j2: float = J2_EARTH,
    ) -> KeplerJ2Orbit:
        """Osculating Keplerian elements in GCRF at ``epoch_ns``."""
        r, v = state_from_elements(a_m, e, i_rad, raan_rad, argp_rad, mean_anomaly_rad)
        return cls(int(epoch_ns), r, v, j2)

    @classmethod
    def from_state(
        cls, epoch_ns: int, r_gcrf: ArrayLike, v_gcrf: ArrayLike, *, j2: float = J2_EARTH
    ) -> KeplerJ2Orbit:
        """A GCRF state (m, m/s) at ``epoch_ns``."""
        return cls(int(epoch_ns), np.asarray(r_gcrf, float), np.asarray(v_gcrf, float), j2)

    def acceleration_gcrf(
        self, t_ns: ArrayLike, r_gcrf: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The force model this orbit is integrated with (central term + ``j2``), (N, 3) m/s²."""
        del t_ns  # the model is conservative and fixed in GCRF
        return np.ascontiguousarray(two_body_j2_acceleration(np.asarray(r_gcrf).T, j2=self.j2).T)

    def state_gcrf(self, t_ns: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Integrate from the epoch to cover the epochs asked (both directions) and evaluate."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        dt = (t - self.epoch_ns) * 1e-9
        y0 = np.concatenate([self.r0_gcrf, self.v0_gcrf])
        out = np.empty((t.size, 6))

        def rhs(_: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.concatenate([y[3:], two_body_j2_acceleration(y[:3], j2=self.j2)])

        for sign in (1.0, -1.0):
            sel = dt >= 0 if sign > 0 else dt < 0
            if not sel.any():
                continue
            end = float(dt[sel].max() if sign > 0 else dt[sel].min())
            if end == 0.0:
                out[sel] = y0
                continue
            done = self._integrations.get(sign)
            if done is None or abs(done[0]) < abs(end):
                sol = solve_ivp(
                    rhs, (0.0, end), y0, method='DOP853', rtol=1e-11, atol=1e-6,
                    dense_output=True,
                )  # fmt: skip
                self._integrations[sign] = done = (end, sol)
            out[sel] = self._evaluate(done[1], dt[sel])
        return out[:, :3], out[:, 3:]

    @staticmethod
    def _evaluate(sol, dt: NDArray[np.float64]) -> NDArray[np.float64]:
        """The dense output at dt; at many epochs through the compiled loop (same values)."""
        steps = sol.sol.interpolants
        if dt.size < 1000 or not all(hasattr(p, 'F') for p in steps):
            return sol.sol(dt).T
        return dop853_dense(
            np.ascontiguousarray(sol.sol.ts, dtype=np.float64),
            np.array([p.t_old for p in steps]), np.array([p.h for p in steps]),
            np.ascontiguousarray([p.y_old for p in steps]), np.ascontiguousarray([p.F for p in steps]),
            np.ascontiguousarray(dt),
        )  # fmt: skip


# Orbits without a force model of their own (interpolated samples, SGP4) are given the Earth's
# central term and J2 at their position. What it leaves out in LEO (higher harmonics ~1e-5
# m/s², drag ~1e-6, the Moon and Sun ~1e-6) bounds the out-of-plane acceleration error, and so
# the error of the local orbital frame's roll rate r (a·ŵ)/|h|: 7e6 m × 1.2e-5 m/s² / 5.2e10
# m²/s ≈ 2e-9 rad/s. (The interpolant's own second derivative is no better: a cubic Hermite
# between 60 s samples is off by ~1e-2 m/s² in acceleration.)
MODEL_ACCELERATION_ERROR_M_S2 = 1.2e-5


def orbit_acceleration_gcrf(
    orbit: OrbitSource, t_ns: ArrayLike, r_gcrf: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The spacecraft's acceleration (N, 3) m/s² at epochs and GCRF positions (N, 3) m.

    From the orbit's own force model where it has one (``acceleration_gcrf``), otherwise the
    central term and Earth J2 (error budget: ``MODEL_ACCELERATION_ERROR_M_S2``).
    """
    own = getattr(orbit, 'acceleration_gcrf', None)
    if own is not None:
        return np.asarray(own(t_ns, r_gcrf), dtype=np.float64)
    return np.ascontiguousarray(two_body_j2_acceleration(np.asarray(r_gcrf).T).T)


@dataclass(frozen=True)
class InterpolatedOrbit:
    """Position/velocity samples interpolated by piecewise cubic Hermite polynomials.

    Attributes:
        t_ns: Sample epochs, strictly increasing, int64 ns, shape (K,).
        r_gcrf: Positions, metres, shape (K, 3).
        v_gcrf: Velocities, m/s, shape (K, 3).
    """

    t_ns: NDArray[np.int64]
    r_gcrf: NDArray[np.float64]
    v_gcrf: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.t_ns.size < 2 or not bool(np.all(np.diff(self.t_ns) > 0)):
            msg = 'orbit samples: expected at least two strictly increasing epochs'
            raise ValueError(msg)

    def state_gcrf(self, t_ns: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Interpolate; epochs outside the samples raise ``OutOfRangeError`` with their mask."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        bad = (t < self.t_ns[0]) | (t > self.t_ns[-1])
        if bad.any():
            what = 'orbit samples'
            raise OutOfRangeError(what, bad, f'[{self.t_ns[0]}, {self.t_ns[-1]}] ns')
        x = (self.t_ns - self.t_ns[0]) * 1e-9
        spline = CubicHermiteSpline(x, self.r_gcrf, self.v_gcrf, axis=0)
        xt = (t - self.t_ns[0]) * 1e-9
        return spline(xt), spline(xt, 1)


def _teme_to_gcrf(
    t_ns: NDArray[np.int64], r_teme: NDArray[np.float64], v_teme: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    tt1, tt2 = tt_jd2_from_utc_ns(t_ns)
    ee = np.asarray(erfa.ee06a(tt1, tt2))  # equation of the equinoxes: GAST − GMST
    c, s = np.cos(ee), np.sin(ee)
    # TEME's x-axis lies at the mean equinox along the true equator; the true equinox is ee
    # away from it: r_tod = R3(−ee) r_teme.
    tod_from_teme = np.zeros((t_ns.size, 3, 3))
    tod_from_teme[:, 0, 0] = c
    tod_from_teme[:, 0, 1] = -s
    tod_from_teme[:, 1, 0] = s
    tod_from_teme[:, 1, 1] = c
    tod_from_teme[:, 2, 2] = 1.0
    tod_from_gcrf = np.asarray(erfa.pnm06a(tt1, tt2)).reshape(-1, 3, 3)
    gcrf_from_teme = np.transpose(tod_from_gcrf, (0, 2, 1)) @ tod_from_teme
    return np.einsum('nij,nj->ni', gcrf_from_teme, r_teme), np.einsum(
        'nij,nj->ni', gcrf_from_teme, v_teme
    )


@dataclass(frozen=True)
class TleOrbit:
    """A two-line element set propagated by SGP4 (``sgp4`` package), in GCRF.

    Velocities are TEME velocities rotated to GCRF (the slow rotation of the TEME frame itself,
    about 1e-4 m/s, is neglected).
    """

    line1: str
    line2: str

    def state_gcrf(self, t_ns: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Propagate; epochs where SGP4 reports an error raise ``OutOfRangeError`` with their mask."""
        from sgp4.api import Satrec

        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        sat = Satrec.twoline2rv(self.line1, self.line2)
        jd1, jd2 = utc_jd2_from_utc_ns(t)
        err, r_km, v_km_s = sat.sgp4_array(jd1, jd2)
        if np.any(err):
            what = 'SGP4'
            raise OutOfRangeError(what, err != 0, 'the epochs where SGP4 converges')
        return _teme_to_gcrf(t, np.asarray(r_km) * 1e3, np.asarray(v_km_s) * 1e3)


def read_oem(path: Path | str) -> list[InterpolatedOrbit]:
    """Read a CCSDS OEM in KVN form: one ``InterpolatedOrbit`` per data segment.

    Only Earth-centred segments in GCRF, EME2000 or ICRF (their axes agree to 0.1") with
    TIME_SYSTEM UTC, TAI or GPS are accepted; positions are km and velocities km/s.

    Raises:
        SensorConfigError: On a malformed line (its number is named) or an unsupported frame,
            centre or time system.
    """
    path = Path(path)
    segments: list[InterpolatedOrbit] = []
    meta: dict[str, str] = {}
    rows: list[tuple[int, list[float]]] = []
    in_meta = False

    def flush() -> None:
        if rows:
            t = np.array([r[0] for r in rows], dtype=np.int64)
            data = np.array([r[1] for r in rows]) * 1e3
            segments.append(InterpolatedOrbit(t, data[:, :3], data[:, 3:6]))
            rows.clear()

    for number, raw in enumerate(path.read_text(encoding='utf-8').splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith('COMMENT'):
            continue
        if line == 'META_START':
            flush()
            in_meta = True
            meta = {}
            continue
        if line == 'META_STOP':
            in_meta = False
            for key, allowed in (
                ('REF_FRAME', {'GCRF', 'EME2000', 'ICRF'}),
                ('CENTER_NAME', {'EARTH'}),
                ('TIME_SYSTEM', {'UTC', 'TAI', 'GPS'}),
            ):
                if meta.get(key, '').upper() not in allowed:
                    raise SensorConfigError(
                        path,
                        'oem',
                        f'line {number}: {key}',
                        f'one of {sorted(allowed)}',
                        repr(meta.get(key)),
                    )
            continue
        if '=' in line:
            key, _, value = line.partition('=')
            if in_meta:
                meta[key.strip()] = value.strip()
            continue
        if line.startswith('COVARIANCE'):
            break
        parts = line.split()
        if len(parts) < 7:
            raise SensorConfigError(
                path, 'oem', f'line {number}', 'an epoch and six numbers', repr(raw)
            )
        try:
            t = utc_ns_from_iso(parts[0])
            values = [float(v) for v in parts[1:7]]
        except ValueError:
            raise SensorConfigError(
                path, 'oem', f'line {number}', 'an ISO epoch and six numbers', repr(raw)
            ) from None
        system = meta.get('TIME_SYSTEM', 'UTC').upper()
        if system == 'TAI':
            t = int(utc_ns_from_tai_ns(np.array([t]))[0])
        elif system == 'GPS':
            t = int(utc_ns_from_tai_ns(np.array([t + 19_000_000_000]))[0])
        rows.append((t, values))
    flush()
    return segments


__all__ = [
    'J2_EARTH',
    'MODEL_ACCELERATION_ERROR_M_S2',
    'MU_EARTH',
    'R_EARTH',
    'InterpolatedOrbit',
    'KeplerJ2Orbit',
    'OrbitSource',
    'TleOrbit',
    'orbit_acceleration_gcrf',
    'read_oem',
    'state_from_elements',
    'two_body_j2_acceleration',
]
