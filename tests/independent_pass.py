"""A LEO pass written apart from marmotte's simulator, as another team's tools would write it.

Nothing here imports marmotte: the orbit is an analytic two-body Kepler orbit, the Sun the
Astronomical Almanac's low-precision formula (brought to J2000 axes), the magnetic field a
tilted dipole (IGRF-14 degree 1), the Earth's rotation ERFA's ``c2t06a``, the noise our own
draws. The file is a ROS 2 MCAP written with the ``mcap`` library and rosbags' CDR encoder:

- ``/imu`` ``sensor_msgs/Imu`` 10 Hz, body rates with white noise, a bias and a planted bias
  step;
- ``/sun_sensor`` ``geometry_msgs/Vector3Stamped`` 1 Hz, a unit vector to the Sun in body
  axes (silent in the Earth's shadow);
- ``/magnetometer`` ``sensor_msgs/MagneticField`` 1 Hz, tesla, body axes;
- ``/star_tracker`` ``geometry_msgs/QuaternionStamped`` 2 Hz with ``frame_id = "gcrf"``: the
  ROS reading, the body's orientation in GCRF (``gcrf_from_body``), noisy about its boresight;
  or, with ``tracker_frame``, the orientation of the tracker's own frame, whose mounting is
  published once on ``/tf_static``;
- ``/attitude_estimate`` ``std_msgs/Float64MultiArray`` 1 Hz: an onboard estimate,
  ``body_from_gcrf`` scalar first ``[w, x, y, z]``;
- ``/gnss`` ``nav_msgs/Odometry`` 1 Hz in ``frame_id = "ecef"``: ITRF position and velocity
  (relative to the Earth) with receiver noise.

The truth (``body_from_gcrf`` scalar last, at the gyro epochs) stays out of the log.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import erfa
import numpy as np
from mcap.writer import Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

STORE = get_typestore(Stores.ROS2_HUMBLE)
MU = 3.986004418e14
OMEGA_EARTH = 7.2921150e-5
R_E = 6378137.0
AU = 1.495978707e11


#: body_from_tracker of the tracker's own frame, when it reports that frame's attitude
TRACKER_MOUNTING = Rotation.from_euler('zyx', [30.0, -20.0, 110.0], degrees=True)


@dataclass
class IndependentPass:
    """The generator's settings (SI; angles rad)."""

    t0_iso: str = '2025-03-10T10:00:00'
    duration_s: float = 2400.0
    a_m: float = 6_900e3
    e: float = 0.0012
    i: float = np.radians(97.6)
    raan: float = np.radians(40.0)
    argp: float = np.radians(90.0)
    m0: float = np.radians(10.0)
    gyro_hz: float = 10.0
    arw: float = 3e-5  # rad/√s
    bias0: tuple = (1.5e-5, -2.0e-5, 1.0e-5)  # rad/s
    bias_step_s: float = 1300.0
    bias_step: tuple = (2.5e-4, 0.0, -1.5e-4)  # rad/s
    star_sigma: float = 3e-5  # rad across the boresight
    star_roll_sigma: float = 2e-4  # rad about it
    star_boresight: tuple = (0.0, -0.6, 0.8)
    sun_sigma: float = 2e-3
    mag_sigma_t: float = 1.5e-7
    gnss_sigma_m: float = 3.0
    gnss_sigma_m_s: float = 0.03
    onboard_sigma: float = 1e-4
    gnss_gap_s: tuple[float, float] | None = None  # no GNSS fix over this span (s from t0)
    tracker_frame: str | None = None  # publish the tracker's own frame on /tf_static
    tracker_mounting: Rotation = TRACKER_MOUNTING
    star_outage_s: tuple[float, float] | None = None  # no tracker reading over this span
    vector_sensors: bool = True  # write the Sun sensor and the magnetometer
    seed: int = 7

    @property
    def t0_ns(self) -> int:
        return int(np.datetime64(self.t0_iso, 'ns').astype(np.int64))


