"""The drafted mission's estimated values (steps 4 and 5 of ``mission_draft``).

Noise from ``sensor_noise``; the prediction law from the attitude against the orbital frames;
every value written with a comment saying where it came from. The defaults that one pass
cannot estimate are stated where they are written: the gyro's bias walk (1e-7 rad/s/√s, a
navigation-grade gyro's; a MEMS gyro's is 1e-5), the initial bias 1σ (1e-3 rad/s, above
any gyro a spacecraft flies), a restart after 60 s with no reading accepted.
"""

from __future__ import annotations

import tempfile
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ingest.mission import load_mission
from replay.analysis.draft_toml import Draft, dump_toml, rotation_text
from replay.analysis.mission_schema import check_mission
from replay.analysis.mission_tables import reference_direction
from replay.analysis.replay_types import ReplayInputs
from replay.analysis.sensor_noise import direction_noise, gyro_noise, quaternion_noise
from replay.prediction.attitude_laws import LocalOrbitalLaw
from replay.prediction.attitude_provider import interpolate_attitude
from sensors.magnetic_field import bundled_wmm
from sensors.quaternions import rotate_xyzw
from sensors.scene import Scene

BIAS_WALK = 1e-7
INITIAL_BIAS_SIGMA = 1e-3
REINIT_AFTER_S = 60.0
#: Above this spread about its best law the attitude follows none: no prediction is drafted.
LAW_SPREAD_DEG = 5.0
DEFAULT_POINTING_DEG = 0.5


def _deg(x: float) -> str:
    return f'{np.degrees(x):.4g}°'


def _conventions(doc, inputs: ReplayInputs, comments) -> list[str]:
    said = []
    for name, conv in inputs.conventions.items():
        table = doc['streams'][name]
        table['convention'] = conv.direction
        key = f'streams.{name}'
        comments[key, 'convention'] = f'{conv.source} ({conv.detection.reason})'
        if 'scalar' in table or not _named(inputs, name):
            table['scalar'] = conv.scalar
            comments[key, 'scalar'] = f'{conv.source} with the convention'
        said.append(f'{name}: {conv.direction}, scalar {conv.scalar} ({conv.source})')
    return said


def _named(inputs: ReplayInputs, name: str) -> bool:
    cols = list(inputs.recorded[name].columns)
    return len(cols) >= 4 and [c.rsplit('.', 1)[-1] for c in cols[:4]] == ['x', 'y', 'z', 'w']


def _gyro(doc, inputs: ReplayInputs, comments) -> tuple[float, str]:
    t, w = inputs.values(inputs.gyro)
    sigma_g, sigma_w = gyro_noise(t, w)
    f = doc['filter']
    f['gyro_noise'] = sigma_g
    comments['filter', 'gyro_noise'] = (
        f'estimated: rate noise {sigma_w:.3g} rad/s per sample from the second differences '
        f'of {t.size} readings'
    )
    f['bias_walk'] = BIAS_WALK
    comments['filter', 'bias_walk'] = (
        'not estimated from one pass: a navigation-grade gyro (MEMS: 1e-5)'
    )
    f['initial_bias_sigma'] = INITIAL_BIAS_SIGMA
    comments['filter', 'initial_bias_sigma'] = 'stated default, above any flight gyro bias'
    f['reinit_after_s'] = REINIT_AFTER_S
    comments['filter', 'reinit_after_s'] = 'stated default'
    return sigma_g, f'gyro {inputs.gyro}: σ_g {sigma_g:.3g} rad/√s'


