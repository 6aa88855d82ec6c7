"""The mission file of a simulated scenario: its streams, filter sensors, prediction, events.

What ``marmotte replay --config`` reads for a pass the simulator wrote: one stream and one
``[filter.sensors.*]`` table per simulated sensor (a unit vector, two dihedral angles, or a
quaternion, with the noise the simulator used), the orbit's elements, the scenario's own
``[prediction]`` and ``[events]`` tables, and any extra tables a scenario adds (a plan).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from replay.simulation.mode_channel import mode_stream_toml

if TYPE_CHECKING:
    from replay.simulation.hipparcos_scenario import HipparcosScenario
    from replay.simulation.pass_simulation import LeoScenario

_STREAMS = {
    'gyro': ('/imu/data', '"angular_velocity"', 'rad/s'),
    'mag': ('/mag', '"magnetic_field"', 'T'),
    'sun': ('/sun_sensor', '"vector"', None),
    'earth': ('/earth_sensor', '["roll", "pitch"]', None),
    'star_tracker': ('/star_tracker', '"quaternion"', None),
}


def _fov(half_angle_deg: float) -> str:
    return f'boresight = [0.0, 0.0, 1.0]\nfield_of_view_deg = {half_angle_deg}\n'


_TWO_AXIS = """sensitive_axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]     # body axes: about x, about y
zero_references = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]    # both zero on the boresight +z
"""


def _filter_sensor_toml(sc: LeoScenario, name: str) -> str:
    if name == 'mag':
        return f"""[filter.sensors.mag]
kind = "vector"
target = "magnetic_field"
sigma = {1.2 * sc.mag_noise_t / 2.5e-5:.3g}             # rad (noise over a 25 uT field)
"""
    if name == 'sun':
        kind = 'vector' if sc.sun_sensor_output == 'vector' else 'dihedral_pair'
        return f"""[filter.sensors.sun]
kind = "{kind}"
target = "sun"
sigma = {sc.sun_noise}
eclipses = true               # no reading in eclipse is expected, not a dropout
{_TWO_AXIS + _fov(sc.sun_fov_deg) if kind == 'dihedral_pair' else ''}"""
    if name == 'earth':
        return f"""[filter.sensors.earth]
kind = "dihedral_pair"        # roll and pitch of the Earth's centre
target = "nadir"
sigma = {sc.earth_noise}
{_TWO_AXIS}"""
    bore = ', '.join(f'{x:.16g}' for x in sc.star_boresight)
    return f"""[filter.sensors.star_tracker]
kind = "quaternion"
sigma = {sc.star_noise}               # across the boresight
roll_sigma = {sc.star_roll_noise}         # about it
boresight = [{bore}]
sun_exclusion_deg = {sc.star_sun_exclusion_deg}
"""


def mission_toml(sc: LeoScenario, description: str, extra: str = '') -> str:
    """The scenario's mission file (what ``marmotte replay --config`` reads).

    Args:
        sc: The scenario (its sensors decide the streams and filter sensors).
        description: One line on the scenario.
        extra: More tables, appended as given (a plan, a relative navigation stream).
    """
    parts = [
        f"""# marmotte mission file: the simulated "{sc.name}" scenario
[mission]
name = "{sc.name}"
time_basis = "header"
description = "{description}"
"""
    ]
    for name in sc.sensors:
        if name not in _STREAMS:
            continue
        topic, fld, unit = _STREAMS[name]
        if name == 'sun' and sc.sun_sensor_output == 'angles':
            fld = '["alpha", "beta"]'
        unit_line = f'unit = "{unit}"\n' if unit else ''
        parts.append(
            f'[streams.{name}]\ntopic = "{topic}"\nfield = {fld}\n{unit_line}frame = "body"\n'
        )
    if 'onboard' in sc.sensors:
        parts.append('[streams.onboard]\ntopic = "/onboard/body_from_gcrf"\nfield = "quaternion"\n')
    parts.append('[streams.truth]\ntopic = "/truth/body_from_gcrf"\nfield = "quaternion"\n')
    parts.append(
        f"""[orbit.elements]
epoch = "{sc.orbit_epoch}"
a_km = {sc.a_m / 1e3}
e = {sc.e}
i_deg = {sc.i_deg}
raan_deg = {sc.raan_deg}
argp_deg = 0.0
mean_anomaly_deg = 0.0

