"""One-parameter attitude families left by two setpoints of one kind (MARMOTTES §6).

Two geometric setpoints — inertial v1 on the satellite cone (a1, μ1), v2 on (a2, μ2) — leave a
set of families θ ↦ attitude, built in the canonical satellite frame of §6.1.1
(i = (a1 − (a1·a2) a2)/sin γ, j = −(a1 ∧ a2)/sin γ, k = a2) with the six models of §6.1.5:

1. general: v1(θ) on the cone, v2 from φ± = λ ± arccos(…) (eqs. 2–3), on the θ domain of
   table 1 (up to two intervals), two branches;
2. continuation at θ = 0 (γ = μ1, α12 = μ2, μ1 ≠ π/2): eqs. 7–8;
3. continuation at θ = 0 with μ1 = π/2: eq. 9;
4. continuation at θ = π (γ = π − μ1, α12 = π − μ2, μ1 ≠ π/2): eqs. 10–11;
5. continuation at θ = π with μ1 = π/2: eq. 12;
6. fixed-vector families: v1 = ±a2 (or v2 = ±a1) fixed and the attitude turning about it,
   at the singular points, for μ1 = μ2 = γ = α12 = π/2, and for aligned targets (α12 = 0 or
   π: v1 at an intersection of the two cones, annex F). Equal cones with aligned targets are
   ill-posed.

Two kinematic setpoints Ω·a1 = ω1, Ω·a2 = ω2 leave Ω(θ) = u + θ v (eq. 13–14) with
|Ω| ≤ ω_max (eq. 15); the attitude is the previous one turned by Ω over the step h (eq. 16–17).

Every family answers ``image(θ, u_in)``: the satellite-frame image of an inertial vector, as
``Dual`` numbers (value and exact derivative in θ), and ``attitude(θ)``: ``body_from_gcrf``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct import dual as ad
from reconstruct import scan_kernel as sk
from reconstruct.dual import Dual, Vec

TWO_PI = 2.0 * np.pi


class IllPosed(ValueError):
    """The two setpoints do not reduce the attitude to one-parameter families (equal cones)."""


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.sqrt(v @ v)


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """A ∧ b for two 3-vectors (np.cross's broadcasting costs ten times more per call)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _any_perpendicular(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Annex C: a unit vector orthogonal to a."""
    k = int(np.argmin(np.abs(a)))
    e = np.zeros(3)
    e[k] = 1.0
    return _unit(_cross(a, e))


def _triad_matrix(u1: NDArray[np.float64], u2: NDArray[np.float64]) -> NDArray[np.float64]:
    t1 = _unit(u1)
    t2 = _unit(_cross(u1, u2))
    return np.column_stack([t1, t2, _cross(t1, t2)])


def _rotation_between(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Annex D: the smallest rotation (matrix) taking unit a to unit b."""
    a, b = _unit(a), _unit(b)
    c = float(a @ b)
    if c < -1.0 + 1e-15:
        axis = _any_perpendicular(a)
        return Rotation.from_rotvec(np.pi * axis).as_matrix()
    v = _cross(a, b)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def cone_intersections(
    u: NDArray[np.float64], alpha: float, v: NDArray[np.float64], beta: float, tol: float
) -> list[NDArray[np.float64]]:
    """Annex F: the points on both cones (u, α) and (v, β) (unit axes, not coaxial): 0, 1 or 2.

    Points closer than 2e-7 rad count as one (tangent cones).
    """
    uv = float(u @ v)
    den = 1.0 - uv * uv
    a = (np.cos(alpha) - uv * np.cos(beta)) / den
    b = (np.cos(beta) - uv * np.cos(alpha)) / den
    base = a * u + b * v
    rest = 1.0 - float(base @ base)
    if rest < -tol:
        return []
    # Tangent cones: rounding in ``rest`` (~1e-16) would split the touching point into two
    # about 1e-8 apart (a square root of it), so below c = 1e-7 the cones count as tangent.
    c = np.sqrt(max(rest, 0.0) / den)
    w = _cross(u, v)
    if c < max(tol, 1e-7):
        return [_unit(base)]
    return [_unit(base + c * w), _unit(base - c * w)]


@dataclass
class Family:
    """One family: the θ intervals it lives on and how it turns inertial vectors into satellite ones."""

    model: str
    intervals: list[tuple[float, float]]
    body_from_canonical: NDArray[np.float64]

    def image_canonical(self, theta: Dual, u_in: NDArray[np.float64]) -> Vec:
        """Canonical-frame image of an inertial vector at each θ."""
        raise NotImplementedError

    def image(self, theta: Dual, u_in: NDArray[np.float64]) -> Vec:
        """Satellite-frame image of an inertial vector at each θ."""
        c = self.image_canonical(theta, u_in)
        m = self.body_from_canonical
        return tuple(c[0] * m[i, 0] + c[1] * m[i, 1] + c[2] * m[i, 2] for i in range(3))  # type: ignore[return-value]

    def attitude(self, theta: NDArray[np.float64]) -> Rotation:
        """``body_from_gcrf`` at each θ (from the images of the inertial axes)."""
        t = Dual.constant(np.atleast_1d(theta))
        cols = [ad.values(self.image(t, e)) for e in np.eye(3)]
        return Rotation.from_matrix(np.stack(cols, axis=-1))

    def packed(self) -> NDArray[np.float64]:
        """The family as one row of ``scan_kernel`` (Q(θ) = B C(θ) W)."""
        raise NotImplementedError

    def _row(self, kind: int, w: NDArray[np.float64]) -> NDArray[np.float64]:
        row = np.zeros(sk.FAMILY_ROW)
        row[sk.KIND] = kind
        row[sk.B0 : sk.B0 + 9] = self.body_from_canonical.ravel()
        row[sk.W0 : sk.W0 + 9] = w.ravel()
        return row


@dataclass
class PairFamily(Family):
    """A family where both targets move: TRIAD of (v1(θ), v2(θ)) against (v1_in, v2_in)."""

    v1_in: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    v2_in: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    mu1: float = 0.0
    mu2: float = 0.0
    gamma: float = 0.0
    alpha: float = 0.0
    branch: int = 1

    inertial: NDArray[np.float64] | None = None  # the TRIAD of (v1_in, v2_in), if known

    def __post_init__(self) -> None:
        if self.inertial is None:
            self.inertial = _triad_matrix(self.v1_in, self.v2_in)
        self._inertial = self.inertial

    def packed(self) -> NDArray[np.float64]:  # noqa: D102
        row = self._row(sk.PAIR, self._inertial.T)
        row[sk.MODEL] = sk.MODELS.index(self.model)
        row[sk.BRANCH] = self.branch
        row[sk.GAMMA : sk.ALPHA + 1] = self.gamma, self.mu1, self.mu2, self.alpha
        row[sk.SG : sk.TM2 + 1] = (
            np.sin(self.gamma), np.cos(self.gamma), np.sin(self.mu1), np.cos(self.mu1),
            np.sin(self.mu2), np.cos(self.mu2), np.cos(self.alpha), np.tan(self.mu2),
        )  # fmt: skip
        return row

    def v1(self, theta: Dual) -> Vec:
        """The first target's image in the canonical frame at each θ (§6.1.1)."""
        sg, cg = np.sin(self.gamma), np.cos(self.gamma)
        sm, cm = np.sin(self.mu1), np.cos(self.mu1)
        ct, st = ad.cos(theta), ad.sin(theta)
        return (sg * cm - cg * sm * ct, -sm * st, cg * cm + sg * sm * ct)

    def phi(self, theta: Dual, v1: Vec) -> Dual:
        """The phase of v2 on its cone, by the family's model."""
        s = float(self.branch)
        m1, m2, al = self.mu1, self.mu2, self.alpha
        if self.model == 'general':
            lam = ad.arctan2(v1[1], v1[0])
            frac = (np.cos(al) - v1[2] * np.cos(m2)) / (np.sin(m2) * ad.sqrt(1.0 - v1[2] * v1[2]))
            return lam + s * ad.arccos(frac)
        half = theta * 0.5
        if self.model == 'continuation_0':
            lam0 = ad.arctan2(-ad.cos(half), ad.sin(half) * np.cos(m1))
            sh = ad.sin(half)
            frac = (sh * (np.sin(m1) * np.cos(m2))) / (
                np.sin(m2) * ad.sqrt(1.0 - sh * sh * np.sin(m1) ** 2)
            )
            return lam0 + s * ad.arccos(frac)
        if self.model == 'continuation_0_right':
            x = ad.arcsin((ad.sin(half) / ad.cos(half)) / np.tan(m2))
            return (np.pi + x) if s > 0 else -x
        if self.model == 'continuation_pi':
            lampi = ad.arctan2(-ad.sin(half), ad.cos(half) * np.cos(m1))
            ch = ad.cos(half)
            frac = (ch * (-np.sin(m1) * np.cos(m2))) / (
                np.sin(m2) * ad.sqrt(1.0 - ch * ch * np.sin(m1) ** 2)
            )
            return lampi + s * ad.arccos(frac)
        if self.model == 'continuation_pi_right':
            g = (np.pi - theta) * 0.5
            x = ad.arcsin((ad.sin(g) / ad.cos(g)) / np.tan(m2))
            return (np.pi - x) if s > 0 else x
        msg = f'unknown model {self.model}'
        raise ValueError(msg)

    def image_canonical(self, theta: Dual, u_in: NDArray[np.float64]) -> Vec:  # noqa: D102
        v1 = self.v1(theta)
        ph = self.phi(theta, v1)
        s2, c2 = np.sin(self.mu2), np.cos(self.mu2)
        v2 = (ad.cos(ph) * s2, ad.sin(ph) * s2, Dual.constant(np.full_like(theta.v, c2)))
        t1 = v1
        t2 = ad.normalized(ad.cross(v1, v2))
        t3 = ad.cross(t1, t2)
        w = self._inertial.T @ u_in  # coordinates of u on the inertial triad
        return tuple(t1[i] * w[0] + t2[i] * w[1] + t3[i] * w[2] for i in range(3))  # type: ignore[return-value]


@dataclass
class FixedFamily(Family):
    """A fixed-vector family: a base attitude turned by θ about a fixed canonical vector p."""

    axis: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    canonical_from_inertial0: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))

    def packed(self) -> NDArray[np.float64]:  # noqa: D102
        row = self._row(sk.FIXED, self.canonical_from_inertial0)
        row[sk.P0 : sk.P0 + 3] = self.axis
        return row

    def image_canonical(self, theta: Dual, u_in: NDArray[np.float64]) -> Vec:  # noqa: D102
        w = self.canonical_from_inertial0 @ u_in
        p = self.axis
        c, s = ad.cos(theta), ad.sin(theta)
        pxw = _cross(p, w)
        pw = float(p @ w)
        return tuple(c * w[i] + s * pxw[i] + (1.0 - c) * (p[i] * pw) for i in range(3))  # type: ignore[return-value]


