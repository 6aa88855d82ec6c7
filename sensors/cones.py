"""Cones on the unit sphere, and fields of view built from them (MARMOTTES §8.5, table 2).

Fields combine by union, intersection, difference, margin and displacement.

A ``Cone`` is the spherical cap of unit vectors within ``half_angle`` of ``axis`` (a plane is
the cap of half-angle π/2: a hemisphere). A field is a tree of such caps; ``contains`` works on
(N, 3) arrays of unit vectors expressed in the field's own frame (the sensor frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation


def _unit(v: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def angle_between(u: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Angle between vectors, radians, in [0, π] (atan2 form: accurate near 0 and π)."""
    a = np.asarray(u, dtype=np.float64)
    b = np.asarray(v, dtype=np.float64)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum('...i,...i->...', a, b))


class Field:
    """A zone of the unit sphere."""

    def contains(self, u: NDArray[np.float64]) -> NDArray[np.bool_]:
        """True where the unit vectors (N, 3) lie in the zone."""
        raise NotImplementedError

    def with_margin(self, margin_rad: float) -> Field:
        """The zone grown (margin > 0) or shrunk (< 0) by an angle."""
        raise NotImplementedError

    def __or__(self, other: Field) -> Field:
        return Union(self, other)

    def __and__(self, other: Field) -> Field:
        return Intersection(self, other)

    def __sub__(self, other: Field) -> Field:
        return Difference(self, other)


@dataclass(frozen=True)
class Cone(Field):
    """The cap within ``half_angle`` (radians, in [0, π]) of the unit ``axis``."""

    axis: NDArray[np.float64]
    half_angle: float

    def __post_init__(self) -> None:
        object.__setattr__(self, 'axis', _unit(self.axis))
        if not 0.0 <= self.half_angle <= np.pi:
            msg = f'cone half-angle: expected a value in [0, π] rad, found {self.half_angle}'
            raise ValueError(msg)

    def contains(self, u: NDArray[np.float64]) -> NDArray[np.bool_]:
        """True where ``angle(u, axis) <= half_angle``."""
        return angle_between(u, self.axis) <= self.half_angle

    def with_margin(self, margin_rad: float) -> Field:
        """A cap of half-angle clipped to [0, π]."""
        return Cone(self.axis, float(np.clip(self.half_angle + margin_rad, 0.0, np.pi)))


@dataclass(frozen=True)
class Union(Field):
    """Points in either zone."""

    a: Field
    b: Field

    def contains(self, u: NDArray[np.float64]) -> NDArray[np.bool_]:  # noqa: D102
        return self.a.contains(u) | self.b.contains(u)

    def with_margin(self, margin_rad: float) -> Field:  # noqa: D102
        return Union(self.a.with_margin(margin_rad), self.b.with_margin(margin_rad))


@dataclass(frozen=True)
class Intersection(Field):
    """Points in both zones."""

    a: Field
    b: Field

    def contains(self, u: NDArray[np.float64]) -> NDArray[np.bool_]:  # noqa: D102
        return self.a.contains(u) & self.b.contains(u)

    def with_margin(self, margin_rad: float) -> Field:  # noqa: D102
        return Intersection(self.a.with_margin(margin_rad), self.b.with_margin(margin_rad))


@dataclass(frozen=True)
class Difference(Field):
    """Points in ``a`` but not in ``b``; a margin grows ``a`` and shrinks ``b``."""

    a: Field
    b: Field

    def contains(self, u: NDArray[np.float64]) -> NDArray[np.bool_]:  # noqa: D102
        return self.a.contains(u) & ~self.b.contains(u)

    def with_margin(self, margin_rad: float) -> Field:  # noqa: D102
        return Difference(self.a.with_margin(margin_rad), self.b.with_margin(-margin_rad))


@dataclass(frozen=True)
class Displaced(Field):
    """A zone moved by a rotation: contains ``rotation.apply(u0)`` for every ``u0`` in ``field``."""

    rotation: Rotation
    field: Field

    def contains(self, u: NDArray[np.float64]) -> NDArray[np.bool_]:  # noqa: D102
        return self.field.contains(self.rotation.inv().apply(u))

    def with_margin(self, margin_rad: float) -> Field:  # noqa: D102
        return Displaced(self.rotation, self.field.with_margin(margin_rad))


@dataclass(frozen=True)
class WholeSphere(Field):
    """Every direction (a pseudo-sensor's field)."""

    def contains(self, u: NDArray[np.float64]) -> NDArray[np.bool_]:  # noqa: D102
        return np.ones(np.asarray(u).shape[0], dtype=bool)

    def with_margin(self, margin_rad: float) -> Field:  # noqa: D102
        return self


def double_dihedral(
    half_width_1_rad: float,
    half_width_2_rad: float,
    boresight: ArrayLike = (1.0, 0.0, 0.0),
    axis_1: ArrayLike = (0.0, 0.0, 1.0),
) -> Field:
    """The classic sun-sensor field: a double dihedral centred on ``boresight``.

    It spans ±w1 about ``axis_1`` and ±w2 about the third axis (MARMOTTES fig. 10: an
    intersection of four hemispheres).
    """
    b = _unit(boresight)
    a1 = _unit(axis_1)
    a2 = np.cross(a1, b)
    # Hemisphere normals tilted by the half-widths from the in-plane perpendiculars.
    p1 = np.cross(a1, b)
    h1 = Cone(np.sin(half_width_1_rad) * b + np.cos(half_width_1_rad) * p1, np.pi / 2) & Cone(
        np.sin(half_width_1_rad) * b - np.cos(half_width_1_rad) * p1, np.pi / 2
    )
    p2 = np.cross(a2, b)
    h2 = Cone(np.sin(half_width_2_rad) * b + np.cos(half_width_2_rad) * p2, np.pi / 2) & Cone(
        np.sin(half_width_2_rad) * b - np.cos(half_width_2_rad) * p2, np.pi / 2
    )
    return h1 & h2


__all__ = [
    'Cone',
    'Difference',
    'Displaced',
    'Field',
    'Intersection',
    'Union',
    'WholeSphere',
    'angle_between',
    'double_dihedral',
]
