"""The log's static frame tree: ``/tf_static`` (``tf2_msgs/TFMessage``) as named rotations.

A ``TransformStamped`` with ``header.frame_id = P`` and ``child_frame_id = C`` carries the
pose of C in P: its rotation takes C coordinates to P coordinates, ``P_from_C`` (scalar-last,
as ROS writes it), and its translation is C's origin in P, metres. ``FrameTree.rotation``
composes them along the tree in either direction: ``tree.rotation('base_link', 'st_link')``
is ``base_link_from_st_link``. Translations are kept (a lever arm) but no attitude quantity
needs them.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ingest.errors import FormatError
from ingest.inspection import inspect_log
from ingest.log_layout import Layout
from ingest.read import read_pass

TF_STATIC = '/tf_static'
_TF_TYPES = {'tf2_msgs/msg/TFMessage', 'tf2_msgs/TFMessage'}


@dataclass(frozen=True)
class StaticTransform:
    """One edge: ``parent_from_child`` and the child's origin in the parent (m)."""

    parent: str
    child: str
    parent_from_child: Rotation
    translation_m: tuple[float, float, float]


@dataclass
class FrameTree:
    """The static transforms of a log, by child frame."""

    edges: dict[str, StaticTransform] = field(default_factory=dict)

    @property
    def frames(self) -> set[str]:
        """Every frame named, parents and children."""
        return {e.parent for e in self.edges.values()} | set(self.edges)

    def __bool__(self) -> bool:
        return bool(self.edges)

    def rotation(self, target: str, source: str) -> Rotation | None:
        """``target_from_source`` through the tree, or None when they are not connected."""
        if target == source:
            return Rotation.identity()
        links: dict[str, list[tuple[str, Rotation]]] = {}
        for e in self.edges.values():
            links.setdefault(e.parent, []).append((e.child, e.parent_from_child.inv()))
            links.setdefault(e.child, []).append((e.parent, e.parent_from_child))
        # breadth first from source, carrying frame_from_source
        seen = {source: Rotation.identity()}
        queue = deque([source])
        while queue:
            here = queue.popleft()
            for there, there_from_here in links.get(here, []):
                if there not in seen:
                    seen[there] = there_from_here * seen[here]
                    queue.append(there)
        return seen.get(target)


def _transform(path: Path, item: dict, k: int) -> StaticTransform:
    try:
        parent = str(item['header']['frame_id']).lstrip('/')
        child = str(item['child_frame_id']).lstrip('/')
        rot = item['transform']['rotation']
        q = np.array([rot['x'], rot['y'], rot['z'], rot['w']], dtype=np.float64)
        tr = item['transform']['translation']
        translation = (float(tr['x']), float(tr['y']), float(tr['z']))
    except (KeyError, TypeError, ValueError) as err:
        raise FormatError(
            path, None, 'a geometry_msgs/TransformStamped', f'message {k}: {err}'
        ) from err
    norm = float(np.linalg.norm(q))
    if not np.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise FormatError(
            path, None, f'a unit rotation quaternion from {parent} to {child}', f'norm {norm:.6g}'
        )
    return StaticTransform(parent, child, Rotation.from_quat(q), translation)


def read_static_transforms(log: Path | str, layouts: Layout | None = None) -> FrameTree:
    """Every transform of the log's ``/tf_static`` (an empty tree without one).

    ``layouts`` reads a file of CCSDS space packets (which has no ``/tf_static``).

    A child published twice keeps its last transform (``tf2`` does the same).

    Raises:
        FormatError: A transform that is not one (missing members, a quaternion not of unit
            norm within 1e-3), naming the log and the frames.
    """
    path = Path(log)
    channels = {c.topic: c.schema for c in inspect_log(path, layouts).channels}
    if channels.get(TF_STATIC) not in _TF_TYPES:
        return FrameTree()
    stream = read_pass(path, [TF_STATIC], {TF_STATIC: ['transforms']}, layouts=layouts).streams.get(
        TF_STATIC
    )
    tree = FrameTree()
    if stream is None:
        return tree
    order = np.argsort(stream.t_ns, kind='stable')
    column = stream.columns['transforms']
    k = 0
    for row in order:
        for item in column[row] or []:
            t = _transform(path, item, k)
            tree.edges[t.child] = t
            k += 1
    return tree


__all__ = ['TF_STATIC', 'FrameTree', 'StaticTransform', 'read_static_transforms']