def _canonical(
    a1: NDArray[np.float64], a2: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float]:
    """(body_from_canonical, γ)."""
    k = _unit(a2)
    c = float(np.clip(_unit(a1) @ k, -1.0, 1.0))
    s = np.sqrt(max(0.0, 1.0 - c * c))
    i = _any_perpendicular(k) if s < 1e-12 else (_unit(a1) - c * k) / s
    j = _cross(k, i)
    return np.column_stack([i, j, k]), float(np.arccos(c))


def theta_domain(c_min: float, c_max: float) -> list[tuple[float, float]]:
    """Table 1: the θ intervals where c_min ≤ cos θ ≤ c_max; an interval through π is one piece."""
    if c_max < -1.0 or c_min > 1.0 or c_min > c_max:
        return []
    lo_c, hi_c = max(c_min, -1.0), min(c_max, 1.0)
    if lo_c <= -1.0 and hi_c >= 1.0:
        return [(-np.pi, np.pi)]
    if lo_c <= -1.0:  # cos θ ≤ c_max: around π
        b = float(np.arccos(hi_c))
        return [(b, TWO_PI - b)]
    if hi_c >= 1.0:  # cos θ ≥ c_min: around 0
        a = float(np.arccos(lo_c))
        return [(-a, a)]
    a, b = float(np.arccos(lo_c)), float(np.arccos(hi_c))
    return [(-a, -b), (b, a)]


