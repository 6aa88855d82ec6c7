"""Forward-mode automatic differentiation (MARMOTTES annex G, order 1), over numpy arrays.

A ``Dual`` carries a value and its derivative with respect to one parameter (the family
parameter θ), both arrays of the same shape, so a whole scan of θ values is differentiated in
one pass. Only the operations the error functions need are defined. Derivatives are exact
(to rounding), not finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

Number = Union['Dual', float, NDArray[np.float64]]


@dataclass(frozen=True)
class Dual:
    """value + d·ε with ε² = 0: ``v`` is the value, ``d`` its derivative (same shapes)."""

    v: NDArray[np.float64]
    d: NDArray[np.float64]

    @classmethod
    def variable(cls, x: ArrayLike) -> Dual:
        """The parameter itself: derivative 1."""
        a = np.asarray(x, dtype=np.float64)
        return cls(a, np.ones_like(a))

    @classmethod
    def constant(cls, x: ArrayLike) -> Dual:
        """A constant: derivative 0."""
        a = np.asarray(x, dtype=np.float64)
        return cls(a, np.zeros_like(a))

    def __add__(self, o: Number) -> Dual:
        if isinstance(o, Dual):
            return Dual(self.v + o.v, self.d + o.d)
        return Dual(self.v + o, self.d + np.zeros_like(np.asarray(o, dtype=np.float64)))

    __radd__ = __add__

    def __neg__(self) -> Dual:
        return Dual(-self.v, -self.d)

    def __sub__(self, o: Number) -> Dual:
        return self + (-o)

    def __rsub__(self, o: Number) -> Dual:
        return (-self) + o

    def __mul__(self, o: Number) -> Dual:
        if isinstance(o, Dual):
            return Dual(self.v * o.v, self.d * o.v + self.v * o.d)
        return Dual(self.v * o, self.d * o)

    __rmul__ = __mul__

    def __truediv__(self, o: Number) -> Dual:
        if isinstance(o, Dual):
            return Dual(self.v / o.v, (self.d * o.v - self.v * o.d) / (o.v * o.v))
        return Dual(self.v / o, self.d / o)

    def __rtruediv__(self, o: Number) -> Dual:
        return Dual.constant(o) / self if not isinstance(o, Dual) else o / self

    def __getitem__(self, key: object) -> Dual:
        return Dual(self.v[key], self.d[key])


def _lift(x: Number) -> Dual:
    return x if isinstance(x, Dual) else Dual.constant(x)


def sin(x: Number) -> Dual:
    """sin, with d sin = cos dx."""
    x = _lift(x)
    return Dual(np.sin(x.v), np.cos(x.v) * x.d)


def cos(x: Number) -> Dual:
    """cos, with d cos = −sin dx."""
    x = _lift(x)
    return Dual(np.cos(x.v), -np.sin(x.v) * x.d)


def sqrt(x: Number) -> Dual:
    """Sqrt (the derivative is infinite at 0: callers keep away from it)."""
    x = _lift(x)
    r = np.sqrt(np.maximum(x.v, 0.0))
    with np.errstate(divide='ignore', invalid='ignore'):
        return Dual(r, np.where(r > 0, x.d / (2.0 * r), np.inf * np.sign(x.d)))


def arccos(x: Number) -> Dual:
    """Arccos of a value clipped to [−1, 1]; d = −dx / sqrt(1 − x²)."""
    x = _lift(x)
    c = np.clip(x.v, -1.0, 1.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        return Dual(np.arccos(c), -x.d / np.sqrt(1.0 - c * c))


def arcsin(x: Number) -> Dual:
    """Arcsin of a value clipped to [−1, 1]."""
    x = _lift(x)
    c = np.clip(x.v, -1.0, 1.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        return Dual(np.arcsin(c), x.d / np.sqrt(1.0 - c * c))


def arctan2(y: Number, x: Number) -> Dual:
    """atan2(y, x) (ordinate first); d = (x dy − y dx) / (x² + y²)."""
    y, x = _lift(y), _lift(x)
    with np.errstate(divide='ignore', invalid='ignore'):
        return Dual(np.arctan2(y.v, x.v), (x.v * y.d - y.v * x.d) / (x.v * x.v + y.v * y.v))


def angle_over_sine(s: Dual, c: Dual) -> Dual:
    """atan2(√s, c) / √s, smooth at s = 0 (the rotation angle of a quaternion over |e|)."""
    r = np.sqrt(np.maximum(s.v, 0.0))
    small = r < 1e-6
    with np.errstate(divide='ignore', invalid='ignore'):
        a = np.arctan2(r, c.v)
        value = np.where(small, 1.0 / c.v - s.v / (3.0 * c.v**3), a / r)
        # d/ds [atan2(r, c)/r] = (c/(r² + c²) / (2r) − a/(2 r³)) ; d/dc = −1/(r² + c²)
        ds = np.where(small, -1.0 / (3.0 * c.v**3), (c.v / (s.v + c.v * c.v) - a / r) / (2.0 * s.v))
        dc = np.where(small, -1.0 / c.v**2 + s.v / c.v**4, -1.0 / (s.v + c.v * c.v))
    return Dual(value, ds * s.d + dc * c.d)


# --- 3-vectors as tuples of Duals -----------------------------------------------------------

Vec = tuple[Dual, Dual, Dual]


def vconst(v: ArrayLike, shape: tuple[int, ...]) -> Vec:
    """A constant vector, broadcast to ``shape`` (one component per Dual)."""
    a = np.asarray(v, dtype=np.float64)
    return tuple(Dual.constant(np.broadcast_to(a[..., i], shape).copy()) for i in range(3))  # type: ignore[return-value]


def dot(a: Vec, b: Vec) -> Dual:
    """A · b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    """A ∧ b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def scale(a: Vec, k: Number) -> Vec:
    """K a."""
    return (a[0] * k, a[1] * k, a[2] * k)


def add(a: Vec, b: Vec) -> Vec:
    """A + b."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def normalized(a: Vec) -> Vec:
    """A / |a|."""
    n = sqrt(dot(a, a))
    return (a[0] / n, a[1] / n, a[2] / n)


def values(a: Vec) -> NDArray[np.float64]:
    """The vector's values, shape (..., 3)."""
    return np.stack([a[0].v, a[1].v, a[2].v], axis=-1)


__all__ = [
    'Dual',
    'angle_over_sine',
    'arccos',
    'arcsin',
    'arctan2',
    'cos',
    'cross',
    'dot',
    'normalized',
    'sin',
    'sqrt',
    'values',
    'vconst',
]
