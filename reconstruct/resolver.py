"""The MARMOTTES three-setpoint resolution at one epoch (§5–§7, annex H).

Three setpoints — cones (``GeometricSetpoint``) or rate constraints (``KinematicSetpoint``),
one epoch each — are arranged as a pair of one kind plus a third (§5): 3 geometric, 2
geometric + 1 kinematic, 1 geometric + 2 kinematic, 3 kinematic. The pair gives families
θ ↦ attitude (``families``); the third setpoint's error function f(θ) (§7) is scanned and
every zero found (``zeros``); each zero is checked against all three setpoints and, through
optional ``accept`` callbacks, against the sensors' fields of view and half-planes; the one
closest to the attitude extrapolated from the previous state is chosen (§5).

Before all that the extrapolated attitude itself is tried: when it meets the three setpoints
within their thresholds it is the answer (the shortcut MARMOTTES reports as 10–30× faster).

Kinematic setpoints hold over the step from the previous epoch (h > 0: forward; h < 0:
backward integration, e.g. from a thrust attitude back to its initialisation).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct import candidate_kernel as ck
from reconstruct import dual as ad
from reconstruct import scan_kernel as sk
from reconstruct.dual import Dual
from reconstruct.epoch_setpoints import (
    Geometric,
    Kinematic,
    PreviousState,
    Setpoint,
    Solution,
    residuals,
)  # fmt: skip
from reconstruct.families import (
    IllPosed,
    KinematicFamily,
    geometric_families,
    kinematic_family,
    restrict_to_sector,
)
from reconstruct.status import SolutionStatus
from reconstruct.zeros import find_zeros

T = TypeVar('T')


def _quiet(fun: Callable[..., T]) -> Callable[..., T]:
    """Evaluate an error function without floating-point warnings.

    Families reach arccos(±1) and 0/0 at their branch ends by construction; the zero finder
    treats the resulting infinite derivatives itself.
    """

    def wrapped(*args: object) -> T:
        with np.errstate(invalid='ignore', divide='ignore', over='ignore'):
            return fun(*args)

    return wrapped


class ThreeSetpointResolver:
    """Solve three setpoints at one epoch for every attitude that meets them.

    Args:
        omega_max: Bound on |Ω| for the kinematic family (rad/s; MARMOTTES default 0.4).
        scan_step: Step of the annex-H scan of each family's θ interval, radians (or for the
            kinematic family, in θ units scaled to the interval).
        singular_tol: Tolerance of the equality tests that pick the singular models.
        compiled: Scan the families and polish the candidates with ``scan_kernel`` (numba);
            ``False`` runs the numpy reference (``Dual`` arrays, ``zeros.find_zeros``,
            ``polish``), the same arithmetic, for the tests.
    """

    def __init__(
        self,
        *,
        omega_max: float = 0.4,
        scan_step: float = 2 * np.pi / 720,
        singular_tol: float = 1e-10,
        compiled: bool = True,
    ) -> None:
        self.omega_max = omega_max
        self.scan_step = scan_step
        self.singular_tol = singular_tol
        self.compiled = compiled

    # -------------------------------------------------------------- two setpoints alone
    def families(self, s1: Setpoint, s2: Setpoint, prev: PreviousState | None = None) -> list:
        """The one-parameter families two setpoints of one kind leave, for analysis.

        Each family has ``intervals`` (θ ranges) and ``attitude(θ)`` (``body_from_gcrf``).

        Raises:
            IllPosed: Equal cones on one target, or dependent rate axes.
            ValueError: Setpoints of two kinds, or rate setpoints without a previous state.
        """
        if isinstance(s1, Geometric) and isinstance(s2, Geometric):
            return geometric_families(
                s1.target_gcrf,
                s1.axis_body,
                s1.half_angle,
                s2.target_gcrf,
                s2.axis_body,
                s2.half_angle,
                tol=self.singular_tol,
            )
        if isinstance(s1, Kinematic) and isinstance(s2, Kinematic):
            if prev is None:
                msg = 'rate setpoints need the previous state'
                raise ValueError(msg)
            return [
                kinematic_family(
                    s1.axis_body,
                    s1.rate,
                    s2.axis_body,
                    s2.rate,
                    prev.h,
                    prev.body_from_gcrf,
                    self.omega_max,
                )
            ]
        msg = 'expected two setpoints of one kind (both geometric or both kinematic)'
        raise ValueError(msg)

    # -------------------------------------------------------------- the four law types
    def solve(self, setpoints: Sequence[Setpoint], prev: PreviousState | None = None) -> Solution:
        """Resolve one epoch.

        Raises:
            ValueError: If a kinematic setpoint is given without a previous state, or not
                exactly three setpoints are given.
        """
        if len(setpoints) != 3:
            msg = f'expected three setpoints, found {len(setpoints)}'
            raise ValueError(msg)
        geo = [s for s in setpoints if isinstance(s, Geometric)]
        kin = [s for s in setpoints if isinstance(s, Kinematic)]
        if kin and prev is None:
            msg = 'kinematic setpoints need the previous state (attitude, rotation, step)'
            raise ValueError(msg)
        if prev is not None:
            shortcut = self._extrapolation_meets(setpoints, prev)
            if shortcut is not None:
                return shortcut
        try:
            if len(geo) >= 2:
                candidates = self._solve_geometric_pair(geo[0], geo[1], (geo[2:] + kin)[0], prev)
            elif len(kin) == 3:
                candidates = self._solve_three_kinematic(kin, prev)  # type: ignore[arg-type]
            else:
                candidates = self._solve_kinematic_pair(kin[0], kin[1], geo[0], prev)  # type: ignore[arg-type]
        except IllPosed as err:
            return Solution(SolutionStatus.ILL_POSED, reason=str(err))
        return self._choose(setpoints, candidates, prev)

    def _extrapolation_meets(
        self, setpoints: Sequence[Setpoint], prev: PreviousState
    ) -> Solution | None:
        """The extrapolated attitude as the solution, if it meets the three setpoints."""
        q_prev = prev.body_from_gcrf.as_matrix()
        ext = ck.extrapolate(q_prev, np.asarray(prev.omega_body, dtype=np.float64), prev.h)
        rows = np.array([_setpoint_row(sp, prev) for sp in setpoints])
        res = ck.setpoint_residuals(rows, ext, True)
        if not all(abs(r) <= sp.threshold for r, sp in zip(res, setpoints, strict=True)):
            return None
        if not _inside_half_planes(setpoints, ext[None])[0]:
            return None
        att = _rotation(ext)
        for sp in setpoints:
            if (
                isinstance(sp, Geometric)
                and sp.accept is not None
                and not bool(np.all(sp.accept(Rotation.concatenate([att]))))
            ):
                return None
        omega = ck.step_rate(q_prev, ext, prev.h)
        return Solution(SolutionStatus.SOLVED, att, omega, res, _Candidates(ext[None]))

    # -------------------------------------------------------------- error functions
    def _third_error(
        self,
        third: Setpoint,
        image: Callable[[Dual, NDArray[np.float64]], ad.Vec],
        prev: PreviousState | None,
    ):
        if isinstance(third, Geometric):
            axis = third.axis_body

            @_quiet
            def f(
                theta: NDArray[np.float64],
            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
                t = Dual.variable(theta)
                v = image(t, third.target_gcrf)
                # eq. 18: arccos(Q(u3)·a3) − μ3
                err = ad.arccos(v[0] * axis[0] + v[1] * axis[1] + v[2] * axis[2]) - third.half_angle
                return err.v, err.d

            return f, third.threshold
        assert prev is not None
        prev_m = prev.body_from_gcrf.as_matrix()
        a3 = third.axis_body

        @_quiet
        def g(
            theta: NDArray[np.float64],
        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            t = Dual.variable(theta)
            # Columns of Q(θ) (body_from_gcrf) are the images of the GCRF axes.
            cols = [image(t, e) for e in np.eye(3)]
            # Step rotation R = Q_prev · Q(θ)ᵀ = exp(Ω h) (scipy's active form).
            r = [
                [
                    sum(
                        (cols[j][i2] * prev_m[i, j] for j in range(3)),
                        Dual.constant(np.zeros_like(theta)),
                    )
                    for i2 in range(3)
                ]
                for i in range(3)
            ]
            trace = r[0][0] + r[1][1] + r[2][2]
            e0 = ad.sqrt((trace + 1.0) * 0.25 + 1e-300)
            ev = (
                (r[2][1] - r[1][2]) / (e0 * 4.0),
                (r[0][2] - r[2][0]) / (e0 * 4.0),
                (r[1][0] - r[0][1]) / (e0 * 4.0),
            )
            s = ev[0] * ev[0] + ev[1] * ev[1] + ev[2] * ev[2]
            # Ω·a3 − ω3 with Ω h = 2 atan2(|e|, e0) e/|e|: eq. 21 divided by h|e|, which keeps
            # its zeros and drops the spurious one at zero rotation.
            k = ad.angle_over_sine(s, e0) * (2.0 / prev.h)
            err = (ev[0] * a3[0] + ev[1] * a3[1] + ev[2] * a3[2]) * k - third.rate
            return err.v, err.d

        return g, third.threshold

    # -------------------------------------------------------------- the pairs
    def _solve_geometric_pair(
        self, s1: Geometric, s2: Geometric, third: Setpoint, prev: PreviousState | None
    ) -> list[Rotation] | NDArray[np.float64]:
        families = geometric_families(
            s1.target_gcrf,
            s1.axis_body,
            s1.half_angle,
            s2.target_gcrf,
            s2.axis_body,
            s2.half_angle,
            tol=self.singular_tol,
        )
        if s1.sector_body is not None:
            # §6.1.4: the first setpoint's half-plane cuts the θ domain before the scan.
            families = restrict_to_sector(families, s1.sector_body)
        if self.compiled:
            steps = [[(lo, hi, self.scan_step) for lo, hi in fam.intervals] for fam in families]
            return _compiled_zeros(families, steps, third, prev)
        out: list[Rotation] = []
        for fam in families:
            f, thr = self._third_error(third, fam.image, prev)
            for lo, hi in fam.intervals:
                for theta in find_zeros(f, lo, hi, thr, step=self.scan_step):
                    out.append(fam.attitude(np.array([theta])))
        return out

    def _solve_kinematic_pair(
        self, k1: Kinematic, k2: Kinematic, third: Geometric, prev: PreviousState | None
    ) -> list[Rotation] | NDArray[np.float64]:
        assert prev is not None
        fam: KinematicFamily = kinematic_family(
            k1.axis_body,
            k1.rate,
            k2.axis_body,
            k2.rate,
            prev.h,
            prev.body_from_gcrf,
            self.omega_max,
        )
        steps = []
        for lo, hi in fam.intervals:
            # Scale the step to the turn rate of the family: one revolution per 2π/(h|v|) in θ.
            turn = abs(prev.h) * float(np.linalg.norm(fam.v))
            steps.append(
                (lo, hi, min(self.scan_step / max(turn, 1e-12), (hi - lo) / 16 if hi > lo else 1.0))
            )
        if self.compiled:
            return _compiled_zeros([fam], [steps], third, prev)
        f, thr = self._third_error(third, fam.image, prev)
        out = []
        for lo, hi, step in steps:
            for theta in find_zeros(f, lo, hi, thr, step=step):
                out.append(fam.attitude(np.array([theta])))
        return out

    def _solve_three_kinematic(
        self, kin: list[Kinematic], prev: PreviousState | None
    ) -> NDArray[np.float64]:
        assert prev is not None
        a = np.array([k.axis_body for k in kin])
        w = np.array([k.rate for k in kin])
        if abs(np.linalg.det(a)) < 1e-9:
            msg = 'three rate setpoints about coplanar axes are dependent'
            raise IllPosed(msg)
        omega = np.linalg.solve(a, w)
        if np.linalg.norm(omega) > self.omega_max:
            return np.empty((0, 3, 3))
        return ck.extrapolate(prev.body_from_gcrf.as_matrix(), omega, prev.h)[None]

    # -------------------------------------------------------------- the choice
    def _choose(
        self,
        setpoints: Sequence[Setpoint],
        candidates: list[Rotation] | NDArray[np.float64],
        prev: PreviousState | None,
    ) -> Solution:
        mats = _matrices(candidates)
        if len(mats) == 0:
            return Solution(
                SolutionStatus.NO_SOLUTION, reason='no attitude meets the three setpoints'
            )
        if self.compiled:
            mats, res = _polish_compiled(setpoints, mats, prev)
        else:
            att, res = polish(setpoints, Rotation.from_matrix(mats), prev)
            mats = att.as_matrix().reshape(-1, 3, 3)
        thr = np.array([sp.threshold for sp in setpoints])
        # zeros converged on the third; the pair holds by construction
        ok = np.all(np.abs(res) <= thr * 10.0 + 1e-15, axis=1)
        mats, res = mats[ok], res[ok]
        if len(mats) == 0:
            return Solution(
                SolutionStatus.NO_SOLUTION, reason='candidates did not meet the setpoints'
            )
        # families share solutions at their junctions
        keep = ck.distinct(np.ascontiguousarray(mats), 1e-8)
        mats, res = mats[keep], res[keep]
        inside = _inside_half_planes(setpoints, mats)  # off a half-plane, no setpoint is met
        mats, res = mats[inside], res[inside]
        if len(mats) == 0:
            return Solution(
                SolutionStatus.NO_SOLUTION,
                reason='no attitude meets the three setpoints in their half-planes',
            )
        mats, res, rejected = _accepted(setpoints, mats, res)
        if len(mats) == 0:
            return Solution(
                SolutionStatus.NOT_CONTROLLABLE,
                rejected=rejected,
                reason='every solution is outside a field of view or half-plane',
            )
        omega = np.full(3, np.nan)
        if prev is not None:
            q_prev = prev.body_from_gcrf.as_matrix()
            ext = ck.extrapolate(q_prev, np.asarray(prev.omega_body, dtype=np.float64), prev.h)
            order = np.argsort(ck.angles_to(np.ascontiguousarray(mats), ext), kind='stable')
            mats, res = mats[order], res[order]
            omega = ck.step_rate(q_prev, np.ascontiguousarray(mats[0]), prev.h)
        status = SolutionStatus.SOLVED if len(mats) == 1 else SolutionStatus.AMBIGUOUS
        chosen = _rotation(mats[0])
        return Solution(status, chosen, omega, res[0], _Candidates(mats), rejected)


class _Candidates(Sequence[Rotation]):
    """The accepted attitudes (K, 3, 3) as ``body_from_gcrf`` rotations, made when read."""

    def __init__(self, mats: NDArray[np.float64]) -> None:
        self._mats = mats

    def __len__(self) -> int:
        return len(self._mats)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [_rotation(m) for m in self._mats[i]]
        return _rotation(self._mats[i])


def _rotation(mats: NDArray[np.float64]) -> Rotation:
    """``Rotation`` of one (3, 3) or many (K, 3, 3) orthonormal matrices, by their quaternions.

    scipy's ``from_matrix`` costs 90 µs a call here (checks these matrices need not).
    """
    m = np.ascontiguousarray(mats, dtype=np.float64)
    q = ck.quaternions(m.reshape(-1, 3, 3))
    return Rotation.from_quat(q[0] if m.ndim == 2 else q)


def _matrices(candidates: list[Rotation] | NDArray[np.float64]) -> NDArray[np.float64]:
    """Candidates as (K, 3, 3) ``body_from_gcrf`` matrices."""
    if isinstance(candidates, np.ndarray):
        return candidates
    if not candidates:
        return np.empty((0, 3, 3))
    return Rotation.concatenate(candidates).as_matrix().reshape(-1, 3, 3)


def _accepted(
    setpoints: Sequence[Setpoint], mats: NDArray[np.float64], res: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """The candidates every ``accept`` callback keeps (fields of view), and how many it drops."""
    checks = [sp.accept for sp in setpoints if isinstance(sp, Geometric) and sp.accept is not None]
    if not checks:
        return mats, res, 0
    att = _rotation(mats)
    keep = np.ones(len(mats), dtype=bool)
    for accept in checks:
        keep &= accept(att)
    return mats[keep], res[keep], int((~keep).sum())


def _setpoint_row(sp: Setpoint, prev: PreviousState | None) -> NDArray[np.float64]:
    """A setpoint as ``scan_kernel``'s row (a rate setpoint's residual needs ``prev``)."""
    row = np.zeros(ck.THIRD_ROW)
    if isinstance(sp, Geometric):
        row[0] = ck.CONE
        row[1:4], row[4:7], row[7] = sp.target_gcrf, sp.axis_body, sp.half_angle
        return row
    row[0] = ck.RATE_SETPOINT
    row[1:4], row[7] = sp.axis_body, sp.rate
    if prev is not None:
        row[8] = prev.h
        row[9:18] = prev.body_from_gcrf.as_matrix().ravel()
    return row


def _polish_compiled(
    setpoints: Sequence[Setpoint], mats: NDArray[np.float64], prev: PreviousState | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``polish`` by ``scan_kernel.polish_candidates``, on (K, 3, 3) matrices."""
    rows = np.array([_setpoint_row(sp, prev) for sp in setpoints])
    return ck.polish_candidates(
        rows, np.ascontiguousarray(mats), prev is not None, 4, _POLISH_STEP, _POLISH_MOVE
    )