[filter]
gyro = "gyro"
gyro_noise = {sc.gyro_arw}        # rad/sqrt(s)
bias_walk = {max(sc.gyro_bias_walk, 1e-7)}          # rad/s/sqrt(s)
initial_bias_sigma = 2e-4     # rad/s
reinit_after_s = {sc.reinit_after_s}        # restart from the tracker or two directions after this long unaccepted
"""
    )
    parts += [_filter_sensor_toml(sc, n) for n in sc.sensors if n in _STREAMS and n != 'gyro']
    mode_stream, mode_compare = mode_stream_toml(getattr(sc, 'flown', None))
    if mode_stream:
        parts.append(mode_stream)
    compare = 'truth = "truth"\n' + ('onboard = "onboard"\n' if 'onboard' in sc.sensors else '')
    compare += mode_compare
    if 'side_sun' in sc.sensors:
        parts.append(leo_three_geometric_tables(sc))
    parts.append(sc.prediction_toml())
    parts.append(f'[compare]\n{compare}')
    parts.append(sc.events_toml())
    if extra:
        parts.append(extra)
    return '\n'.join(parts)


def leo_mission_toml(sc: LeoScenario) -> str:
    """The mission file of the ``leo`` scenario."""
    return mission_toml(
        sc, 'Earth-pointing LEO: gyro, magnetometer, sun sensors, Earth sensor, star tracker'
    )


def leo_setpoint_tables(sc: LeoScenario) -> str:
    """Mission tables for a three-setpoint resolution of the ``leo`` pass in the replay.

    MARMOTTES's classic Earth-pointing law: the Earth sensor's roll and pitch and the yaw
    gyro (a mixed geometric-kinematic law, chained by the shortcut). Not in the scenario's
    mission file by default; append it to cross-check the filter with the three-setpoint
    solutions.
    """
    earth = f'{np.degrees(sc.earth_noise):.4g}'
    gyro = np.degrees(sc.gyro_arw * np.sqrt(sc.gyro_rate_hz))
    return _LEO_EARTH_ANGLES.format(earth=earth) + _LEO_YAW_GYRO.format(gyro=gyro)


def leo_three_geometric_tables(sc: LeoScenario) -> str:
    """Mission tables of a law of three geometric setpoints, fed to the filter (``side_sun``).

    The Earth sensor's roll and pitch fix the nadir direction; the side sun sensor's azimuth
    (about +z) fixes the yaw, where it sees the Sun (a third of each orbit). The solutions
    take the Earth sensor's place in the filter (``feed_filter``).
    """
    earth = np.degrees(sc.earth_noise)
    return (
        _LEO_EARTH_ANGLES.format(earth=f'{earth:.4g}')
        + f"""[streams.side_sun_azimuth]
topic = "/side_sun"
field = "alpha"

[sensors.side_sun_azimuth]
type = "dihedral"
target = "sun"
precision_deg = {np.degrees(sc.side_sun_noise):.4g}
sensitive = [0, 0, 1]
zero_reference = [1, 0, 0]
field_of_view = {{ cone = {{ axis = [1, 0, 0], half_angle_deg = {sc.side_sun_fov_deg - 1:g} }} }}

[reconstruct]
control = ["earth_roll", "earth_pitch", "side_sun_azimuth"]
feed_filter = true
"""
    )


_LEO_EARTH_ANGLES = """[streams.earth_roll]
topic = "/earth_sensor"
field = "roll"

[streams.earth_pitch]
topic = "/earth_sensor"
field = "pitch"

[sensors.earth_roll]
type = "earth"
precision_deg = {earth}
sensitive = [1, 0, 0]
zero_reference = [0, 0, 1]

[sensors.earth_pitch]
type = "earth"
precision_deg = {earth}
sensitive = [0, 1, 0]
zero_reference = [0, 0, 1]

"""


def hipparcos_setpoint_tables(sc: HipparcosScenario) -> str:
    """A mixed law for the scanner: the two-axis sun sensor's angles and the spin-axis gyro.

    The sun sensor on the spin axis fixes the Sun's direction in the body (the Sun stays 43°
    off the axis, always in view); the gyro about the axis carries the scan's phase (GGK).
    """
    sun = f'{np.degrees(sc.sun_noise):.4g}'
    gyro = np.degrees(sc.gyro_arw * np.sqrt(sc.gyro_rate_hz))
    return _HIPPARCOS_SETPOINTS.format(sun=sun, gyro=f'{gyro:.4g}')


_HIPPARCOS_SETPOINTS = """[streams.sun_alpha]
topic = "/sun_sensor"
field = "alpha"

[streams.sun_beta]
topic = "/sun_sensor"
field = "beta"

[streams.spin_gyro]
topic = "/imu/data"
field = "angular_velocity.z"

[sensors.sun_alpha]
type = "dihedral"
target = "sun"
precision_deg = {sun}
sensitive = [1, 0, 0]
zero_reference = [0, 0, 1]

[sensors.sun_beta]
type = "dihedral"
target = "sun"
precision_deg = {sun}
sensitive = [0, 1, 0]
zero_reference = [0, 0, 1]

[sensors.spin_gyro]
type = "rate_gyro"
precision_deg = {gyro}       # deg/s
axis = [0, 0, 1]

[reconstruct]
control = ["sun_alpha", "sun_beta", "spin_gyro"]
remove_filter_bias = true
"""


_LEO_YAW_GYRO = """[streams.yaw_gyro]
topic = "/imu/data"
field = "angular_velocity.z"

[sensors.yaw_gyro]
type = "rate_gyro"
precision_deg = {gyro:.4g}       # deg/s
axis = [0, 0, 1]

[reconstruct]
control = ["earth_roll", "earth_pitch", "yaw_gyro"]
remove_filter_bias = true
"""


__all__ = [
    'hipparcos_setpoint_tables',
    'leo_mission_toml',
    'leo_setpoint_tables',
    'leo_three_geometric_tables',
    'mission_toml',
]