def _sector_intervals(
    w: NDArray[np.float64], gamma: float, mu1: float
) -> tuple[float, float] | bool | None:
    """Where v1(θ) · w ≥ 0 for the canonical-frame sector w: an arc, or every θ, or none.

    Returns (centre − h, centre + h), True (every θ) or False (none).

    v1(θ) · w = A + B cos θ + C sin θ (§6.1.1's v1), so the set is an arc of the circle.
    """
    sg, cg, sm, cm = np.sin(gamma), np.cos(gamma), np.sin(mu1), np.cos(mu1)
    a = w[0] * sg * cm + w[2] * cg * cm
    b = -w[0] * cg * sm + w[2] * sg * sm
    c = -w[1] * sm
    r = float(np.hypot(b, c))
    if r <= abs(a):
        return bool(a >= 0)
    centre = float(np.arctan2(c, b))
    half = float(np.arccos(np.clip(-a / r, -1.0, 1.0)))
    return centre - half, centre + half


def _cut(
    intervals: list[tuple[float, float]], arc: tuple[float, float]
) -> list[tuple[float, float]]:
    """Intersect θ intervals with an arc of the circle (shifted by whole turns to meet them)."""
    out = []
    for lo, hi in intervals:
        for k in (-2, -1, 0, 1, 2):
            s_lo, s_hi = arc[0] + k * TWO_PI, arc[1] + k * TWO_PI
            a, b = max(lo, s_lo), min(hi, s_hi)
            if b > a:
                out.append((a, b))
    return out


