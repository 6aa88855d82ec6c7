"""Attitude laws: the attitude a mission flies, as ``AttitudeProvider``s, vectorized over epochs.

Each law builds ``body_from_gcrf`` from its geometry at every epoch; its rate is the exact one
where the law is simple (inertial, spin) and otherwise the central difference of the law
itself over ±``RATE_STEP_S`` (an error of order ω̈·h², below 1e-9 rad/s for orbital motion).

- ``InertialLaw``: a fixed attitude.
- ``LocalOrbitalLaw``: a local orbital frame (``lvlh`` = CCSDS LVLH, nadir pointing with z
  towards the Earth and y opposite to the orbital momentum; ``qsw``; ``tnw``) with a constant
  offset ``body_from_local``.
- ``SunPointingLaw``: a body axis on the Sun (with parallax), a second one as close as
  possible to a reference direction (the orbit normal by default).
- ``YawSteeringLaw``: nadir pointing (body z to the Earth's centre) yawed so the Sun stays in
  the body x–z plane (on the +x side), as solar-array drives need.
- ``TargetPointingLaw``: a body axis on a ground target (ITRF position, e.g. a station), the
  second towards the velocity.
- ``SpinLaw``: uniform spin about an inertially fixed axis.
- ``ScanningLaw``: Hipparcos's revolving scanning law: the spin axis ξ = 43° from the Sun,
  revolving about the Sun direction in 57 days, one spin turn in 2.13 h.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_kernels import local_orbital, spin_about_z
from replay.prediction.attitude_provider import AttitudeState, make_continuous_nan
from sensors.earth_rotation import itrf_from_gcrf
from sensors.ephemerides import sun_position_gcrf
from sensors.frames import orbital_axes_gcrf
from sensors.orbit import OrbitSource, orbit_acceleration_gcrf
from sensors.quaternions import compose_xyzw, rotvec_from_xyzw, xyzw_from_matrix, xyzw_from_rotvec

RATE_STEP_S = 0.05
_LOCAL = ('lvlh', 'qsw', 'tnw')
_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def frame_from_two_axes(
    primary_gcrf: NDArray[np.float64],
    secondary_gcrf: NDArray[np.float64],
    primary_body: ArrayLike,
    secondary_body: ArrayLike,
) -> NDArray[np.float64]:
    """``body_from_gcrf`` matrices (N, 3, 3) from two directions.

    ``primary_body`` is put on ``primary_gcrf`` exactly, ``secondary_body`` as close as
    possible to ``secondary_gcrf``.
    """
    pb, sb = _unit(np.asarray(primary_body, float)), np.asarray(secondary_body, float)
    sb = _unit(sb - pb * (sb @ pb))
    tb = np.cross(pb, sb)
    p = _unit(primary_gcrf)
    s = _unit(secondary_gcrf - p * np.sum(secondary_gcrf * p, axis=1, keepdims=True))
    t = np.cross(p, s)
    gcrf_rows = np.stack([p, s, t], axis=1)  # rows: the triad in GCRF
    body_axes = np.stack([pb, sb, tb], axis=1)  # columns: the triad in body
    return body_axes[None] @ gcrf_rows


def _rows(x: NDArray, y: NDArray, z: NDArray) -> NDArray[np.float64]:
    """Matrices whose rows are a frame's axes in GCRF: frame_from_gcrf."""
    return np.stack([x, y, z], axis=1)