def _tracker(doc, inputs: ReplayInputs, sigma_g: float, comments) -> tuple[str | None, str]:
    sensors = doc['filter']['sensors']
    name = next((n for n, s in sensors.items() if s['kind'] == 'quaternion'), None)
    if name is None or name not in inputs.recorded:
        return None, 'no quaternion sensor'
    t_g, w_g = inputs.values(inputs.gyro)
    t, q = inputs.values(name)
    noise = quaternion_noise(t_g, w_g, t, q[:, :4], sigma_g)
    key = f'filter.sensors.{name}'
    if noise is None:
        comments[key, 'sigma'] = 'not estimated (too few readings): check it'
        return name, f'{name}: noise not estimated'
    s = sensors[name]
    s['sigma'] = noise.sigma
    src = f'estimated against the gyro-propagated attitude over {noise.samples} readings'
    comments[key, 'sigma'] = src
    said = f'{name}: σ {_deg(noise.sigma)}'
    if noise.roll_sigma is not None:
        s['roll_sigma'] = noise.roll_sigma
        s['boresight'] = [round(x, 6) for x in noise.boresight]  # type: ignore[union-attr]
        s['boresight'] = list(np.asarray(s['boresight']) / np.linalg.norm(s['boresight']))
        comments[key, 'roll_sigma'] = src + ': the axis of the largest noise'
        comments[key, 'boresight'] = 'the axis of the largest noise (its sign is not known)'
        said += f', roll {_deg(noise.roll_sigma)}'
    return name, said


def _vectors(doc, inputs: ReplayInputs, tracker: str | None, comments) -> list[str]:
    said = []
    if inputs.orbit is None or tracker is None:
        return said
    t_q, q = inputs.values(tracker)
    for spec in inputs.sensors:
        if spec.kind != 'vector':
            continue
        t, v = inputs.values(spec.name)
        inside = (t >= t_q[0]) & (t <= t_q[-1]) & np.all(np.isfinite(v[:, :3]), axis=1)
        if inside.sum() < 10:
            continue
        t, v = t[inside], v[inside, :3]
        field = bundled_wmm() if spec.target == 'magnetic_field' else None
        ref = reference_direction(spec, Scene.from_orbit(inputs.orbit, t, magnetic_model=field))
        att, _ = interpolate_attitude(t_q, q[:, :4], t, method='LINEAR')
        est = direction_noise(v / np.linalg.norm(v, axis=1, keepdims=True), rotate_xyzw(att, ref))
        if est is None:
            continue
        sigma, med = est
        key = f'filter.sensors.{spec.name}'
        doc['filter']['sensors'][spec.name]['sigma'] = float(max(sigma, 1e-5))
        comments[key, 'sigma'] = (
            f'estimated: median angle {_deg(med)} between {t.size} readings and the '
            f"{spec.target.replace('_', ' ')} model seen through {tracker}'s attitude "
            '(sensor noise and model error together)'
        )
        said.append(f'{spec.name}: σ {_deg(sigma)}')
    return said


def guess_prediction(inputs: ReplayInputs, tracker: str | None) -> tuple[dict | None, str, float]:
    """The law the attitude follows best, why, and the largest angle to it (rad).

    The laws tried: lvlh and qsw (each with its best constant offset), and inertial.
    """
    if inputs.orbit is None or tracker is None:
        return None, 'no prediction: no orbit or no attitude to guess it from', 0.0
    t, q = inputs.values(tracker)
    ok = np.flatnonzero(np.all(np.isfinite(q[:, :4]), axis=1))
    rows = ok[np.linspace(0, ok.size - 1, min(500, ok.size)).astype(int)]
    t = t[rows]
    # no orbit in a gap of its samples: the laws are judged where there is one
    laws = {
        law: LocalOrbitalLaw(inputs.orbit, law).attitude(t).body_from_gcrf_xyzw
        for law in ('lvlh', 'qsw')
    }
    known = np.all(np.isfinite(laws['lvlh']), axis=1)
    t, att = t[known], Rotation.from_quat(q[rows[known], :4])
    fits = [(law, att * Rotation.from_quat(laws[law][known]).inv()) for law in laws]
    fits.append(('inertial', att))
    scored = []
    for law, offset in fits:
        mean = offset.mean()
        spread = float(np.sqrt(np.mean((offset * mean.inv()).magnitude() ** 2)))
        scored.append((spread, law, mean, float(np.max((offset * mean.inv()).magnitude()))))
    scored.sort(key=lambda x: x[0])
    spread, law, mean, largest = scored[0]
    text = ', '.join(f'{lw} {np.degrees(s):.3g}°' for s, lw, *_ in scored)
    why = f'RMS spread of the attitude about each law with its best constant offset: {text}'
    if np.degrees(spread) > LAW_SPREAD_DEG:
        return None, f'no law within {LAW_SPREAD_DEG}°: {why}', 0.0
    if law == 'inertial':
        return {'law': 'inertial', 'body_from_gcrf': rotation_text(mean)}, why, largest
    table: dict[str, Any] = {'law': law}
    if mean.magnitude() > np.radians(0.01):
        table['body_from_local'] = rotation_text(mean)
    return table, why, largest