def restrict_to_sector(families: list[Family], sector1_body: NDArray[np.float64]) -> list[Family]:
    """Cut each family's θ domain to where the first target's image lies in its sector (§6.1.4).

    Fixed-vector families keep or lose their whole domain by where their fixed first target
    lies; a family whose domain vanishes is dropped.
    """
    out: list[Family] = []
    for fam in families:
        w = fam.body_from_canonical.T @ _unit(sector1_body)
        if isinstance(fam, PairFamily):
            arc = _sector_intervals(w, fam.gamma, fam.mu1)
            if arc is True:
                out.append(fam)
            elif arc is not False:
                fam.intervals = _cut(fam.intervals, arc)  # type: ignore[arg-type]
                if fam.intervals:
                    out.append(fam)
        elif isinstance(fam, FixedFamily) and fam.model in ('fixed_v1', 'aligned'):
            if float(fam.axis @ w) >= -1e-12:
                out.append(fam)
        else:
            out.append(fam)  # v2 fixed: v1 moves; its sector is checked on the candidates
    return out


def _aligned_families(
    v1_in: NDArray[np.float64],
    a1c: NDArray[np.float64],
    mu1: float,
    k2: NDArray[np.float64],
    mu2: float,
    body_from_can: NDArray[np.float64],
    tol: float,
) -> list[Family]:
    """Aligned targets: v1 lies on both (a1, μ1) and (k2 = ±a2, μ2); the attitude turns about it.

    ``a1c`` is a1 in the canonical frame. Annex F gives v1 at the cones' intersections.

    Raises:
        IllPosed: Equal cones on the one target.
    """
    if abs(abs(float(a1c @ k2)) - 1.0) < tol:
        same = (float(a1c @ k2) > 0 and abs(mu1 - mu2) < tol) or (
            float(a1c @ k2) < 0 and abs(mu1 - (np.pi - mu2)) < tol
        )
        if same:
            msg = 'two setpoints on one target with equal cones leave two degrees of freedom'
            raise IllPosed(msg)
        return []
    full = [(-np.pi, np.pi)]
    return [
        FixedFamily(
            'aligned',
            full,
            body_from_can,
            axis=p,
            canonical_from_inertial0=_rotation_between(v1_in, p),
        )
        for p in cone_intersections(a1c, mu1, k2, mu2, tol)
    ]


