"""The message types marmotte's simulated logs carry where ROS has no standard one.

Each is a ROS 2 ``.msg`` definition registered in a rosbags typestore for writing; the writers
embed the definition in the log (an MCAP schema, a bag connection), so any reader decodes the
messages without this module.

- ``marmotte_msgs/msg/RelativeNavigation``: the chaser relative to the target, position and
  velocity in the target's LVLH frame (m, m/s, velocity in the rotating frame) with their 1σ.
- ``marmotte_msgs/msg/SunSensorAngles``: a two-axis sun sensor's dihedral angles α (about the
  sensor's x) and β (about its y), rad, both zero with the Sun on the boresight z.
- ``marmotte_msgs/msg/EarthSensorAngles``: an Earth sensor's roll (about x) and pitch (about
  y), rad, both zero with the Earth's centre on the boresight z.
"""

from __future__ import annotations

from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

RELATIVE_NAVIGATION = 'marmotte_msgs/msg/RelativeNavigation'
SUN_SENSOR_ANGLES = 'marmotte_msgs/msg/SunSensorAngles'
EARTH_SENSOR_ANGLES = 'marmotte_msgs/msg/EarthSensorAngles'

DEFINITIONS = {
    RELATIVE_NAVIGATION: """# Chaser relative to the target, in the target's LVLH frame (header.frame_id).
std_msgs/Header header
geometry_msgs/Vector3 position   # m
geometry_msgs/Vector3 velocity   # m/s, in the rotating LVLH frame
float64 sigma_position           # 1 sigma per component, m
float64 sigma_velocity           # 1 sigma per component, m/s
""",
    SUN_SENSOR_ANGLES: """# Two-axis sun sensor: dihedral angles of the Sun, sensor frame (header.frame_id).
std_msgs/Header header
float64 alpha   # rad, about x: atan2(-s_y, s_z) for the Sun direction s
float64 beta    # rad, about y: atan2(s_x, s_z)
""",
    EARTH_SENSOR_ANGLES: """# Earth sensor: roll and pitch of the Earth's centre, sensor frame (header.frame_id).
std_msgs/Header header
float64 roll    # rad, about x: atan2(-e_y, e_z) for the nadir direction e
float64 pitch   # rad, about y: atan2(e_x, e_z)
""",
}


def typestore_with_custom_types(store: Any = None) -> Any:
    """A ROS 2 typestore (Humble by default) that also knows ``marmotte_msgs``."""
    store = store or get_typestore(Stores.ROS2_HUMBLE)
    for name, text in DEFINITIONS.items():
        store.register(get_types_from_msg(text, name))
    return store


__all__ = [
    'DEFINITIONS',
    'EARTH_SENSOR_ANGLES',
    'RELATIVE_NAVIGATION',
    'SUN_SENSOR_ANGLES',
    'typestore_with_custom_types',
]