def estimate_and_render(
    log: Path, channels: list, doc: dict, inputs: ReplayInputs, orbit_why: str,
    decisions: list[str],
) -> Draft:  # fmt: skip
    """Fill the first mission's estimates in, render and check it."""
    comments: dict[tuple[str, str], str] = {}
    doc['mission'] = {
        'name': log.stem,
        'time_basis': 'header',
        'description': f'drafted from {log.name} by marmotte draft-mission',
    }
    comments['mission', ''] = (
        f'Drafted by marmotte draft-mission from {log.name} on '
        f'{datetime.now(UTC).strftime("%Y-%m-%d")}.\n'
        "Every value says where it came from in the comment above it; read those that say 'check'."
    )
    for c in channels:
        comments[f'streams.{c.name}', ''] = f'{c.topic}: {c.why}'
    decisions += _conventions(doc, inputs, comments)
    sigma_g, said = _gyro(doc, inputs, comments)
    decisions.append(said)
    tracker, said = _tracker(doc, inputs, sigma_g, comments)
    decisions.append(said)
    decisions += _vectors(doc, inputs, tracker, comments)
    if 'orbit' in doc:
        comments['orbit', 'frame'] = orbit_why
        decisions.append(
            f'orbit: [streams.{doc["orbit"]["stream"]}] in {doc["orbit"]["frame"]} ({orbit_why})'
        )
    prediction, why, largest = guess_prediction(inputs, tracker)
    decisions.append(f'prediction: {prediction["law"] if prediction else "none"} ({why})')
    if prediction:
        doc['prediction'] = prediction
        comments['prediction', 'law'] = 'guessed: ' + why
        # this pass's own behaviour about the law is not an event: a departure beyond it is
        threshold = max(DEFAULT_POINTING_DEG, float(np.ceil(np.degrees(largest) * 1.5 * 10) / 10))
        doc['events'] = {'pointing_error_deg': threshold}
        comments['events', 'pointing_error_deg'] = (
            f'1.5 × the largest angle to the law in this pass ({_deg(largest)}), at least '
            f'the default {DEFAULT_POINTING_DEG}°'
        )
    text = dump_toml(doc, comments)
    if 'orbit' not in doc:
        text += _ORBIT_TO_FILL
    with tempfile.TemporaryDirectory(prefix='marmotte-draft-') as tmp:
        path = Path(tmp) / f'{log.stem}.toml'
        path.write_text(text, encoding='utf-8')
        check_mission(load_mission(path))
    return Draft(text, decisions)


_ORBIT_TO_FILL = """
# The log has no position/velocity stream: give the orbit here, one of
# [orbit]
# tle = ["1 ...", "2 ..."]
# oem = "ephemeris.oem"
# [orbit.elements]
# epoch = "2026-01-01T00:00:00Z"
# a_km = 7000.0
# e = 0.001
# i_deg = 98.0
# raan_deg = 0.0
# argp_deg = 0.0
# mean_anomaly_deg = 0.0
"""

__all__ = ['estimate_and_render', 'guess_prediction']