def geometric_families(
    v1_in: NDArray[np.float64],
    a1: NDArray[np.float64],
    mu1: float,
    v2_in: NDArray[np.float64],
    a2: NDArray[np.float64],
    mu2: float,
    *,
    tol: float = 1e-10,
) -> list[Family]:
    """The families of §6.1 for two geometric setpoints (all satellite vectors unit).

    Raises:
        IllPosed: Aligned targets on equal cones.
    """
    v1_in, v2_in, a1, a2 = _unit(v1_in), _unit(v2_in), _unit(a1), _unit(a2)
    cos_alpha = float(np.clip(v1_in @ v2_in, -1.0, 1.0))
    alpha = float(np.arccos(cos_alpha))
    body_from_can, gamma = _canonical(a1, a2)
    a1c = body_from_can.T @ a1
    k = np.array([0.0, 0.0, 1.0])
    full = [(-np.pi, np.pi)]

    if alpha < tol or alpha > np.pi - tol:
        k2 = k if alpha < tol else -k
        return _aligned_families(v1_in, a1c, mu1, k2, mu2, body_from_can, tol)

    inertial = _triad_matrix(v1_in, v2_in)

    def fixed_v1(p: NDArray[np.float64], v2c0: NDArray[np.float64]) -> FixedFamily:
        base = _triad_matrix(p, v2c0) @ inertial.T
        return FixedFamily('fixed_v1', full, body_from_can, axis=p, canonical_from_inertial0=base)

    def fixed_v2(p: NDArray[np.float64], v1c0: NDArray[np.float64]) -> FixedFamily:
        base = _triad_matrix(v1c0, p) @ inertial.T
        return FixedFamily('fixed_v2', full, body_from_can, axis=p, canonical_from_inertial0=base)

    def pair(model: str, interval: tuple[float, float]) -> list[Family]:
        return [
            PairFamily(
                model,
                [interval],
                body_from_can,
                v1_in=v1_in,
                v2_in=v2_in,
                mu1=mu1,
                mu2=mu2,
                gamma=gamma,
                alpha=alpha,
                branch=s,
                inertial=inertial,
            )
            for s in (1, -1)
        ]

    v2_on_cone = np.array([np.sin(mu2), 0.0, np.cos(mu2)])
    right1 = abs(mu1 - np.pi / 2) < tol and abs(gamma - np.pi / 2) < tol
    families: list[Family] = []
    if right1 and abs(mu2 - np.pi / 2) < tol and abs(alpha - np.pi / 2) < tol:
        # μ1 = μ2 = γ = α12 = π/2: v1 = ±a2 fixed, and v2 = ±a1 fixed.
        families.append(fixed_v1(k, v2_on_cone))
        families.append(fixed_v1(-k, v2_on_cone))
        families.append(fixed_v2(a1c, k))
        families.append(fixed_v2(-a1c, k))
        return families
    if abs(np.sin(gamma)) < tol:
        # Collinear axes: v1z is constant; the domain is all or nothing (table 1 degenerates).
        v1z = np.cos(gamma) * np.cos(mu1)
        ok = np.cos(alpha + mu2) - tol <= v1z <= np.cos(alpha - mu2) + tol
        return pair('general', (-np.pi, np.pi)) if ok else []
    if right1:
        c_min, c_max = np.cos(alpha + mu2), np.cos(alpha - mu2)
    else:
        den = np.sin(gamma) * np.sin(mu1)
        c_min = (np.cos(alpha + mu2) - np.cos(gamma) * np.cos(mu1)) / den
        c_max = (np.cos(alpha - mu2) - np.cos(gamma) * np.cos(mu1)) / den
    sing0 = abs(gamma - mu1) < tol and abs(alpha - mu2) < tol
    sing_pi = abs(gamma - (np.pi - mu1)) < tol and abs(alpha - (np.pi - mu2)) < tol
    # At a singular point the domain touches θ = 0 (c_max = 1) or θ = π (c_min = −1): keep it in.
    for lo, hi in theta_domain(c_min - (tol if sing_pi else 0.0), c_max + (tol if sing0 else 0.0)):
        if sing0 and lo <= 0.0 <= hi:
            families.append(fixed_v1(k, v2_on_cone))
            families += pair('continuation_0_right' if right1 else 'continuation_0', (lo, hi))
        elif sing_pi and lo <= np.pi <= hi:
            families.append(fixed_v1(-k, np.array([np.sin(mu2), 0.0, np.cos(mu2)])))
            families += pair('continuation_pi_right' if right1 else 'continuation_pi', (lo, hi))
        else:
            families += pair('general', (lo, hi))
    return families


