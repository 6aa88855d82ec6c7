"""Realistic recorded passes with truth kept in separate channels: the ``leo`` scenario.

This module simulates the attitude sensors; ``replay.simulation.scenario_mission`` writes a scenario's
mission file and ``replay.simulation.pass_writer`` the log, the mission file and the truth on disk.

An Earth-pointing spacecraft on a near-polar low orbit (nadir law plus a slow limit cycle of
a few hundredths of a degree), seen by
- a gyro (``/imu/data``, ``sensor_msgs/Imu``, 10 Hz): the body rate plus a bias with a random
  walk, angle random walk and a planted bias step;
- a magnetometer (``/mag``, ``sensor_msgs/MagneticField``, 5 Hz): the World Magnetic Model
  field in body axes plus white noise;
- coarse sun sensors (``/sun_sensor``, ``geometry_msgs/Vector3Stamped``, 2 Hz): the unit Sun
  direction in body axes, nothing in eclipse (or, with ``sun_sensor_output = 'angles'``, a
  two-axis sun sensor's dihedral angles, ``marmotte_msgs/msg/SunSensorAngles``, within its
  field);
- an Earth sensor (``/earth_sensor``, ``marmotte_msgs/msg/EarthSensorAngles``, 2 Hz): the roll
  and pitch of the Earth's centre, boresight +z;
- a star tracker (``/star_tracker``, ``geometry_msgs/QuaternionStamped``, 2 Hz):
  ``body_from_gcrf``, blinded when the Sun is within its exclusion angle of the boresight, its
  error σ across the boresight and eight times that about it;
- the onboard estimate (``/onboard/body_from_gcrf``, 1 Hz);
- truth: ``/truth/body_from_gcrf`` (10 Hz) and ``/truth/gyro_bias`` (1 Hz).

Quaternions are scalar last (x, y, z, w), ``body_from_gcrf``. Anomalies can be planted: a gyro
bias step, a stuck magnetometer, a star-tracker dropout, a time jump in the log. The writer
also puts the scenario's mission file beside the pass and what was planted in a JSON file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ingest.fixed_encoding import encode_stamped, member_columns
from replay.prediction.attitude_laws import nadir_pointing
from replay.shared.custom_messages import (
    EARTH_SENSOR_ANGLES,
    SUN_SENSOR_ANGLES,
    typestore_with_custom_types,
)
from sensors.dihedral import DihedralSensor
from sensors.dihedral_pair import DihedralPair
from sensors.magnetic_field import bundled_wmm
from sensors.orbit import KeplerJ2Orbit
from sensors.quaternions import compose_xyzw, make_continuous, rotate_xyzw, xyzw_from_rotvec
from sensors.scene import Scene
from sensors.targets import EarthTarget, MagneticFieldTarget, SunTarget, Target, in_eclipse
from sensors.timescales import utc_ns_from_iso

ANOMALIES = ('bias_step', 'stuck_mag', 'star_tracker_dropout', 'time_jump')
SCENARIOS = ('leo', 'hipparcos', 'rendezvous')
SENSORS = ('gyro', 'mag', 'sun', 'earth', 'star_tracker', 'onboard')
_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class LeoScenario:
    """The ``leo`` scenario's parameters (SI units; epochs as ISO UTC).

    The noise figures are those of a small Earth-observation spacecraft: a MEMS-class
    fibre-optic gyro, a fluxgate magnetometer, coarse sun sensors, a static Earth sensor and
    a star tracker.
    """

    start: str = '2026-06-21T06:00:00Z'
    duration_s: float = 5400.0
    a_m: float = 7_078e3
    e: float = 0.001
    i_deg: float = 98.2
    raan_deg: float = 90.0  # β ≈ −3°: eclipses of ~35 min per orbit
    gyro_rate_hz: float = 10.0
    gyro_arw: float = 2e-5  # rad/√s
    gyro_bias: tuple[float, float, float] = (4e-5, -2.5e-5, 1.5e-5)  # rad/s
    gyro_bias_walk: float = 2e-8  # rad/s/√s
    mag_rate_hz: float = 5.0
    mag_noise_t: float = 1.5e-7
    sun_rate_hz: float = 2.0
    sun_noise: float = 5e-3  # rad
    sun_sensor_output: str = 'vector'  # coarse sun sensors (a vector) or 'angles' (two-axis)
    sun_fov_deg: float = 60.0  # half-angle of a two-axis sun sensor's field
    # the sun sensor's mounting error: a rotation vector (body axes, rad) between its true
    # axes and the body axes the mission file states (0: perfectly aligned)
    sun_misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mag_misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the same, magnetometer
    earth_misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the same, Earth sensor
    earth_rate_hz: float = 2.0
    earth_noise: float = 1.5e-3  # rad
    # a fine two-axis sun sensor on the side (boresight +x, the ram face), for a law of three
    # geometric setpoints (sensors 'side_sun'): its angles' noise and its field's half-angle
    side_sun_noise: float = 5e-4  # rad
    side_sun_fov_deg: float = 60.0
    star_rate_hz: float = 2.0
    star_noise: float = 3e-5  # rad, 1σ about each axis across the boresight
    star_roll_noise: float = 2.4e-4  # rad, 1σ about the boresight (8× worse, as trackers are)
    # the mission's filter restarts from a deterministic solution after this long unaccepted
    reinit_after_s: float = 120.0
    star_boresight: tuple[float, float, float] = (-0.7071067811865476, 0.0, -0.7071067811865476)
    star_sun_exclusion_deg: float = 25.0
    onboard_rate_hz: float = 1.0
    limit_cycle_deg: float = 0.05
    # planted anomalies, in seconds from the start
    bias_step_s: float = 2400.0
    bias_step: tuple[float, float, float] = (1.5e-4, -1.0e-4, 0.0)  # rad/s
    stuck_mag_s: tuple[float, float] = (3300.0, 3420.0)
    star_dropout_s: tuple[float, float] = (3800.0, 3920.0)  # outside the Sun blinding
    time_jump_s: float = 4200.0
    time_jump: float = -0.8  # s, on the magnetometer's log times
    planted: tuple[str, ...] = ('bias_step',)
    seed: int = 7
    sensors: tuple[str, ...] = SENSORS
    elements_epoch: str | None = None  # a series of passes shares one orbit's elements
    # how the attitude topics (star tracker, onboard, truth) are written: 'body_from_gcrf'
    # (frame_id "body"), or 'ros': the orientation of the body in GCRF, gcrf_from_body with
    # frame_id "gcrf", as ROS tools write an attitude
    attitude_reading: str = 'body_from_gcrf'
    # the attitude flown, an AttitudeProvider (an attitude timeline, say); None: nadir pointing
    flown: Any = field(default=None, compare=False)

    name: ClassVar[str] = 'leo'
    anomalies: ClassVar[tuple[str, ...]] = ANOMALIES

    def anomaly_spans_s(self) -> dict[str, tuple[float, float]]:
        """Where each anomaly this scenario can plant falls, s from the start (start, end)."""
        return {
            'bias_step': (self.bias_step_s, self.bias_step_s),
            'stuck_mag': self.stuck_mag_s,
            'star_tracker_dropout': self.star_dropout_s,
            'time_jump': (self.time_jump_s, self.time_jump_s),
        }

    @property
    def t0_ns(self) -> int:
        """The start, UTC int64 ns."""
        return int(utc_ns_from_iso(self.start))

    @property
    def orbit_epoch(self) -> str:
        """The epoch of the orbit's elements: the start, unless ``elements_epoch`` is set."""
        return self.elements_epoch or self.start

    def orbit(self) -> KeplerJ2Orbit:
        """The orbit (osculating elements at ``orbit_epoch``, J2)."""
        return KeplerJ2Orbit.from_elements(
            int(utc_ns_from_iso(self.orbit_epoch)),
            self.a_m,
            self.e,
            np.radians(self.i_deg),
            np.radians(self.raan_deg),
            0.0,
            0.0,
        )

    def prediction_toml(self) -> str:
        """The mission file's ``[prediction]`` table."""
        return '[prediction]\nlaw = "nadir"\n'

    def events_toml(self) -> str:
        """The mission file's ``[events]`` thresholds."""
        return '[events]\npointing_error_deg = 0.5\nbias_step_rad_s = 5e-5\ndropout_factor = 5.0\n'

    def true_attitude(
        self, t_ns: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``body_from_gcrf`` (N, 4) and the body rate (N, 3) rad/s: the flown law ∘ limit cycle."""
        law = self.flown if self.flown is not None else nadir_pointing(self.orbit())
        nominal = law.attitude(t_ns)
        s = (t_ns - self.t0_ns) * 1e-9
        amp = np.radians(self.limit_cycle_deg)
        periods = np.array([310.0, 430.0, 570.0])
        phases = np.array([0.3, 1.1, 2.0])
        arg = 2 * np.pi * s[:, None] / periods + phases
        theta = amp * np.sin(arg)  # body_from_lvlh small rotation vector
        theta_dot = amp * 2 * np.pi / periods * np.cos(arg)
        offset = xyzw_from_rotvec(theta)
        q = compose_xyzw(offset, nominal.body_from_gcrf_xyzw)
        # ω_body = R_offset ω_nominal + ω_offset. With R = body_from_gcrf, Ṙ = −[ω]× R, and for
        # the offset exp([θ]×) the rate is −θ̇ to first order in θ (1e-3 rad: errors of 1e-10 rad/s).
        w = rotate_xyzw(offset, nominal.omega_body) - theta_dot
        return q, w


@dataclass
class PlantedTruth:
    """What the simulator planted, for the tests and the demo to check the replay against.

    ``nominal`` holds what the scenario did on purpose (the Hipparcos gas jets' epochs).
    """

    scenario: str
    t0_ns: int
    anomalies: dict[str, dict] = field(default_factory=dict)
    nominal: dict[str, list] = field(default_factory=dict)


def sample_grid(t0_ns: int, duration_s: float, rate_hz: float) -> NDArray[np.int64]:
    """Regular sample epochs from ``t0_ns`` over ``duration_s`` (end excluded), int64 ns."""
    step = round(1e9 / rate_hz)
    return t0_ns + np.arange(0, round(duration_s * 1e9), step, dtype=np.int64)


def _as_read(sc: LeoScenario, q_body_from_gcrf: NDArray) -> NDArray:
    """Attitude quaternions as the scenario writes them (``attitude_reading``)."""
    if sc.attitude_reading == 'ros':
        return q_body_from_gcrf * np.array([-1.0, -1.0, -1.0, 1.0])  # gcrf_from_body
    return np.array(q_body_from_gcrf)


def _attitude_frame(sc: LeoScenario) -> str:
    # ROS: a quaternion gives the orientation of a frame in header.frame_id, so
    # body_from_gcrf is GCRF's orientation in "body" and gcrf_from_body the body's in "gcrf"
    return 'gcrf' if sc.attitude_reading == 'ros' else 'body'


def _side_sun_angles(
    sc: LeoScenario, q_body_from_gcrf: NDArray, scene: Scene, rng: np.random.Generator
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """The side sun sensor (boresight +x): where it sees the Sun, and its two angles, rad.

    alpha: the Sun's azimuth about body +z from +x, atan2(u·y, u·x); beta: its elevation
    toward +z, atan2(u·z, u·x) (u the unit Sun direction in body axes), each with noise.
    """
    to_sun = scene.sun_gcrf - scene.r_gcrf
    u = rotate_xyzw(q_body_from_gcrf, to_sun / np.linalg.norm(to_sun, axis=1, keepdims=True))
    seen = ~in_eclipse(scene) & (u[:, 0] > np.cos(np.radians(sc.side_sun_fov_deg)))
    angles = np.column_stack([np.arctan2(u[:, 1], u[:, 0]), np.arctan2(u[:, 2], u[:, 0])])
    return seen, angles + rng.normal(0.0, sc.side_sun_noise, angles.shape)


def simulate_attitude_sensors(
    sc: LeoScenario, store: Any = None
) -> tuple[list[tuple[str, str, NDArray, NDArray, str]], PlantedTruth]:
    """Simulate the scenario's attitude sensors (``sc.sensors``), the onboard estimate and truth.

    Returns:
        Per channel (topic, type, log times, (N, size) CDR rows, frame id), and what was
        planted.
    """
    rng = np.random.default_rng(sc.seed)
    store = store or typestore_with_custom_types()
    t0 = sc.t0_ns
    orbit = sc.orbit()
    truth = PlantedTruth(sc.name, t0)
    channels: list[tuple[str, str, NDArray, NDArray, str]] = []

    def add(topic, msgtype, log_ns, cols, frame, header_ns=None):
        header = log_ns if header_ns is None else header_ns
        rows = encode_stamped(store.fielddefs, msgtype, header, cols, frame)
        channels.append((topic, msgtype, np.asarray(log_ns, np.int64), rows, frame))

    # The truth once, on the gyro's grid: every other sensor's rate divides the gyro's.
    t_g = sample_grid(t0, sc.duration_s, sc.gyro_rate_hz)
    q_true, w = sc.true_attitude(t_g)
    r_true, v_true = orbit.state_gcrf(t_g)

    def truth_at(t, magnetic_model=None):
        k = np.searchsorted(t_g, t)
        if not np.array_equal(t_g[np.minimum(k, t_g.size - 1)], t):
            msg = 'simulate: expected sensor rates that divide the gyro rate'
            raise ValueError(msg)
        return q_true[k], Scene(t, r_true[k], v_true[k], magnetic_model)

    # gyro: rate + bias (random walk, planted step) + angle random walk
    dt = 1.0 / sc.gyro_rate_hz
    walk = np.cumsum(rng.normal(0.0, sc.gyro_bias_walk * np.sqrt(dt), (t_g.size, 3)), axis=0)
    bias = np.asarray(sc.gyro_bias) + walk
    if 'bias_step' in sc.planted:
        step_ns = t0 + round(sc.bias_step_s * 1e9)
        bias[t_g >= step_ns] += np.asarray(sc.bias_step)
        truth.anomalies['bias_step'] = {'t_ns': step_ns, 'step_rad_s': list(sc.bias_step)}
    gyro = w + bias + rng.normal(0.0, sc.gyro_arw / np.sqrt(dt), w.shape)
    add(
        '/imu/data', 'sensor_msgs/msg/Imu', t_g,
        {
            **member_columns('angular_velocity', gyro),
            'orientation_covariance': np.tile([-1.0] + [0.0] * 8, (t_g.size, 1)),
            'angular_velocity_covariance': np.tile(np.eye(3).ravel() * (sc.gyro_arw**2 / dt), (t_g.size, 1)),
        },
        'body',
    )  # fmt: skip
    if 'mag' in sc.sensors:
        # magnetometer
        t_m = sample_grid(t0, sc.duration_s, sc.mag_rate_hz)
        q_m, scene = truth_at(t_m, bundled_wmm())
        b_body = rotate_xyzw(q_m, MagneticFieldTarget().field_gcrf(scene))
        if any(sc.mag_misalignment_rad):
            b_body = Rotation.from_rotvec(sc.mag_misalignment_rad).apply(b_body)
        b_body += rng.normal(0.0, sc.mag_noise_t, b_body.shape)
        log_m = t_m.copy()
        if 'stuck_mag' in sc.planted:
            lo, hi = (t0 + round(x * 1e9) for x in sc.stuck_mag_s)
            stuck = (t_m >= lo) & (t_m < hi)
            b_body[stuck] = b_body[np.flatnonzero(stuck)[0]]
            truth.anomalies['stuck_mag'] = {'start_ns': lo, 'end_ns': hi, 'channel': '/mag'}
        if 'time_jump' in sc.planted:
            jump_ns = t0 + round(sc.time_jump_s * 1e9)
            log_m[t_m >= jump_ns] += round(sc.time_jump * 1e9)
            truth.anomalies['time_jump'] = {
                't_ns': jump_ns, 'offset_s': sc.time_jump, 'channel': '/mag'
            }  # fmt: skip
        add(
            '/mag', 'sensor_msgs/msg/MagneticField', log_m,
            member_columns('magnetic_field', b_body), 'body', header_ns=t_m,
        )  # fmt: skip
    if 'sun' in sc.sensors:
        t_s = sample_grid(t0, sc.duration_s, sc.sun_rate_hz)
        q_s, scene_s = truth_at(t_s)
        lit = ~in_eclipse(scene_s)
        to_sun = scene_s.sun_gcrf - scene_s.r_gcrf
        u = rotate_xyzw(q_s, to_sun / np.linalg.norm(to_sun, axis=1, keepdims=True))
        if any(sc.sun_misalignment_rad):
            u = Rotation.from_rotvec(sc.sun_misalignment_rad).apply(u)
        if sc.sun_sensor_output == 'angles':
            # a two-axis sun sensor, boresight +z: its dihedral angles, within its field
            pair = two_axis_pair(SunTarget())
            # a misaligned sensor sees the direction turned by its misalignment
            seen_from = Rotation.from_rotvec(sc.sun_misalignment_rad) * Rotation.from_quat(q_s)
            angles = pair.measure(scene_s, seen_from)
            angles += rng.normal(0.0, sc.sun_noise, angles.shape)
            seen = lit & (u[:, 2] > np.cos(np.radians(sc.sun_fov_deg)))
            add(
                '/sun_sensor', SUN_SENSOR_ANGLES, t_s[seen],
                {'alpha': angles[seen, 0], 'beta': angles[seen, 1]}, 'body',
            )  # fmt: skip
        else:
            # coarse sun sensors: the unit Sun direction in body, none in eclipse
            u = _noisy_unit(u, sc.sun_noise, rng)
            add(
                '/sun_sensor', 'geometry_msgs/msg/Vector3Stamped', t_s[lit],
                member_columns('vector', u[lit]), 'body',
            )  # fmt: skip
    if 'earth' in sc.sensors:
        # Earth sensor, boresight +z: roll and pitch of the Earth's centre
        t_e = sample_grid(t0, sc.duration_s, sc.earth_rate_hz)
        q_e, scene_e = truth_at(t_e)
        seen_from = Rotation.from_rotvec(sc.earth_misalignment_rad) * Rotation.from_quat(q_e)
        angles = two_axis_pair(EarthTarget()).measure(scene_e, seen_from)
        angles += rng.normal(0.0, sc.earth_noise, angles.shape)
        add(
            '/earth_sensor', EARTH_SENSOR_ANGLES, t_e,
            {'roll': angles[:, 0], 'pitch': angles[:, 1]}, 'body',
        )  # fmt: skip
    if 'side_sun' in sc.sensors:
        t_ss = sample_grid(t0, sc.duration_s, sc.sun_rate_hz)
        q_ss, scene_ss = truth_at(t_ss)
        seen, angles = _side_sun_angles(sc, q_ss, scene_ss, rng)
        add(
            '/side_sun', SUN_SENSOR_ANGLES, t_ss[seen],
            {'alpha': angles[seen, 0], 'beta': angles[seen, 1]}, 'body',
        )  # fmt: skip
    if 'star_tracker' in sc.sensors:
        # star tracker: blinded by the Sun near its boresight; planted dropout
        t_t = sample_grid(t0, sc.duration_s, sc.star_rate_hz)
        q_t, scene_t = truth_at(t_t)
        sun_b = rotate_xyzw(q_t, scene_t.sun_gcrf - scene_t.r_gcrf)
        bore = np.asarray(sc.star_boresight) / np.linalg.norm(sc.star_boresight)
        cos_sun = sun_b @ bore / np.linalg.norm(sun_b, axis=1)
        ok = cos_sun < np.cos(np.radians(sc.star_sun_exclusion_deg))
        if 'star_tracker_dropout' in sc.planted:
            lo, hi = (t0 + round(x * 1e9) for x in sc.star_dropout_s)
            ok &= (t_t < lo) | (t_t >= hi)
            truth.anomalies['star_tracker_dropout'] = {
                'start_ns': lo,
                'end_ns': hi,
                'channel': '/star_tracker',
            }
        # the error rotation: σ across the boresight, the larger roll σ about it
        e = rng.normal(0.0, 1.0, (t_t.size, 3))
        along = (e @ bore)[:, None] * bore
        err = xyzw_from_rotvec(sc.star_noise * (e - along) + sc.star_roll_noise * along)
        q_meas = make_continuous(compose_xyzw(err, q_t))
        add(
            '/star_tracker', 'geometry_msgs/msg/QuaternionStamped', t_t[ok],
            member_columns('quaternion', _as_read(sc, q_meas[ok]), 'xyzw'), _attitude_frame(sc),
        )  # fmt: skip
    if 'onboard' in sc.sensors:
        # onboard estimate: truth with a slowly varying estimation error of ~0.01°
        t_o = sample_grid(t0, sc.duration_s, sc.onboard_rate_hz)
        q_o, _ = truth_at(t_o)
        s_o = (t_o - t0) * 1e-9
        drift = np.radians(0.01) * np.column_stack(
            [np.sin(s_o / 700.0), np.cos(s_o / 900.0), np.sin(s_o / 1300.0 + 1)]
        )
        q_onboard = make_continuous(compose_xyzw(xyzw_from_rotvec(drift), q_o))
        add(
            '/onboard/body_from_gcrf', 'geometry_msgs/msg/QuaternionStamped', t_o,
            member_columns('quaternion', _as_read(sc, q_onboard), 'xyzw'), _attitude_frame(sc),
        )  # fmt: skip
    # truth
    q_true = make_continuous(q_true)
    add(
        '/truth/body_from_gcrf', 'geometry_msgs/msg/QuaternionStamped', t_g,
        member_columns('quaternion', _as_read(sc, q_true), 'xyzw'), _attitude_frame(sc),
    )  # fmt: skip
    t_b = sample_grid(t0, sc.duration_s, 1.0)
    idx = np.searchsorted(t_g, t_b)
    add(
        '/truth/gyro_bias', 'geometry_msgs/msg/Vector3Stamped', t_b,
        member_columns('vector', bias[idx]), 'body',
    )  # fmt: skip
    return channels, truth


def two_axis_pair(target: Target) -> DihedralPair:
    """A two-axis sensor of ``target`` with boresight +z: dihedral angles about x and y.

    About x, from the zero reference z: atan2(−v_y, v_z); about y: atan2(v_x, v_z).
    """
    z = np.array([0.0, 0.0, 1.0])
    return DihedralPair(
        DihedralSensor(
            'about_x', sensitive=np.array([1.0, 0.0, 0.0]), zero_reference=z, target=target
        ),
        DihedralSensor(
            'about_y', sensitive=np.array([0.0, 1.0, 0.0]), zero_reference=z, target=target
        ),
    )


def _noisy_unit(
    u: NDArray[np.float64], sigma: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Unit vectors tilted by a random small rotation of σ per axis."""
    return rotate_xyzw(xyzw_from_rotvec(rng.normal(0.0, sigma, u.shape)), u)


__all__ = [
    'ANOMALIES',
    'SCENARIOS',
    'SENSORS',
    'LeoScenario',
    'PlantedTruth',
    'sample_grid',
    'simulate_attitude_sensors',
]
