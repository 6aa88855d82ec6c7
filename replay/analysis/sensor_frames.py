"""Sensor frames turned into the body frame with the log's ``/tf_static`` mountings.

A stream's frame is its ``[streams.NAME] frame`` or, for a direction or a rate, its
``header.frame_id``; for an attitude stream ``header.frame_id`` names the *reference* (an
orientation in ``gcrf``), so only ``frame`` names the sensor frame whose attitude it gives
(a star tracker's ``st_link``). The body frame is ``[mission] body_frame``, else
``base_link`` when the tree has it, else the tree's one root.

When the log has a ``/tf_static``:

- a direction or rate stream (the gyro, a vector sensor) in a frame of the tree is rotated
  into body axes, ``v_body = body_from_frame v_frame``;
- an attitude stream of a sensor frame is read as that frame's attitude and turned into the
  body's, ``body_from_gcrf = body_from_sensor · sensor_from_gcrf`` (its convention detected
  through the mounting: ``attitude_streams``);
- a frame named neither by the tree, nor as the body (``body``, ``base_link``…), nor as an
  inertial reference is an error naming the stream.

Without a ``/tf_static`` readings are taken in body axes, as declared.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ingest.errors import MissionConfigError
from ingest.mission import Mission
from ingest.static_transforms import FrameTree
from ingest.stream import Pass

GCRF_FRAMES = {'gcrf', 'eci', 'j2000', 'eme2000', 'icrf', 'inertial', 'world', 'map'}
BODY_FRAMES = {'body', 'base_link', 'sc_body', 'spacecraft'}


@dataclass(frozen=True)
class Mounting:
    """A stream read in a sensor frame: the frame, the body frame, ``body_from_frame``."""

    stream: str
    frame: str
    body_frame: str
    body_from_frame: Rotation

    def as_dict(self) -> dict:
        """JSON-ready (``summary.json`` ``mountings``)."""
        q = self.body_from_frame.as_quat()
        return {
            'frame': self.frame, 'body_frame': self.body_frame,
            'body_from_frame_xyzw': [float(x) for x in (q if q[3] >= 0 else -q)],
        }  # fmt: skip


def body_frame(mission: Mission, tree: FrameTree) -> str:
    """The body frame's name (the module says how it is chosen)."""
    declared = (mission.raw.get('mission') or {}).get('body_frame')
    if declared:
        return str(declared)
    if 'base_link' in tree.frames or not tree:
        return 'base_link'
    roots = sorted({e.parent for e in tree.edges.values()} - set(tree.edges))
    return roots[0] if len(roots) == 1 else 'base_link'


def stream_frame(mission: Mission, recorded: Pass, name: str, attitude: bool) -> str | None:
    """The frame a stream's values are in (``None``: not said, so the body's)."""
    spec = mission.streams[name]
    if spec.frame:
        return spec.frame.lstrip('/')
    if attitude or name not in recorded:
        return None
    ids = recorded[name].frame_ids
    return ids[0].lstrip('/') if len(ids) == 1 and ids[0] else None


def mounting_of(
    mission: Mission, recorded: Pass, tree: FrameTree, name: str, *, attitude: bool
) -> Mounting | None:
    """The stream's mounting, None when it is in the body frame (or the log has no tree).

    Raises:
        MissionConfigError: A frame the tree does not connect to the body, naming the stream.
    """
    frame = stream_frame(mission, recorded, name, attitude)
    body = body_frame(mission, tree)
    if not tree or frame is None or frame == body or frame.lower() in BODY_FRAMES:
        return None
    if attitude and frame.lower() in GCRF_FRAMES:
        return None  # the reference of the orientation, not a sensor frame
    rot = tree.rotation(body, frame)
    if rot is None:
        where = 'frame' if mission.streams[name].frame else 'header.frame_id of its topic'
        raise MissionConfigError(
            mission.path, f'[streams.{name}] frame',
            f'the body frame {body!r} or a frame /tf_static connects to it '
            f'({", ".join(sorted(tree.frames))})', f'{frame!r} ({where})',
        )  # fmt: skip
    return Mounting(name, frame, body, rot)


def rotate_into_body(values: np.ndarray, mounting: Mounting) -> np.ndarray:
    """Rows of (x, y, z, …) in the sensor frame → the same rows with x, y, z in body axes."""
    out = np.array(values, dtype=np.float64)
    ok = np.all(np.isfinite(out[:, :3]), axis=1)
    out[ok, :3] = mounting.body_from_frame.apply(out[ok, :3])
    return out


__all__ = [
    'BODY_FRAMES',
    'GCRF_FRAMES',
    'Mounting',
    'body_frame',
    'mounting_of',
    'rotate_into_body',
    'stream_frame',
]
