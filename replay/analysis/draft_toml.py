"""The drafted mission file as TOML: values as literals, a comment line above every key."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from scipy.spatial.transform import Rotation

from replay.analysis.mission_schema import table_schema


@dataclass
class Draft:
    """A drafted mission: its text and what was decided, for the command's log lines."""

    text: str
    decisions: list[str]


def toml_value(value: Any) -> str:
    """A TOML literal: strings quoted, lists inline.

    Floats to 4 significant digits (an estimate's worth), list components to 10.
    """
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = f'{value:.4g}'
        return text if any(ch in text for ch in '.en') else text + '.0'
    if isinstance(value, list | tuple):
        # components of unit vectors and quaternions: enough digits to keep the unit norm
        return (
            '['
            + ', '.join(
                f'{float(v):.10g}' if not isinstance(v, str | list | tuple) else toml_value(v)
                for v in value
            )
            + ']'
        )
    msg = f'draft-mission: cannot write {value!r} as TOML'
    raise TypeError(msg)


def dump_toml(doc: dict[str, Any], comments: dict[tuple[str, str], str] | None = None) -> str:
    """Tables in order, a comment line above every key (its schema doc, then ``comments``)."""
    comments = comments or {}
    lines: list[str] = []

    def table(name: str, body: dict[str, Any]) -> None:
        scalars = {k: v for k, v in body.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in body.items() if isinstance(v, dict)}
        if scalars or not subs:
            if (name, '') in comments:
                lines.extend(f'# {ln}' for ln in comments[name, ''].splitlines())
            lines.append(f'[{name}]')
            schema = table_schema(name)
            for key, value in scalars.items():
                spec = schema.key(key)
                doc = (
                    spec.doc + (f' ({spec.unit})' if spec and spec.unit != '-' else '')
                    if spec
                    else ''
                )
                extra = comments.get((name, key))
                lines.append(f'# {doc}' + (f'. {extra}' if extra else ''))
                lines.append(f'{key} = {toml_value(value)}')
            lines.append('')
        for key, value in subs.items():
            table(f'{name}.{key}', value)

    for name, body in doc.items():
        if name == 'streams':
            for s, b in body.items():
                table(f'streams.{s}', b)
            continue
        table(name, body)
    return '\n'.join(lines)


def rotation_text(r: Rotation) -> list[float]:
    """x, y, z, w rounded to 9 digits (a TOML quaternion of unit norm within 1e-9)."""
    q = r.as_quat()
    q = q if q[3] >= 0 else -q
    return [round(float(x), 9) for x in q]


__all__ = ['Draft', 'dump_toml', 'rotation_text', 'toml_value']
