"""Two dihedral sensors on one target: a two-axis sun sensor, an Earth sensor's roll and pitch.

Each dihedral angle puts the target in a half-plane bounded by that sensor's sensitive axis
(MARMOTTES §8.9, ``sensors.dihedral``): the plane spanned by the axis s and
d(α) = cos α·in0 + sin α·normal0, on the side of d(α). Two such half-planes with different
axes meet in one ray, the target's direction: the normals m = s ∧ d(α) of the two planes give
it as ±(m_a ∧ m_b), the sign that puts it on the side of d(α) of both. Where the target is
close to one sensitive axis the planes are nearly the same and the direction is undefined
(NaN): the pair's own singularity, not noise.

An angle error δα moves the direction by δα times a sensitivity that depends on where the
target is: 1 in the plane of the other axis, up to 1.25 for a two-axis sun sensor's target 60°
off its boresight on a diagonal, and without bound near the singularity. ``sensitivity`` gives it per
reading (the largest singular value of the direction's Jacobian in the two angles), so that a
filter taking the direction as an isotropic vector measurement can use the angles' σ times the
largest sensitivity met: conservative, never optimistic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.dihedral import DihedralSensor
from sensors.scene import Scene

#: Below this sine between the two planes the direction is left undefined.
MIN_PLANE_SINE = 1e-3


@dataclass(frozen=True)
class DihedralPair:
    """Two dihedral sensors with the same target, read together.

    Attributes:
        first: The first angle's sensor (e.g. a sun sensor's α, or an Earth sensor's roll).
        second: The second angle's sensor (β, or pitch), with another sensitive axis.
    """

    first: DihedralSensor
    second: DihedralSensor

    def __post_init__(self) -> None:
        s1, _, _ = self.first.plane_axes_body()
        s2, _, _ = self.second.plane_axes_body()
        if np.linalg.norm(np.cross(s1, s2)) < 1e-6:
            msg = f'{self.first.name}, {self.second.name}: expected two different sensitive axes, found {s1.tolist()} ∥ {s2.tolist()}'
            raise ValueError(msg)

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """Both angles, (N, 2) rad."""
        return np.column_stack(
            [self.first.measure(scene, body_from_gcrf), self.second.measure(scene, body_from_gcrf)]
        )

    def direction_body(self, angles: ArrayLike) -> NDArray[np.float64]:
        """The target's unit direction in the satellite frame from both angles, (N, 3).

        Rows with a NaN angle, or where the two planes nearly coincide, are NaN.
        """
        a = np.atleast_2d(np.asarray(angles, dtype=np.float64))
        normals, sides = [], []
        for sensor, alpha in ((self.first, a[:, 0]), (self.second, a[:, 1])):
            s, n0, d0 = sensor.plane_axes_body()
            d = np.cos(alpha)[:, None] * d0 + np.sin(alpha)[:, None] * n0
            normals.append(np.cross(s, d))
            sides.append(d)
        v = np.cross(normals[0], normals[1])
        size = np.linalg.norm(v, axis=1)
        with np.errstate(invalid='ignore', divide='ignore'):
            v = v / size[:, None]
        # the ray, not its opposite: on the side of d(α) of the first plane (and of the second)
        flip = np.einsum('ij,ij->i', v, sides[0]) < 0
        v[flip] *= -1.0
        bad = ~(size > MIN_PLANE_SINE) | (np.einsum('ij,ij->i', v, sides[1]) < 0)
        v[bad] = np.nan
        return v

    def sensitivity(self, angles: ArrayLike, step: float = 1e-6) -> NDArray[np.float64]:
        """How far the direction moves per radian of angle error, at most, (N,) (NaN if singular).

        The largest singular value of ∂direction/∂(angle 1, angle 2), by central differences.
        """
        a = np.atleast_2d(np.asarray(angles, dtype=np.float64))
        cols = []
        for k in range(2):
            e = np.zeros(2)
            e[k] = step
            cols.append((self.direction_body(a + e) - self.direction_body(a - e)) / (2 * step))
        jac = np.stack(cols, axis=2)  # (N, 3, 2)
        out = np.full(a.shape[0], np.nan)
        ok = np.all(np.isfinite(jac), axis=(1, 2))
        if ok.any():
            out[ok] = np.linalg.svd(jac[ok], compute_uv=False)[:, 0]
        return out


__all__ = ['MIN_PLANE_SINE', 'DihedralPair']