class _Law:
    """Attitude from ``_quaternions`` (``body_from_gcrf``, scalar last).

    The rate is the central difference unless overridden. Quaternion arrays and matrices
    throughout: scipy's ``Rotation`` composition costs a microsecond per epoch, too much at a
    million epochs.
    """

    def _quaternions(self, t_ns: NDArray[np.int64]) -> NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    def _omega(self, t_ns: NDArray[np.int64], q: NDArray[np.float64]) -> NDArray[np.float64]:
        h = round(RATE_STEP_S * 1e9)
        before = self._quaternions(t_ns - h)
        after = self._quaternions(t_ns + h)
        return -rotvec_from_xyzw(compose_xyzw(after, before * _CONJ)) / (2 * RATE_STEP_S)

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:
        """Attitude and rate at UTC epochs (int64 ns)."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        q = self._quaternions(t)
        return AttitudeState(t, make_continuous_nan(q), self._omega(t, q))


@dataclass(frozen=True)
class InertialLaw(_Law):
    """A fixed ``body_from_gcrf``."""

    body_from_gcrf: Rotation

    def _quaternions(self, t_ns):
        return np.broadcast_to(self.body_from_gcrf.as_quat(), (len(t_ns), 4)).copy()

    def _omega(self, t_ns, q):
        return np.zeros((len(t_ns), 3))


@dataclass(frozen=True)
class LocalOrbitalLaw(_Law):
    """A local orbital frame with a constant offset: ``body_from_gcrf = body_from_local · local_from_gcrf``."""

    orbit: OrbitSource
    frame: str = 'lvlh'
    body_from_local: Rotation = field(default_factory=Rotation.identity)

    def __post_init__(self) -> None:
        if self.frame not in _LOCAL:
            msg = f'local orbital law: expected a frame among {", ".join(_LOCAL)}, found {self.frame!r}'
            raise ValueError(msg)

    def _quaternions(self, t_ns):
        return self._quaternions_and_rates(t_ns)[0]

    def _quaternions_and_rates(self, t_ns):
        r, v = self.orbit.state_gcrf(t_ns)
        if self.frame == 'tnw':
            ax = orbital_axes_gcrf(r, v)
            local = _rows(ax['t'], ax['n'], ax['w'])
            return xyzw_from_matrix(self.body_from_local.as_matrix()[None] @ local), None
        # The orbital frame turns at |h|/r² about the orbit normal, and at r (a·ŵ)/|h| about
        # the radius when the acceleration has an out-of-plane part (J2): a from the orbit's
        # own force model (none on a Keplerian orbit; sensors.orbit states the budget of the
        # central term + J2 used for orbits without one, ≈ 2e-9 rad/s in LEO).
        acc = np.ascontiguousarray(orbit_acceleration_gcrf(self.orbit, t_ns, r))
        return local_orbital(
            np.ascontiguousarray(r), np.ascontiguousarray(v), acc,
            0 if self.frame == 'lvlh' else 1, self.body_from_local.as_matrix(),
        )  # fmt: skip

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:  # noqa: D102
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        q, w = self._quaternions_and_rates(t)
        if w is None:
            w = super()._omega(t, q)
        return AttitudeState(t, make_continuous_nan(q), w)


def nadir_pointing(orbit: OrbitSource, body_from_lvlh: Rotation | None = None) -> LocalOrbitalLaw:
    """Earth pointing: body z to the Earth's centre, y opposite to the orbital momentum."""
    return LocalOrbitalLaw(orbit, 'lvlh', body_from_lvlh or Rotation.identity())


@dataclass(frozen=True)
class SunPointingLaw(_Law):
    """Body axis ``pointing_body`` on the Sun; ``secondary_body`` towards the orbit normal."""

    orbit: OrbitSource
    pointing_body: tuple[float, float, float] = (0.0, 0.0, 1.0)
    secondary_body: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def _quaternions(self, t_ns):
        r, v = self.orbit.state_gcrf(t_ns)
        sun = sun_position_gcrf(t_ns) - r
        return xyzw_from_matrix(
            frame_from_two_axes(sun, np.cross(r, v), self.pointing_body, self.secondary_body)
        )


@dataclass(frozen=True)
class YawSteeringLaw(_Law):
    """Nadir pointing yawed to keep the Sun in the body x–z plane (x towards the Sun side)."""

    orbit: OrbitSource

    def _quaternions(self, t_ns):
        r, _ = self.orbit.state_gcrf(t_ns)
        sun = sun_position_gcrf(t_ns) - r
        return xyzw_from_matrix(frame_from_two_axes(-r, sun, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)))


@dataclass(frozen=True)
class TargetPointingLaw(_Law):
    """Body axis ``pointing_body`` on an Earth-fixed target; ``secondary_body`` towards the velocity."""

    orbit: OrbitSource
    target_itrf_m: tuple[float, float, float]
    pointing_body: tuple[float, float, float] = (0.0, 0.0, 1.0)
    secondary_body: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def _quaternions(self, t_ns):
        r, v = self.orbit.state_gcrf(t_ns)
        target = itrf_from_gcrf(t_ns).inv().apply(np.asarray(self.target_itrf_m, float))
        return xyzw_from_matrix(
            frame_from_two_axes(target - r, v, self.pointing_body, self.secondary_body)
        )


def _axis_frame(axis: NDArray[np.float64]) -> Rotation:
    """A fixed rotation taking GCRF z onto ``axis`` (its x axis in the plane of GCRF z and x)."""
    z = _unit(np.asarray(axis, float))
    ref = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = _unit(ref - z * (ref @ z))
    return Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z]))  # gcrf_from_spin


