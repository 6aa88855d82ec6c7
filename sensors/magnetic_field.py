"""The World Magnetic Model: spherical-harmonic main field with linear secular variation.

Coefficients are read from NOAA's ``.COF`` files (Gauss coefficients g, h in nT and their
yearly rates, Schmidt semi-normalised). The field is evaluated for all epochs at once: the
loops run over the (n, m) terms, never over epochs. Positions are geocentric (ITRF); the
geodetic entry point converts from WGS84 latitude, longitude and height with ``erfa.gd2gc``.

Components: ``X`` north, ``Y`` east, ``Z`` down, in nT, in the geodetic (ellipsoidal) frame
for ``field_geodetic_nT``; ``field_itrf`` returns ITRF cartesian components in tesla.

References:
    Chulliat et al., The US/UK World Magnetic Model for 2025–2030, NOAA technical report,
    section 1.2 (equations 1–19).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import erfa
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sensors.errors import OutOfRangeError, SensorConfigError

WMM_REFERENCE_RADIUS_M = 6_371_200.0


@dataclass(frozen=True)
class MagneticModel:
    """One spherical-harmonic model (immutable). Build it with ``MagneticModel.from_cof``.

    Attributes:
        name: Model name (``WMM-2025``).
        epoch: Base epoch in decimal years.
        degree: Maximum degree n.
        g: Main-field coefficients g[n, m] at the epoch, nT.
        h: Main-field coefficients h[n, m], nT.
        g_dot: Secular variation of g, nT/year.
        h_dot: Secular variation of h, nT/year.
        valid_years: Span of validity (epoch, epoch + 5).
    """

    name: str
    epoch: float
    degree: int
    g: NDArray[np.float64]
    h: NDArray[np.float64]
    g_dot: NDArray[np.float64]
    h_dot: NDArray[np.float64]

    @property
    def valid_years(self) -> tuple[float, float]:
        """The model's span of validity, decimal years."""
        return self.epoch, self.epoch + 5.0

    @classmethod
    def from_cof(cls, path: Path | str) -> MagneticModel:
        """Read a NOAA ``WMM.COF`` file.

        Raises:
            SensorConfigError: If a line is malformed (the message gives its number).
        """
        path = Path(path)
        lines = path.read_text(encoding='ascii').splitlines()
        head = lines[0].split()
        try:
            epoch = float(head[0])
        except (IndexError, ValueError):
            raise SensorConfigError(
                path, 'magnetic_field', 'line 1', 'an epoch and a model name', repr(lines[0])
            ) from None
        rows = []
        for number, line in enumerate(lines[1:], start=2):
            parts = line.split()
            if not parts or parts[0].startswith('9999'):
                break
            try:
                n, m = int(parts[0]), int(parts[1])
                vals = [float(v) for v in parts[2:6]]
            except (IndexError, ValueError):
                raise SensorConfigError(
                    path, 'magnetic_field', f'line {number}', 'n m g h g_dot h_dot', repr(line)
                ) from None
            rows.append((n, m, *vals))
        degree = max(r[0] for r in rows)
        g, h, gd, hd = (np.zeros((degree + 1, degree + 1)) for _ in range(4))
        for n, m, a, b, c, d in rows:
            g[n, m], h[n, m], gd[n, m], hd[n, m] = a, b, c, d
        return cls(head[1] if len(head) > 1 else path.stem, epoch, degree, g, h, gd, hd)

    def _check_dates(self, year: NDArray[np.float64], strict: bool) -> None:
        lo, hi = self.valid_years
        bad = (year < lo) | (year > hi)
        if strict and bad.any():
            raise OutOfRangeError(self.name, bad, f'its validity {lo}–{hi}')

    def field_spherical_nT(
        self,
        r_m: ArrayLike,
        lat_gc_rad: ArrayLike,
        lon_rad: ArrayLike,
        year: ArrayLike,
        *,
        strict: bool = True,
    ) -> NDArray[np.float64]:
        """Field components (north, east, down) in the geocentric spherical frame, nT, (N, 3).

        Args:
            r_m: Geocentric distance, metres, shape (N,).
            lat_gc_rad: Geocentric latitude, radians.
            lon_rad: Longitude, radians (east positive).
            year: Decimal year.
            strict: Raise ``OutOfRangeError`` outside the model's five-year span.
        """
        r, lat, lon, yr = np.broadcast_arrays(
            *(
                np.atleast_1d(np.asarray(a, dtype=np.float64))
                for a in (r_m, lat_gc_rad, lon_rad, year)
            )
        )
        self._check_dates(yr, strict)
        dt = yr - self.epoch
        x = np.sin(lat)
        c = np.cos(lat)
        c_safe = np.where(np.abs(c) < 1e-12, 1e-12, c)
        ratio = WMM_REFERENCE_RADIUS_M / r
        deg = self.degree
        # Schmidt semi-normalised associated Legendre functions P[n][m](sin lat) by recursion.
        p = [[None] * (deg + 1) for _ in range(deg + 1)]
        p[0][0] = np.ones_like(x)
        for n in range(1, deg + 1):
            for m in range(n + 1):
                if n == m:
                    p[n][n] = (
                        np.sqrt((2.0 * n - 1.0) / (2.0 * n)) * c * p[n - 1][n - 1]
                        if n > 1
                        else c.copy()
                    )
                else:
                    prev2 = p[n - 2][m] if n - 2 >= m else 0.0
                    p[n][m] = (
                        (2.0 * n - 1.0) * x * p[n - 1][m] - np.sqrt((n - 1.0) ** 2 - m * m) * prev2
                    ) / np.sqrt(n * n - m * m * 1.0)
        cos_m = [np.cos(m * lon) for m in range(deg + 1)]
        sin_m = [np.sin(m * lon) for m in range(deg + 1)]
        bx = np.zeros_like(x)
        by = np.zeros_like(x)
        bz = np.zeros_like(x)
        for n in range(1, deg + 1):
            scale = ratio ** (n + 2)
            for m in range(n + 1):
                g = self.g[n, m] + dt * self.g_dot[n, m]
                h = self.h[n, m] + dt * self.h_dot[n, m]
                pnm = p[n][m]
                pn1 = p[n - 1][m] if n - 1 >= m else 0.0
                # d P / d lat = -(n sin(lat) P_n^m - sqrt(n² - m²) P_{n-1}^m) / cos(lat)
                dp = -(n * x * pnm - np.sqrt(n * n - m * m * 1.0) * pn1) / c_safe
                gc = g * cos_m[m] + h * sin_m[m]
                bx -= scale * gc * dp
                by += scale * m * (g * sin_m[m] - h * cos_m[m]) * pnm / c_safe
                bz -= (n + 1) * scale * gc * pnm
        return np.column_stack([bx, by, bz])

    def field_geodetic_nT(
        self,
        lat_rad: ArrayLike,
        lon_rad: ArrayLike,
        height_m: ArrayLike,
        year: ArrayLike,
        *,
        strict: bool = True,
    ) -> NDArray[np.float64]:
        """Field components X (north), Y (east), Z (down) in the geodetic frame, nT, (N, 3)."""
        lat, lon, hgt = np.broadcast_arrays(
            *(np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (lat_rad, lon_rad, height_m))
        )
        xyz = np.asarray(erfa.gd2gc(1, lon, lat, hgt)).reshape(-1, 3)
        r = np.linalg.norm(xyz, axis=1)
        lat_gc = np.arcsin(xyz[:, 2] / r)
        b = self.field_spherical_nT(r, lat_gc, lon, year, strict=strict)
        d = lat_gc - lat  # rotate from geocentric to geodetic north/down
        x = b[:, 0] * np.cos(d) - b[:, 2] * np.sin(d)
        z = b[:, 0] * np.sin(d) + b[:, 2] * np.cos(d)
        return np.column_stack([x, b[:, 1], z])

    def field_itrf(
        self, r_itrf_m: ArrayLike, year: ArrayLike, *, strict: bool = True
    ) -> NDArray[np.float64]:
        """Field vector in ITRF cartesian components, tesla, at ITRF positions (N, 3) metres."""
        r_vec = np.atleast_2d(np.asarray(r_itrf_m, dtype=np.float64))
        r = np.linalg.norm(r_vec, axis=1)
        lat = np.arcsin(r_vec[:, 2] / r)
        lon = np.arctan2(r_vec[:, 1], r_vec[:, 0])
        ned = self.field_spherical_nT(r, lat, lon, year, strict=strict) * 1e-9
        sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
        north = np.column_stack([-sl * co, -sl * so, cl])
        east = np.column_stack([-so, co, np.zeros_like(so)])
        down = -r_vec / r[:, None]
        return ned[:, :1] * north + ned[:, 1:2] * east + ned[:, 2:3] * down


def bundled_wmm() -> MagneticModel:
    """The World Magnetic Model 2025 shipped with marmotte (``sensors/data``, valid 2025–2030)."""
    from importlib.resources import files

    return MagneticModel.from_cof(Path(str(files('sensors') / 'data' / 'WMM2025.COF')))


def declination_inclination_deg(
    xyz_nT: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Declination D and inclination I in degrees from X, Y, Z (the NOAA tables' D and I)."""
    x, y, z = xyz_nT[:, 0], xyz_nT[:, 1], xyz_nT[:, 2]
    return np.degrees(np.arctan2(y, x)), np.degrees(np.arctan2(z, np.hypot(x, y)))


__all__ = ['WMM_REFERENCE_RADIUS_M', 'MagneticModel', 'bundled_wmm', 'declination_inclination_deg']
