"""The scene at N epochs: where the spacecraft is, and the environment every target needs.

A ``Scene`` holds recorded UTC epochs and the spacecraft's GCRF position and velocity; the
Sun, the Moon and the Earth's orientation are computed once, on first use, and cached. It
holds no attitude: attitudes are passed to the sensors' models separately, so one scene
serves every candidate attitude of a resolution.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.earth_rotation import itrf_from_gcrf
from sensors.ephemerides import moon_position_gcrf, sun_position_gcrf
from sensors.magnetic_field import MagneticModel
from sensors.orbit import OrbitSource
from sensors.timescales import decimal_year_from_utc_ns


@dataclass(frozen=True, eq=False)
class Scene:
    """Spacecraft positions and the environment at N epochs (immutable; cached lookups).

    Attributes:
        t_ns: Recorded UTC epochs, int64 ns, shape (N,).
        r_gcrf: Spacecraft position, metres, shape (N, 3).
        v_gcrf: Spacecraft velocity, m/s, shape (N, 3).
        magnetic_model: Field model for magnetic targets (``None`` if none is needed).
        dut1_s: UT1 − UTC, seconds (scalar or (N,)).
    """

    t_ns: NDArray[np.int64]
    r_gcrf: NDArray[np.float64]
    v_gcrf: NDArray[np.float64]
    magnetic_model: MagneticModel | None = None
    dut1_s: float | NDArray[np.float64] = 0.0
    extras: dict[str, NDArray[np.float64]] = field(default_factory=dict)

    @classmethod
    def from_orbit(
        cls, orbit: OrbitSource, t_ns: ArrayLike, *, magnetic_model: MagneticModel | None = None
    ) -> Scene:
        """Evaluate an orbit source at the epochs."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        r, v = orbit.state_gcrf(t)
        return cls(t, r, v, magnetic_model)

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def take(self, rows: NDArray[np.int64]) -> Scene:
        """The scene at some of its epochs (repeats allowed), keeping what was already computed."""
        out = Scene(
            self.t_ns[rows],
            self.r_gcrf[rows],
            self.v_gcrf[rows],
            self.magnetic_model,
            self.dut1_s if np.ndim(self.dut1_s) == 0 else np.asarray(self.dut1_s)[rows],
            {k: v[rows] for k, v in self.extras.items()},
        )
        for name in ('sun_gcrf', 'moon_gcrf', 'r_itrf', 'decimal_year'):
            if name in self.__dict__:
                out.__dict__[name] = self.__dict__[name][rows]
        if 'itrf_from_gcrf' in self.__dict__:
            out.__dict__['itrf_from_gcrf'] = self.__dict__['itrf_from_gcrf'][rows]
        return out

    @cached_property
    def sun_gcrf(self) -> NDArray[np.float64]:
        """Earth-centre → Sun, metres, (N, 3)."""
        return sun_position_gcrf(self.t_ns)

    @cached_property
    def moon_gcrf(self) -> NDArray[np.float64]:
        """Earth-centre → Moon, metres, (N, 3)."""
        return moon_position_gcrf(self.t_ns)

    @cached_property
    def itrf_from_gcrf(self) -> Rotation:
        """GCRF → ITRF rotation, (N,)."""
        return itrf_from_gcrf(self.t_ns, dut1_s=self.dut1_s)

    @cached_property
    def r_itrf(self) -> NDArray[np.float64]:
        """Spacecraft position in ITRF, metres, (N, 3)."""
        return self.itrf_from_gcrf.apply(self.r_gcrf)

    @cached_property
    def decimal_year(self) -> NDArray[np.float64]:
        """Epochs as decimal years (for the magnetic field model)."""
        return decimal_year_from_utc_ns(self.t_ns)


__all__ = ['Scene']
