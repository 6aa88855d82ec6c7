"""One interface for predicted attitude, and attitude ephemerides (CCSDS AEM) behind it.

Whatever predicts attitude — an attitude law, a dynamics propagation, Bois's analytic theory,
an AEM — answers the same question: ``provider.attitude(t_ns)`` → an ``AttitudeState`` with
the attitude ``body_from_gcrf`` (quaternions, scalar last, one hemisphere) and the body rate
relative to GCRF in body axes (rad/s) at those UTC epochs (int64 ns). The replay compares
against any of them the same way.

``AemAttitude`` interpolates an AEM segment by segment as its metadata asks: ``LINEAR`` is
SLERP; ``LAGRANGE`` (and ``HERMITE`` without rates) is a Lagrange polynomial of the stated
degree on the quaternion components made continuous, then normalized; ``HERMITE`` with
rates is the cubic Hermite of each interval with the quaternion derivatives the rates give.
At the file's own epochs the file's values come back exactly. EME2000/J2000 are turned into
GCRF with the IAU 2000 frame bias (erfa.bp00, 23 mas).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import erfa
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from replay.ccsds.aem import Aem, AemSegment
from replay.ccsds.kvn import parse_epoch, utc_ns
from replay.prediction.attitude_kernels import (
    continuous_nan,
    hermite_eval,
    lagrange_eval,
    slerp_eval,
)
from sensors.quaternions import compose_xyzw, make_continuous, rotvec_from_xyzw

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])
GCRF_LIKE = {'GCRF', 'ICRF', 'EME2000', 'J2000'}


@dataclass(frozen=True)
class AttitudeState:
    """Attitude and rate at N epochs.

    Attributes:
        t_ns: UTC epochs, int64 ns.
        body_from_gcrf_xyzw: Quaternions (N, 4), scalar last, one hemisphere (NaN outside the
            provider's span).
        omega_body: Body rate relative to GCRF in body axes, rad/s (N, 3).
    """

    t_ns: NDArray[np.int64]
    body_from_gcrf_xyzw: NDArray[np.float64]
    omega_body: NDArray[np.float64]

    @property
    def body_from_gcrf(self) -> Rotation:
        """The attitudes as a scipy ``Rotation`` (epochs with NaN excluded is the caller's job)."""
        return Rotation.from_quat(self.body_from_gcrf_xyzw)

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Epochs where the provider has an attitude."""
        return np.all(np.isfinite(self.body_from_gcrf_xyzw), axis=1)


class AttitudeProvider(Protocol):
    """Anything that gives attitude and rate at epochs."""

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:
        """Attitude and rate at UTC epochs (int64 ns)."""
        ...


def omega_from_quaternion_derivative(
    q: NDArray[np.float64], qdot: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Body rate (rad/s, body axes) of ``body_from_ref`` quaternions q and their derivatives.

    With R = body_from_ref, Ṙ = −[ω]× R, and ω = 2 vec(q ⊗ q̇*) (scalar last).
    """
    return 2.0 * compose_xyzw(q, qdot * _CONJ)[..., :3]


def quaternion_derivative(
    q: NDArray[np.float64], omega_body: NDArray[np.float64]
) -> NDArray[np.float64]:
    """q̇ = −½ (ω, 0) ⊗ q for ``body_from_ref`` quaternions (the inverse of the above)."""
    w = np.concatenate([omega_body, np.zeros((*omega_body.shape[:-1], 1))], axis=-1)
    return -0.5 * compose_xyzw(w, q)


def interpolate_attitude(
    node_t_ns: NDArray[np.int64],
    node_xyzw: NDArray[np.float64],
    t_ns: NDArray[np.int64],
    *,
    method: str = 'LINEAR',
    degree: int = 1,
    node_omega: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quaternions and body rates at t from nodes (``body_from_ref``, scalar last).

    Epochs outside [first node, last node] get NaN. Returns ((N, 4), (N, 3)).
    """
    q_nodes = make_continuous(np.asarray(node_xyzw, dtype=np.float64))
    tn = np.asarray(node_t_ns, dtype=np.int64)
    t = np.asarray(t_ns, dtype=np.int64)
    n = tn.size
    out_q = np.full((t.size, 4), np.nan)
    out_w = np.full((t.size, 3), np.nan)
    inside = (t >= tn[0]) & (t <= tn[-1])
    if n == 0 or not inside.any():
        return out_q, out_w
    if n == 1:
        out_q[inside] = q_nodes[0]
        out_w[inside] = 0.0 if node_omega is None else node_omega[0]
        return out_q, out_w
    ti = t[inside]
    seg = np.clip(np.searchsorted(tn, ti, side='right') - 1, 0, n - 2)
    x = (tn - tn[0]) * 1e-9
    xi = (ti - tn[0]) * 1e-9
    m = method.upper()
    has_rates = node_omega is not None and np.all(np.isfinite(node_omega))
    if m == 'LINEAR' or degree <= 1 or (n == 2 and not (m == 'HERMITE' and has_rates)):
        rel = rotvec_from_xyzw(compose_xyzw(q_nodes[1:], q_nodes[:-1] * _CONJ))  # per segment
        q, w = slerp_eval(x, q_nodes, rel, seg, xi)
    elif m == 'HERMITE' and has_rates:
        qd = quaternion_derivative(q_nodes, node_omega)
        q, w = hermite_eval(x, q_nodes, qd, seg, xi)
    else:
        deg = min(degree, n - 1)
        first = np.clip(seg - (deg - 1) // 2, 0, n - 1 - deg)
        # One polynomial per window of deg + 1 nodes (centred and scaled for conditioning),
        # evaluated by Horner's rule at the epochs that fall in its central interval.
        windows, which = np.unique(first, return_inverse=True)
        idx = windows[:, None] + np.arange(deg + 1)[None, :]
        centre = x[idx].mean(axis=1)
        scale = np.maximum(np.ptp(x[idx], axis=1) / 2, 1e-12)
        u_nodes = (x[idx] - centre[:, None]) / scale[:, None]
        vander = u_nodes[:, :, None] ** np.arange(deg + 1)[None, None, :]
        coeff = np.linalg.solve(vander, q_nodes[idx])  # (W, deg + 1, 4), ascending powers
        q, w = lagrange_eval(coeff, centre, scale, which, xi)
    # the file's own epochs return the file's values
    exact = np.flatnonzero(tn[np.clip(np.searchsorted(tn, ti), 0, n - 1)] == ti)
    if exact.size:
        k = np.searchsorted(tn, ti[exact])
        q[exact] = q_nodes[k]
        if has_rates:
            w[exact] = node_omega[k]
    out_q[inside], out_w[inside] = q, w
    return out_q, out_w


def gcrf_from_reference(name: str) -> Rotation:
    """The rotation from an inertial reference frame of the file to GCRF (constant in time).

    Raises:
        ValueError: For frames that need an orbit or the Earth's rotation.
    """
    n = name.upper()
    if n in ('GCRF', 'ICRF'):
        return Rotation.identity()
    if n in ('EME2000', 'J2000'):
        # mean J2000 from GCRS: the frame bias does not depend on the date, J2000.0 TT serves
        rb = erfa.bp00(2451545.0, 0.0)[0]
        return Rotation.from_matrix(rb.T)
    msg = f'reference frame {name}: expected an inertial frame ({", ".join(sorted(GCRF_LIKE))}); frames tied to the orbit or the Earth need their provider'
    raise ValueError(msg)


@dataclass(frozen=True)
class AemAttitude:
    """An attitude ephemeris as a provider.

    Segments are tried in file order; the first that covers an epoch within its useable span
    gives the attitude there.
    """

    aem: Aem

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:  # noqa: D102
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        q = np.full((t.size, 4), np.nan)
        w = np.full((t.size, 3), np.nan)
        for seg in self.aem.segments:
            todo = np.isnan(q[:, 0])
            if not todo.any():
                break
            sq, sw = _segment_attitude(seg, t[todo])
            q[todo], w[todo] = sq, sw
        return AttitudeState(t, make_continuous_nan(q), w)


def _segment_attitude(seg: AemSegment, t: NDArray[np.int64]) -> tuple[NDArray, NDArray]:
    rot, omega = seg.attitude()
    t_nodes = seg.t_utc_ns
    body_from_gcrf = rot * gcrf_from_reference(seg.reference_frame).inv()
    method = seg.metadata.get('INTERPOLATION_METHOD', 'LINEAR')
    degree = int(seg.metadata.get('INTERPOLATION_DEGREE', '1'))
    q, w = interpolate_attitude(
        t_nodes, body_from_gcrf.as_quat(), t, method=method, degree=degree,
        node_omega=None if np.isnan(omega).all() else omega,
    )  # fmt: skip
    lo = seg.metadata.get('USEABLE_START_TIME')
    hi = seg.metadata.get('USEABLE_STOP_TIME')
    if lo is not None:
        q[t < int(utc_ns(parse_epoch(lo), seg.time_system))] = np.nan
    if hi is not None:
        q[t > int(utc_ns(parse_epoch(hi), seg.time_system))] = np.nan
    w[np.isnan(q[:, 0])] = np.nan
    return q, w


def make_continuous_nan(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """One hemisphere across consecutive valid rows (NaN rows left as they are)."""
    return continuous_nan(np.ascontiguousarray(q, dtype=np.float64))


__all__ = [
    'GCRF_LIKE',
    'AemAttitude',
    'AttitudeProvider',
    'AttitudeState',
    'gcrf_from_reference',
    'interpolate_attitude',
    'make_continuous_nan',
    'omega_from_quaternion_derivative',
    'quaternion_derivative',
]