@dataclass
class KinematicFamily:
    """Ω(θ) = u + θ v satisfying two rate setpoints, the attitude turned by Ω over h (§6.2).

    ``attitude(θ) = exp(−Ω(θ) h) · body_from_gcrf_prev``: body rates, satellite frame.
    """

    u: NDArray[np.float64]
    v: NDArray[np.float64]
    h: float
    body_from_gcrf_prev: Rotation
    theta_max: float

    @property
    def intervals(self) -> list[tuple[float, float]]:
        """The one interval |θ| ≤ θ_max (empty when |u| > ω_max)."""
        return [(-self.theta_max, self.theta_max)] if self.theta_max >= 0 else []

    def packed(self) -> NDArray[np.float64]:
        """The family as one row of ``scan_kernel`` (B = I, W = the previous attitude)."""
        row = np.zeros(sk.FAMILY_ROW)
        row[sk.KIND] = sk.RATE
        row[sk.B0 : sk.B0 + 9] = np.eye(3).ravel()
        row[sk.W0 : sk.W0 + 9] = self.body_from_gcrf_prev.as_matrix().ravel()
        row[sk.P0 : sk.P0 + 3] = self.u
        row[sk.V0 : sk.V0 + 3] = self.v
        row[sk.H] = self.h
        return row

    def omega(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Ω(θ), rad/s, (K, 3)."""
        return self.u[None, :] + np.asarray(theta)[:, None] * self.v[None, :]

    def image(self, theta: Dual, u_in: NDArray[np.float64]) -> Vec:
        """exp(−Ω h) applied to the previous image of u (Rodrigues, smooth at Ω = 0)."""
        w = self.body_from_gcrf_prev.apply(u_in)
        rho = tuple(
            Dual.constant(np.full_like(theta.v, -self.h * self.u[i]))
            + theta * (-self.h * self.v[i])
            for i in range(3)
        )
        s = ad.dot(rho, rho)  # angle²
        x = ad.sqrt(s + 1e-300)
        small = s.v < 1e-12
        a_coef = ad.sin(x) / x
        b_coef = (1.0 - ad.cos(x)) / s
        if small.any():
            a_coef = Dual(
                np.where(small, 1.0 - s.v / 6.0, a_coef.v), np.where(small, -s.d / 6.0, a_coef.d)
            )
            b_coef = Dual(
                np.where(small, 0.5 - s.v / 24.0, b_coef.v), np.where(small, -s.d / 24.0, b_coef.d)
            )
        wv = ad.vconst(w, theta.v.shape)
        rxw = ad.cross(rho, wv)
        rw = ad.dot(rho, wv)
        # Rodrigues: w + A (ρ ∧ w) + B ρ ∧ (ρ ∧ w), with ρ ∧ (ρ ∧ w) = ρ (ρ·w) − |ρ|² w
        return tuple(wv[i] + a_coef * rxw[i] + b_coef * (rho[i] * rw - s * wv[i]) for i in range(3))  # type: ignore[return-value]

    def attitude(self, theta: NDArray[np.float64]) -> Rotation:
        """``body_from_gcrf`` at each θ."""
        return Rotation.from_rotvec(-self.omega(theta) * self.h) * self.body_from_gcrf_prev


def kinematic_family(
    a1: NDArray[np.float64],
    w1: float,
    a2: NDArray[np.float64],
    w2: float,
    h: float,
    body_from_gcrf_prev: Rotation,
    omega_max: float = 0.4,
) -> KinematicFamily:
    """Eqs. 13–15 for unit, non-parallel sensitive axes a1, a2 (satellite frame).

    Raises:
        IllPosed: Parallel axes (the two rate setpoints are dependent).
    """
    a1, a2 = _unit(a1), _unit(a2)
    c = float(a1 @ a2)
    den = 1.0 - c * c
    if den < 1e-12:
        msg = 'two rate setpoints about parallel axes are dependent'
        raise IllPosed(msg)
    u = (w1 - w2 * c) / den * a1 + (w2 - w1 * c) / den * a2
    v = _cross(a1, a2)
    room = omega_max**2 - float(u @ u)
    theta_max = np.sqrt(room / float(v @ v)) if room >= 0 else -1.0
    return KinematicFamily(u, v, h, body_from_gcrf_prev, float(theta_max))


__all__ = [
    'Family',
    'FixedFamily',
    'IllPosed',
    'KinematicFamily',
    'PairFamily',
    'cone_intersections',
    'geometric_families',
    'kinematic_family',
    'theta_domain',
]
