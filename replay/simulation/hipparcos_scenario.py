"""The ``hipparcos`` scenario: a spinning scanner under Bois's torque model, held by gas jets.

The body turns about its C axis once in 2.13 h, its spin axis starting 43° from the Sun, under
the Hipparcos radiation-pressure and gyroscope torques of Bois's eq. (92), 2 % stronger than
the mission's model (the model is never exact). Bois's angles are taken from a fixed frame
OXYZ, and the model's constant gyroscope torque makes the spin axis drift at the secular rates
the thesis gives (ω/42 and ω/37): several degrees over a pass. The jets below hold the attitude
to that predicted motion, not to the revolving scanning law itself, which a flight-dynamics
team would follow by restarting the theory at each jet. The truth is Euler's equations integrated numerically (DOP853, rtol 1e-13) between gas
jets every ~600 s; each jet resets the angle rates to the nominal forced motion minus the
offset accumulated since the last one spread over the next interval, with an execution error
of 0.05″/s, so the attitude stays within a few arcminutes of the prediction, as the mission's
±10′ dead-band kept it. The prediction in the mission file is Bois's analytic theory of
order 2 with the nominal model: exactly what a flight-dynamics team would have propagated.

The spacecraft carries a gyro (10 Hz), a two-axis sun sensor along the spin axis (dihedral
angles, ``marmotte_msgs/msg/SunSensorAngles``, 2 Hz), a star tracker with its boresight
across the spin axis (2 Hz) and an onboard estimate, on a geostationary transfer orbit.
Anomalies: a gyro bias step, a star-tracker dropout, and a mis-executed jet: one jet adds
20″/s about the spin-plane axis α on top of its command, which the replay sees as a step of
the body rate away from the predicted rate (``rate_step``) and, half a minute later, as a
pointing error beyond 10′; the next jet brings it back.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from replay.prediction.bois_theory import (
    HIPPARCOS_C,
    HIPPARCOS_OMEGA,
    HIPPARCOS_TORQUE,
    BoisTheory,
    integrate_euler_state,
)
from replay.simulation.pass_simulation import LeoScenario, PlantedTruth, simulate_attitude_sensors
from sensors.ephemerides import sun_position_gcrf

ARCSEC = np.pi / (180.0 * 3600.0)


@dataclass(frozen=True)
class HipparcosScenario(LeoScenario):
    """The ``hipparcos`` scenario's parameters (sensors as in ``leo``)."""

    start: str = '2026-09-22T12:00:00Z'
    a_m: float = 24_578e3  # geostationary transfer orbit
    e: float = 0.72
    i_deg: float = 7.0
    raan_deg: float = 10.0
    sensors: tuple[str, ...] = ('gyro', 'sun', 'star_tracker', 'onboard')
    star_boresight: tuple[float, float, float] = (1.0, 0.0, 0.0)  # across the spin axis
    sun_sensor_output: str = 'angles'  # a two-axis sun sensor on the spin axis, Sun at 43°
    inertia: tuple[float, float, float] = (250.0, 280.0, HIPPARCOS_C)  # A, B, C kg·m²
    sun_angle_deg: float = 43.0  # spin axis to Sun
    torque_scale: float = 1.02  # truth / model
    jet_interval_s: float = 600.0
    jet_jitter_s: float = 60.0
    jet_noise: float = 0.05 * ARCSEC  # rad/s, per angle rate
    # planted anomalies
    bias_step_s: float = 2400.0
    star_dropout_s: tuple[float, float] = (4500.0, 4620.0)
    misexecuted_jet: int = 5  # 1-based among the jets after the start
    misexecution_rad_s: float = 20.0 * ARCSEC  # added to α̇
    planted: tuple[str, ...] = ('misexecuted_jet',)

    name: ClassVar[str] = 'hipparcos'
    anomalies: ClassVar[tuple[str, ...]] = ('bias_step', 'star_tracker_dropout', 'misexecuted_jet')

    def gcrf_from_oxyz(self) -> Rotation:
        """The fixed frame OXYZ of Bois's angles: Z at ``sun_angle_deg`` from the Sun."""
        s = sun_position_gcrf(np.array([self.t0_ns]))[0]
        s = s / np.linalg.norm(s)
        u = np.cross(s, [0.0, 0.0, 1.0])
        u /= np.linalg.norm(u)
        w = np.cross(u, s)
        xi = np.radians(self.sun_angle_deg)
        z = np.cos(xi) * s + np.sin(xi) * w
        x = np.cross(u, z)  # u ⟂ z: x, u, z right-handed after y = z × x
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        return Rotation.from_matrix(np.column_stack([x, y, z]))

    def theory(self) -> BoisTheory:
        """The prediction: Bois's theory of order 2 with the nominal torque model."""
        a, b, c = self.inertia
        return BoisTheory(
            a, b, c, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE, t0_ns=self.t0_ns, order=2,
            gcrf_from_oxyz=self.gcrf_from_oxyz(),
        )  # fmt: skip

    def jet_epochs_ns(self) -> NDArray[np.int64]:
        """The gas jets after the start, UTC int64 ns (~600 s apart)."""
        rng = np.random.default_rng(self.seed + 2)
        n = int(self.duration_s // self.jet_interval_s) + 2
        gaps = self.jet_interval_s + rng.uniform(-self.jet_jitter_s, self.jet_jitter_s, n)
        t = np.cumsum(gaps)
        t = t[t < self.duration_s - 1.0]
        return self.t0_ns + np.round(t * 1e9).astype(np.int64)

    def true_angles(
        self, t_ns: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bois's 1-2-3 angles (N, 3) rad and the body rate (p, q, r) (N, 3) rad/s of the truth."""
        theory = self.theory()
        a, b, c = self.inertia
        model = HIPPARCOS_TORQUE.scaled(self.torque_scale)
        rng = np.random.default_rng(self.seed + 3)
        jets = self.jet_epochs_ns()
        bounds = np.r_[self.t0_ns, jets, t_ns[-1] + 1]
        angles = np.empty((t_ns.size, 3))
        pqr = np.empty((t_ns.size, 3))
        state, _ = theory.angles(np.array([self.t0_ns]))
        rates = theory.angles(np.array([self.t0_ns]))[1][0]
        state = state[0]
        for k in range(bounds.size - 1):
            lo, hi = int(bounds[k]), int(bounds[k + 1])
            if k > 0:  # a jet: back to the nominal motion over the next interval
                nominal_angles, nominal_rates = theory.angles(np.array([lo]))
                offset = state - nominal_angles[0]
                offset[2] = (offset[2] + np.pi) % (2 * np.pi) - np.pi
                rates = nominal_rates[0] - offset / ((hi - lo) * 1e-9)
                rates += rng.normal(0.0, self.jet_noise, 3)
                if 'misexecuted_jet' in self.planted and k == self.misexecuted_jet:
                    rates[0] += self.misexecution_rad_s
            inside = (t_ns >= lo) & (t_ns < hi)
            local = np.r_[(t_ns[inside] - lo) * 1e-9, (hi - lo) * 1e-9]
            if local[0] > 0.0:
                local = np.r_[0.0, local]
                skip = 1
            else:
                skip = 0
            ang, body = integrate_euler_state(a, b, c, model, state, rates, local)
            angles[inside], pqr[inside] = ang[skip:-1], body[skip:-1]
            state = ang[-1]
            # the angle rates at the end, for the next jet (inverse of Bois eq. 1)
            p, q, r = body[-1]
            _, beta, gamma = state
            alpha_dot = (p * np.cos(gamma) - q * np.sin(gamma)) / np.cos(beta)
            rates = np.array(
                [alpha_dot, p * np.sin(gamma) + q * np.cos(gamma), r - alpha_dot * np.sin(beta)]
            )
        return angles, pqr

    def true_attitude(
        self, t_ns: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``body_from_gcrf`` (N, 4) and the body rate (N, 3) rad/s of the truth."""
        angles, pqr = self.true_angles(t_ns)
        # body_from_oxyz = R3(γ)R2(β)R1(α), passive: scipy's intrinsic XYZ rotation, inverted
        body_from_oxyz = Rotation.from_euler('XYZ', angles).inv()
        return (body_from_oxyz * self.gcrf_from_oxyz().inv()).as_quat(), pqr

    def events_toml(self) -> str:
        """Thresholds: the ±10′ dead-band, and steps of the body rate away from the prediction."""
        return (
            '[events]\npointing_error_deg = 0.1667       # 10 arcmin\nbias_step_rad_s = 5e-5\n'
            'dropout_factor = 5.0\nrate_step_rad_s = 2.5e-5          # 5 arcsec/s\n'
        )

    def prediction_toml(self) -> str:
        """The mission file's ``[prediction]`` table: this theory."""
        q = ', '.join(f'{x:.17g}' for x in self.gcrf_from_oxyz().as_quat())
        a, b, c = self.inertia
        return f"""[prediction]
law = "bois"
order = 2
torque = "hipparcos"
inertia_kg_m2 = [{a}, {b}, {c}]
spin_rate_rad_s = {HIPPARCOS_OMEGA!r}
epoch = "{self.start}"
gamma_bar_rad = 0.0
gcrf_from_oxyz = [{q}]        # x, y, z, w
"""


def simulate_hipparcos(sc: HipparcosScenario, store: Any = None) -> tuple[list, PlantedTruth]:
    """The attitude sensors over the jet-held truth; the jets' epochs and any misfire recorded."""
    channels, truth = simulate_attitude_sensors(sc, store)
    jets = sc.jet_epochs_ns()
    truth.nominal['gas_jets_ns'] = jets.tolist()
    if 'misexecuted_jet' in sc.planted:
        if not 1 <= sc.misexecuted_jet <= jets.size:
            msg = f'simulate: expected a jet among 1..{jets.size}, found {sc.misexecuted_jet}'
            raise ValueError(msg)
        truth.anomalies['misexecuted_jet'] = {
            't_ns': int(jets[sc.misexecuted_jet - 1]),
            'jet': sc.misexecuted_jet,
            'extra_alpha_rate_rad_s': sc.misexecution_rad_s,
        }
    return channels, truth


__all__ = ['ARCSEC', 'HipparcosScenario', 'simulate_hipparcos']
