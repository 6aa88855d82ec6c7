"""Orbital frames, named without ambiguity, as rotations from GCRF.

Every function returns ``<frame>_from_gcrf``: ``.apply(x_gcrf)`` gives the components in the
orbital frame. With ``q`` the unit position (radial, outward), ``w`` the unit orbital momentum
``r ∧ v / |r ∧ v|``, ``s = w ∧ q``, ``t`` the unit velocity and ``n = w ∧ t``:

- ``qsw`` (RSW, "radial, along-track, normal"): x = q, y = s, z = w. Orekit's ``QSW``; Vallado's
  and STK's "LVLH".
- ``lvlh_ccsds`` (Yamanaka–Ankersen, CCSDS, Wertz): x = s (along V-bar), y = −w (−H),
  z = −q (toward the Earth). Also the MARMOTTES Cardan "geocentric" base frame (X = s,
  Y = −w, Z = −q): at zero angles the satellite Z axis points to the Earth.
- ``tnw``: x = t (along velocity), y = n, z = w.

Never a bare "lvlh": the two communities' LVLH frames differ (x_lvlh_ccsds = y_qsw,
y = −z_qsw, z = −x_qsw).
"""

from __future__ import annotations

from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def orbital_axes_gcrf(r_gcrf: ArrayLike, v_gcrf: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """The unit vectors q, s, w, t, n in GCRF, each of shape (N, 3)."""
    r = np.atleast_2d(np.asarray(r_gcrf, dtype=np.float64))
    v = np.atleast_2d(np.asarray(v_gcrf, dtype=np.float64))
    q = _unit(r)
    w = _unit(np.cross(r, v))
    t = _unit(v)
    return {'q': q, 's': np.cross(w, q), 'w': w, 't': t, 'n': np.cross(w, t)}


def _from_rows(x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64]) -> Rotation:
    # Rows are the frame's axes in GCRF: the matrix takes GCRF components to frame components.
    return Rotation.from_matrix(np.stack([x, y, z], axis=1))


def qsw_from_gcrf(r_gcrf: ArrayLike, v_gcrf: ArrayLike) -> Rotation:
    """GCRF → QSW (radial, along-track, normal) at each epoch."""
    a = orbital_axes_gcrf(r_gcrf, v_gcrf)
    return _from_rows(a['q'], a['s'], a['w'])


def lvlh_ccsds_from_gcrf(r_gcrf: ArrayLike, v_gcrf: ArrayLike) -> Rotation:
    """GCRF → Yamanaka–Ankersen / CCSDS LVLH (x along V-bar, y = −H, z toward the Earth)."""
    a = orbital_axes_gcrf(r_gcrf, v_gcrf)
    return _from_rows(a['s'], -a['w'], -a['q'])


def tnw_from_gcrf(r_gcrf: ArrayLike, v_gcrf: ArrayLike) -> Rotation:
    """GCRF → TNW (along velocity, in-plane normal, orbital momentum)."""
    a = orbital_axes_gcrf(r_gcrf, v_gcrf)
    return _from_rows(a['t'], a['n'], a['w'])


class CardanBase(Enum):
    """Base frames Cardan sensors measure from (MARMOTTES §8.15)."""

    GEOCENTRIC = 'geocentric'  # (s, -w, -q) = lvlh_ccsds
    ORBITAL_TNW = 'orbital_tnw'  # (t, n, w)
    ORBITAL_QSW = 'orbital_qsw'  # (q, s, w)
    INERTIAL = 'inertial'  # the frame positions are given in (GCRF here)


def base_from_gcrf(base: CardanBase, r_gcrf: ArrayLike, v_gcrf: ArrayLike) -> Rotation:
    """GCRF → a Cardan base frame at each epoch."""
    if base is CardanBase.GEOCENTRIC:
        return lvlh_ccsds_from_gcrf(r_gcrf, v_gcrf)
    if base is CardanBase.ORBITAL_TNW:
        return tnw_from_gcrf(r_gcrf, v_gcrf)
    if base is CardanBase.ORBITAL_QSW:
        return qsw_from_gcrf(r_gcrf, v_gcrf)
    n = np.atleast_2d(np.asarray(r_gcrf)).shape[0]
    return Rotation.identity(n)


#: CCSDS spellings at file boundaries → marmotte frame tokens.
CCSDS_FRAMES = {
    'GCRF': 'gcrf',
    'EME2000': 'eme2000',
    'ICRF': 'icrf',
    'ITRF': 'itrf',
    'TEME': 'teme',
    'TOD': 'tod',
}

__all__ = [
    'CCSDS_FRAMES',
    'CardanBase',
    'base_from_gcrf',
    'lvlh_ccsds_from_gcrf',
    'orbital_axes_gcrf',
    'qsw_from_gcrf',
    'tnw_from_gcrf',
]