def kepler_state(g: IndependentPass, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two-body position (m) and velocity (m/s) in GCRF at seconds since t0."""
    n = np.sqrt(MU / g.a_m**3)
    m = g.m0 + n * t_s
    ecc = m.copy()
    for _ in range(30):  # Newton on Kepler's equation
        ecc -= (ecc - g.e * np.sin(ecc) - m) / (1 - g.e * np.cos(ecc))
    cos_e, sin_e = np.cos(ecc), np.sin(ecc)
    b = g.a_m * np.sqrt(1 - g.e**2)
    p = np.column_stack([g.a_m * (cos_e - g.e), b * sin_e, 0 * t_s])
    edot = n / (1 - g.e * cos_e)
    v = np.column_stack([-g.a_m * sin_e * edot, b * cos_e * edot, 0 * t_s])
    rot = Rotation.from_euler('ZXZ', [g.raan, g.i, g.argp])
    return rot.apply(p), rot.apply(v)


def sun_gcrf(t_ns: np.ndarray) -> np.ndarray:
    """The Sun from the Earth's centre (m): the Almanac's formula, precessed back to J2000."""
    d = (t_ns / 86400e9 + 2440587.5) - 2451545.0
    g = np.radians(357.528 + 0.9856003 * d)
    lam = 280.460 + 0.9856474 * d + 1.915 * np.sin(g) + 0.020 * np.sin(2 * g)
    lam = np.radians(lam - 1.3970 * d / 36525.0)  # general precession in longitude
    eps = np.radians(23.4393)
    dist = (1.00014 - 0.01671 * np.cos(g) - 0.00014 * np.cos(2 * g)) * AU
    return dist[:, None] * np.column_stack(
        [np.cos(lam), np.cos(eps) * np.sin(lam), np.sin(eps) * np.sin(lam)]
    )


def itrf_from_gcrf(t_ns: np.ndarray) -> np.ndarray:
    """ERFA's celestial-to-terrestrial matrix (UT1 = UTC, no polar motion), (N, 3, 3)."""
    day, ns = np.divmod(t_ns, 86_400_000_000_000)
    u1, u2 = 2440587.5 + day.astype(float), ns / 86400e9
    tt1, tt2 = erfa.taitt(*erfa.utctai(u1, u2))
    return erfa.c2t06a(tt1, tt2, u1, u2, 0.0, 0.0)


def dipole_field_itrf(r_itrf: np.ndarray) -> np.ndarray:
    """A tilted dipole (IGRF-14, 2025: g10, g11, h11 in nT), tesla, Earth-fixed axes."""
    g10, g11, h11 = -29350.0, -1410.3, 4545.5
    # B = (3 (m·r̂) r̂ − m) a³ / r³ with m = (g11, h11, g10): at the north pole B_r = 2 g10 < 0
    m = np.array([g11, h11, g10]) * 1e-9 * R_E**3
    rn = np.linalg.norm(r_itrf, axis=1, keepdims=True)
    u = r_itrf / rn
    return (3 * (u @ m)[:, None] * u - m) / rn**3


def true_attitude(g: IndependentPass, t_ns: np.ndarray) -> Rotation:
    """``body_from_gcrf``: the local vertical frame (z nadir, y against the orbit normal) with
    a slow three-axis oscillation of 0.3° on top."""
    t = (t_ns - g.t0_ns) * 1e-9
    r, v = kepler_state(g, t)
    z = -r / np.linalg.norm(r, axis=1, keepdims=True)
    h = np.cross(r, v)
    y = -h / np.linalg.norm(h, axis=1, keepdims=True)
    x = np.cross(y, z)
    lvlh_from_gcrf = Rotation.from_matrix(np.stack([x, y, z], axis=1))
    wobble = np.radians(0.3) * np.column_stack(
        [
            np.sin(2 * np.pi * t / 230 + 0.4),
            np.sin(2 * np.pi * t / 370 + 1.3),
            np.sin(2 * np.pi * t / 510),
        ]
    )
    return Rotation.from_rotvec(wobble) * lvlh_from_gcrf


def body_rate(g: IndependentPass, t_ns: np.ndarray) -> np.ndarray:
    """ω of the body in body axes (rad/s) by a central difference over ±1 ms of the truth."""
    h = 1_000_000
    dq = true_attitude(g, t_ns + h) * true_attitude(g, t_ns - h).inv()
    return -dq.as_rotvec() / 2e-3  # R(t+h) R(t−h)ᵀ = exp(−[ω]× 2h) for R = body_from_gcrf


def _noisy(rot: Rotation, sigma_xyz: np.ndarray, rng: np.random.Generator) -> Rotation:
    """A small body-axes error rotation (σ per axis, rad) applied to ``body_from_gcrf``."""
    return Rotation.from_rotvec(rng.normal(0, 1, (len(rot), 3)) * sigma_xyz) * rot


def _stamp(t_ns: int):
    return STORE.types['builtin_interfaces/msg/Time'](
        sec=int(t_ns // 10**9), nanosec=int(t_ns % 10**9)
    )


def _header(t_ns: int, frame: str):
    return STORE.types['std_msgs/msg/Header'](stamp=_stamp(t_ns), frame_id=frame)


class _Log:
    """A ROS 2 MCAP written message by message (the mcap library, rosbags' CDR)."""

    def __init__(self, path: Path) -> None:
        self.file = path.open('wb')
        self.writer = Writer(self.file)
        self.writer.start(profile='ros2', library='independent-pass')
        self.channels: dict[str, int] = {}
        self.types: dict[str, str] = {}

    def write(self, topic: str, msgtype: str, msg, t_ns: int) -> None:
        if topic not in self.channels:
            text, _ = STORE.generate_msgdef(msgtype, ros_version=2)
            sid = self.writer.register_schema(
                msgtype.replace('/msg/', '/msg/'), 'ros2msg', text.encode()
            )
            self.channels[topic] = self.writer.register_channel(topic, 'cdr', sid)
            self.types[topic] = msgtype
        data = bytes(STORE.serialize_cdr(msg, msgtype))
        self.writer.add_message(self.channels[topic], log_time=t_ns, data=data, publish_time=t_ns)

    def close(self) -> None:
        self.writer.finish()
        self.file.close()


def write_independent_pass(path: Path, g: IndependentPass | None = None) -> dict:
    """Write the pass; returns the truth: epochs (ns), ``body_from_gcrf`` xyzw, bias step."""
    g = g or IndependentPass()
    rng = np.random.default_rng(g.seed)
    T = STORE.types
    t_g = g.t0_ns + np.round(np.arange(0, g.duration_s, 1 / g.gyro_hz) * 1e9).astype(np.int64)
    truth = true_attitude(g, t_g)
    step_ns = g.t0_ns + round(g.bias_step_s * 1e9)
    bias = np.where((t_g >= step_ns)[:, None], np.add(g.bias0, g.bias_step), g.bias0)
    gyro = body_rate(g, t_g) + bias + rng.normal(0, g.arw * np.sqrt(g.gyro_hz), (t_g.size, 3))

    t_1 = t_g[:: int(g.gyro_hz)]
    t_2 = t_g[:: int(g.gyro_hz // 2)]
    r, v = kepler_state(g, (t_1 - g.t0_ns) * 1e-9)
    m = itrf_from_gcrf(t_1)
    r_itrf = np.einsum('nij,nj->ni', m, r)
    v_itrf = np.einsum('nij,nj->ni', m, v) - np.cross([0, 0, OMEGA_EARTH], r_itrf)
    att_1 = true_attitude(g, t_1)
    sun = sun_gcrf(t_1) - r
    sun_u = sun / np.linalg.norm(sun, axis=1, keepdims=True)
    # the Earth's cylindrical shadow
    along = np.einsum('ij,ij->i', r, sun_u)
    lit = (along > 0) | (np.linalg.norm(r - along[:, None] * sun_u, axis=1) > R_E)
    sun_body = _noisy(att_1, np.full(3, g.sun_sigma), rng).apply(sun_u)
    b_gcrf = np.einsum('nji,nj->ni', m, dipole_field_itrf(r_itrf))
    b_body = att_1.apply(b_gcrf) + rng.normal(0, g.mag_sigma_t, (t_1.size, 3))
    onboard = _noisy(att_1, np.full(3, g.onboard_sigma), rng).as_quat()

    att_2 = true_attitude(g, t_2)
    star = Rotation.from_rotvec(star_tracker_errors(g, t_2.size, rng)) * att_2  # body_from_gcrf
    star_frame = 'gcrf'
    if g.tracker_frame is not None:
        star = g.tracker_mounting.inv() * star  # tracker_from_gcrf: the tracker's own frame

    log = _Log(path)
    if g.tracker_frame is not None:
        q = g.tracker_mounting.as_quat()  # body_from_tracker: the tracker frame in the body's
        tf = T['geometry_msgs/msg/TransformStamped'](
            header=_header(g.t0_ns, 'base_link'), child_frame_id=g.tracker_frame,
            transform=T['geometry_msgs/msg/Transform'](
                translation=T['geometry_msgs/msg/Vector3'](x=0.2, y=0.0, z=0.5),
                rotation=T['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3]),
            ),
        )  # fmt: skip
        log.write(
            '/tf_static',
            'tf2_msgs/msg/TFMessage',
            T['tf2_msgs/msg/TFMessage'](transforms=[tf]),
            g.t0_ns,
        )
    events = [(int(t), 0, k) for k, t in enumerate(t_g)]
    events += [(int(t), 1, k) for k, t in enumerate(t_1)]
    events += [(int(t), 2, k) for k, t in enumerate(t_2)]
    vec3 = T['geometry_msgs/msg/Vector3']
    quat = T['geometry_msgs/msg/Quaternion']
    cov9 = np.zeros(9)
    for t, kind, k in sorted(events):
        if kind == 0:
            w = gyro[k]
            log.write('/imu', 'sensor_msgs/msg/Imu', T['sensor_msgs/msg/Imu'](
                header=_header(t, 'base_link'), orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.r_[-1.0, np.zeros(8)],
                angular_velocity=vec3(x=w[0], y=w[1], z=w[2]),
                angular_velocity_covariance=cov9 + np.eye(3).ravel() * (g.arw**2 * g.gyro_hz),
                linear_acceleration=vec3(x=0.0, y=0.0, z=0.0), linear_acceleration_covariance=cov9,
            ), t)  # fmt: skip
        elif kind == 2:
            since = (t - g.t0_ns) * 1e-9
            if g.star_outage_s is not None and g.star_outage_s[0] <= since < g.star_outage_s[1]:
                continue
            q = star[k].inv().as_quat()  # the ROS reading: the body's (or tracker's) orientation
            frame_id = star_frame if g.tracker_frame is None else 'gcrf'
            log.write('/star_tracker', 'geometry_msgs/msg/QuaternionStamped',
                      T['geometry_msgs/msg/QuaternionStamped'](
                          header=_header(t, frame_id), quaternion=quat(x=q[0], y=q[1], z=q[2], w=q[3])),
                      t)  # fmt: skip
        else:
            if lit[k] and g.vector_sensors:
                s = sun_body[k]
                log.write('/sun_sensor', 'geometry_msgs/msg/Vector3Stamped',
                          T['geometry_msgs/msg/Vector3Stamped'](
                              header=_header(t, 'base_link'), vector=vec3(x=s[0], y=s[1], z=s[2])),
                          t)  # fmt: skip
            b = b_body[k]
            if g.vector_sensors:
                log.write('/magnetometer', 'sensor_msgs/msg/MagneticField',
                      T['sensor_msgs/msg/MagneticField'](
                          header=_header(t, 'base_link'), magnetic_field=vec3(x=b[0], y=b[1], z=b[2]),
                          magnetic_field_covariance=cov9), t)  # fmt: skip
            qo = onboard[k]
            log.write('/attitude_estimate', 'std_msgs/msg/Float64MultiArray',
                      T['std_msgs/msg/Float64MultiArray'](
                          layout=T['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
                          data=np.array([qo[3], qo[0], qo[1], qo[2]])), t)  # fmt: skip
            p = r_itrf[k] + rng.normal(0, g.gnss_sigma_m, 3)
            vv = v_itrf[k] + rng.normal(0, g.gnss_sigma_m_s, 3)
            since = (t - g.t0_ns) * 1e-9
            if g.gnss_gap_s is not None and g.gnss_gap_s[0] <= since < g.gnss_gap_s[1]:
                continue
            pose = T['geometry_msgs/msg/PoseWithCovariance'](
                pose=T['geometry_msgs/msg/Pose'](
                    position=T['geometry_msgs/msg/Point'](x=p[0], y=p[1], z=p[2]),
                    orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0)),
                covariance=np.zeros(36))  # fmt: skip
            twist = T['geometry_msgs/msg/TwistWithCovariance'](
                twist=T['geometry_msgs/msg/Twist'](
                    linear=vec3(x=vv[0], y=vv[1], z=vv[2]), angular=vec3(x=0.0, y=0.0, z=0.0)),
                covariance=np.zeros(36))  # fmt: skip
            log.write(
                '/gnss',
                'nav_msgs/msg/Odometry',
                T['nav_msgs/msg/Odometry'](
                    header=_header(t, 'ecef'), child_frame_id='ecef', pose=pose, twist=twist
                ),
                t,
            )
    log.close()
    return {
        't_ns': t_g,
        'body_from_gcrf_xyzw': truth.as_quat(),
        'bias_step_ns': step_ns,
        'r_gcrf': (t_1, r, v),
    }


def star_tracker_errors(g: IndependentPass, n: int, rng: np.random.Generator) -> np.ndarray:
    """Rotation-vector errors in body axes, (n, 3): σ across the boresight, larger about it."""
    z = np.asarray(g.star_boresight) / np.linalg.norm(g.star_boresight)
    x = np.cross([1.0, 0, 0], z) if abs(z[0]) < 0.9 else np.cross([0, 1.0, 0], z)
    x /= np.linalg.norm(x)
    body_from_bore = np.column_stack([x, np.cross(z, x), z])
    e = rng.normal(0, 1, (n, 3)) * [g.star_sigma, g.star_sigma, g.star_roll_sigma]
    return e @ body_from_bore.T


def star_tracker_covariance(g: IndependentPass) -> np.ndarray:
    """The tracker's error covariance in body axes, rad² (3, 3), as ``star_tracker_errors``."""
    z = np.asarray(g.star_boresight) / np.linalg.norm(g.star_boresight)
    return g.star_sigma**2 * np.eye(3) + (g.star_roll_sigma**2 - g.star_sigma**2) * np.outer(z, z)


def gyro_and_tracker(
    g: IndependentPass, outage_s: tuple[float, float] | None = None
) -> dict[str, np.ndarray]:
    """The gyro (10 Hz) and star tracker (2 Hz, NaN rows between readings and in the outage)
    of the pass as arrays at the gyro epochs, with the truth ``body_from_gcrf`` (scalar last).

    The gyro's rate of row k is the body rate at its epoch (plus bias and noise); the tracker's
    rows are ``body_from_gcrf`` as measured, scalar last.
    """
    rng = np.random.default_rng(g.seed)
    t = g.t0_ns + np.round(np.arange(0, g.duration_s, 1 / g.gyro_hz) * 1e9).astype(np.int64)
    truth = true_attitude(g, t)
    step_ns = g.t0_ns + round(g.bias_step_s * 1e9)
    bias = np.where((t >= step_ns)[:, None], np.add(g.bias0, g.bias_step), g.bias0)
    gyro = body_rate(g, t) + bias + rng.normal(0, g.arw * np.sqrt(g.gyro_hz), (t.size, 3))
    star = np.full((t.size, 4), np.nan)
    rows = np.arange(0, t.size, int(g.gyro_hz // 2))
    if outage_s is not None:
        since = (t[rows] - g.t0_ns) * 1e-9
        rows = rows[(since < outage_s[0]) | (since >= outage_s[1])]
    err = star_tracker_errors(g, rows.size, rng)
    star[rows] = (Rotation.from_rotvec(err) * truth[rows]).as_quat()
    return {'t_ns': t, 'gyro': gyro, 'star': star, 'truth': truth.as_quat(), 'bias': bias}
