"""The replay's CCSDS attitude outputs: ``attitude.aem`` (smoothed) and ``predicted.aem``.

Both are AEM v2 in KVN, GCRF to body, written by ``replay.ccsds.aem`` (Orekit's parser
conventions), every ``every``-th filter step and the last.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from replay.analysis.body_rates import body_rates
from replay.analysis.replay_types import ReplayResult
from replay.ccsds.aem import aem_from_attitude, write_aem
from replay.prediction.attitude_timeline import timeline_aem


def write_attitude_aem(res: ReplayResult, path: Path, *, every: int = 10) -> Path:
    """The smoothed attitude (every ``every``-th filter step) and its rates as an AEM v2.

    ``OBJECT_NAME`` and ``OBJECT_ID`` come from ``[mission] object_name`` and ``object_id``
    (the mission's name and ``UNKNOWN`` when absent); ``CREATION_DATE`` is the time of writing.
    """
    table = res.inputs.mission.raw.get('mission') or {}
    k = np.unique(np.r_[np.arange(0, res.fi.t_ns.size, every), res.fi.t_ns.size - 1])
    omega = body_rates(res, k)
    aem = aem_from_attitude(
        res.fi.t_ns[k], Rotation.from_quat(res.smoothed.q[k]),
        reference_frame='GCRF',
        object_name=table.get('object_name', res.inputs.mission.name.upper()),
        object_id=table.get('object_id', 'UNKNOWN'),
        omega_spacecraft=omega,
        comments=['smoothed attitude (MEKF + RTS) reconstructed by marmotte replay'],
    )  # fmt: skip
    return write_aem(aem, path, inputs=[res.inputs.recorded.path, res.inputs.mission.path])


def write_predicted_aem(res: ReplayResult, path: Path, *, every: int = 10) -> Path:
    """The timeline prediction over the pass as an AEM v2, one segment per leg and slew."""
    table = res.inputs.mission.raw.get('mission') or {}
    t = res.fi.t_ns[np.unique(np.r_[np.arange(0, res.fi.t_ns.size, every), res.fi.t_ns.size - 1])]
    aem = timeline_aem(
        res.predictor, t, reference_frame='GCRF',
        object_name=table.get('object_name', res.inputs.mission.name.upper()),
        object_id=table.get('object_id', 'UNKNOWN'),
    )  # fmt: skip
    return write_aem(aem, path, inputs=[res.inputs.mission.path])


__all__ = ['write_attitude_aem', 'write_predicted_aem']