def _compiled_zeros(
    families: Sequence,
    steps: Sequence[Sequence[tuple[float, float, float]]],
    third: Setpoint,
    prev: PreviousState | None,
) -> NDArray[np.float64]:
    """``body_from_gcrf`` (K, 3, 3) at every zero of the third setpoint's error, compiled."""
    rows = [(i, lo, hi, step) for i, fam in enumerate(steps) for lo, hi, step in fam]
    if not rows:
        return np.empty((0, 3, 3))
    table = np.array([fam.packed() for fam in families])
    _, _, att = sk.scan_families(
        table, np.array(rows, dtype=np.float64), _setpoint_row(third, prev), third.threshold
    )
    return att


def in_half_planes(setpoints: Sequence[Setpoint], att: Rotation) -> NDArray[np.bool_]:
    """Whether each candidate (body_from_gcrf, (K,)) puts every target in its setpoint's sector.

    A geometric setpoint with ``sector_body`` (a dihedral's half-plane, a right ascension's, a
    Cardan plane's) holds only where the target's body image v has v · sector_body ≥ 0,
    wherever the setpoint stands in the triple (the first one's also cuts the scan, §6.1.4).
    """
    return _inside_half_planes(setpoints, att.as_matrix().reshape(-1, 3, 3))


def _inside_half_planes(
    setpoints: Sequence[Setpoint], mats: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """``in_half_planes`` on (K, 3, 3) ``body_from_gcrf`` matrices."""
    keep = np.ones(len(mats), dtype=bool)
    for sp in setpoints:
        if isinstance(sp, Geometric) and sp.sector_body is not None:
            keep &= (mats @ sp.target_gcrf) @ sp.sector_body >= -1e-12
    return keep


_POLISH_STEP = 1e-7  # rad, the finite-difference step of the residuals' Jacobian
_POLISH_MOVE = 1e-4  # rad: a polish never moves a candidate further (another branch)


def polish(
    setpoints: Sequence[Setpoint],
    att: Rotation,
    prev: PreviousState | None,
    iterations: int = 4,
) -> tuple[Rotation, NDArray[np.float64]]:
    """Candidates refined by Newton steps on all three residuals, and their residuals (K, 3).

    The zero finding stops once the third setpoint's error is below its threshold (the notes'
    precision/10 of the sensor); the attitude there can still be off by the threshold times
    the geometry's conditioning (1e-6 rad at the default 1e-7 where the cones cross at a
    shallow angle). A few Newton steps δ = −J⁺ r on the rotation vector (J by central
    differences) bring the residuals to rounding where the three setpoints are independent;
    a step is kept only where it lowers the largest residual and stays within
    ``_POLISH_MOVE`` of the candidate, so tangencies and doubtful zeros keep what the scan
    found.
    """
    res = residuals(setpoints, att, prev)
    k = len(att)
    if k == 0 or not np.all(np.isfinite(res)):
        return att, res
    start = att
    eye = np.eye(3) * _POLISH_STEP
    for _ in range(iterations):
        plus = Rotation.concatenate([Rotation.from_rotvec(np.tile(e, (k, 1))) * att for e in eye])
        minus = Rotation.concatenate([Rotation.from_rotvec(np.tile(-e, (k, 1))) * att for e in eye])
        rp = residuals(setpoints, plus, prev).reshape(3, k, 3)
        rm = residuals(setpoints, minus, prev).reshape(3, k, 3)
        jac = np.transpose((rp - rm) / (2 * _POLISH_STEP), (1, 2, 0))  # (k, residual, axis)
        step = np.array([-np.linalg.lstsq(jac[i], res[i], rcond=1e-8)[0] for i in range(k)])
        trial = Rotation.from_rotvec(step) * att
        trial_res = residuals(setpoints, trial, prev)
        better = np.all(np.isfinite(trial_res), axis=1) & (
            np.max(np.abs(trial_res), axis=1) < np.max(np.abs(res), axis=1)
        )
        better &= (trial * start.inv()).magnitude() <= _POLISH_MOVE
        if not better.any():
            break
        rv = np.where(better[:, None], trial.as_rotvec(), att.as_rotvec())
        att = Rotation.from_rotvec(rv)
        res = np.where(better[:, None], trial_res, res)
    return att, res


__all__ = [
    'Geometric',
    'Kinematic',
    'PreviousState',
    'Solution',
    'ThreeSetpointResolver',
    'in_half_planes',
    'polish',
    'residuals',
]