@dataclass(frozen=True)
class SpinLaw(_Law):
    """Uniform spin of the body z axis about a GCRF axis: rate ``rate_rad_s``, phase at ``t0_ns``."""

    axis_gcrf: tuple[float, float, float]
    rate_rad_s: float
    t0_ns: int
    phase_rad: float = 0.0

    def _quaternions(self, t_ns):
        angle = self.phase_rad + self.rate_rad_s * (np.asarray(t_ns) - self.t0_ns) * 1e-9
        spin_from_body = xyzw_from_rotvec(np.outer(-angle, [0.0, 0.0, 1.0]))  # body_from_spin⁻¹
        spin_from_gcrf = _axis_frame(np.asarray(self.axis_gcrf)).inv().as_quat()
        return compose_xyzw(spin_from_body, np.broadcast_to(spin_from_gcrf, spin_from_body.shape))

    def _omega(self, t_ns, q):
        return np.tile([0.0, 0.0, self.rate_rad_s], (len(t_ns), 1))


@dataclass(frozen=True)
class ScanningLaw(_Law):
    """Hipparcos's revolving scanning law.

    The spin axis (body z) keeps the angle ``xi_rad`` from the Sun and revolves about the Sun
    direction in ``revolution_s``; the body spins about z in ``spin_period_s``. Body axes:
    ``body_from_gcrf = spin(Ω)ᵀ · axis_frame(ν)ᵀ`` with ν = ν₀ + 2π(t − t₀)/revolution and
    Ω = Ω₀ + 2π(t − t₀)/spin period; the Sun direction is geocentric (parallax of the orbit
    is below 1e-4 rad for a geostationary satellite and is ignored, as the mission did).
    """

    t0_ns: int
    xi_rad: float = np.radians(43.0)
    revolution_s: float = 57.0 * 86400.0
    spin_period_s: float = 2.13 * 3600.0
    nu0_rad: float = 0.0
    omega0_rad: float = 0.0

    def spin_axis_gcrf(self, t_ns: NDArray[np.int64]) -> NDArray[np.float64]:
        """The nominal spin axis, unit vectors (N, 3) in GCRF."""
        s = _unit(sun_position_gcrf(t_ns))
        north = np.array(
            [0.0, -np.sin(np.radians(23.4392911)), np.cos(np.radians(23.4392911))]
        )  # ecliptic pole
        e1 = _unit(np.cross(north, s))
        e2 = np.cross(s, e1)
        nu = self.nu0_rad + 2 * np.pi * (np.asarray(t_ns) - self.t0_ns) * 1e-9 / self.revolution_s
        return np.cos(self.xi_rad) * s + np.sin(self.xi_rad) * (
            np.cos(nu)[:, None] * e1 + np.sin(nu)[:, None] * e2
        )

    def _axis_from_gcrf(self, t_ns):
        z = self.spin_axis_gcrf(t_ns)
        s = _unit(sun_position_gcrf(t_ns))
        # x₀ in the plane of the spin axis and the Sun, pointing away from the Sun's side
        x0 = _unit(np.cross(np.cross(z, s), z))
        return xyzw_from_matrix(_rows(x0, np.cross(z, x0), z))

    def _spin(self, t_ns):
        turns = (np.asarray(t_ns) - self.t0_ns) * 1e-9 / self.spin_period_s
        return self.omega0_rad + 2 * np.pi * turns

    def _coarse_axis_frame(self, t_ns):
        """The slowly turning axis frame (≈ 1e-6 rad/s), on a 600 s grid, interpolated.

        Its rate and interpolation error (≈ ω̇ Δt², 1e-12 rad) are far below what the law
        is used for.
        """
        from replay.prediction.attitude_provider import interpolate_attitude

        step = 600 * 10**9
        lo = (int(np.min(t_ns)) // step) * step
        grid = np.arange(lo, int(np.max(t_ns)) + 2 * step, step, dtype=np.int64)
        return interpolate_attitude(
            grid,
            self._axis_from_gcrf(grid),
            np.asarray(t_ns, np.int64),
            method='LAGRANGE',
            degree=3,
        )

    def _quaternions(self, t_ns):
        return self.attitude(t_ns).body_from_gcrf_xyzw

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:  # noqa: D102
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        axis_from_gcrf, w_axis = self._coarse_axis_frame(t)
        # ω_body = R_body_from_axis ω_axis + Ω̇ ẑ (the axis frame's own slow rate, carried in)
        q, w = spin_about_z(axis_from_gcrf, w_axis, self._spin(t), 2 * np.pi / self.spin_period_s)
        return AttitudeState(t, make_continuous_nan(q), w)


__all__ = [
    'RATE_STEP_S',
    'InertialLaw',
    'LocalOrbitalLaw',
    'ScanningLaw',
    'SpinLaw',
    'SunPointingLaw',
    'TargetPointingLaw',
    'YawSteeringLaw',
    'frame_from_two_axes',
    'nadir_pointing',
]
