"""Decode one APID's packets into columns through ccsdspy, then calibrate raw → engineering.

ccsdspy decodes a byte stream of packets of one layout in a few vectorized numpy passes
(``FixedLength``, or ``VariableLength`` when the last field is an ``expand`` array). The
packets of a batch are gathered from the file's buffer into one contiguous stream (one fancy
index, no per-packet loop) and handed to it. Calibrated fields keep their raw counts beside
the engineering values, as ``raw.<name>``.
"""

from __future__ import annotations

import io
import logging
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ingest.errors import FormatError
from ingest.packet_layout import ApidLayout, Calibration
from ingest.raw_messages import RawBatch


def _errors_only(record: logging.LogRecord) -> bool:
    return record.levelno >= logging.ERROR


# ccsdspy (≥ 2) logs a banner at import and its own sequence-count checks at WARNING on a
# console handler of its own; ours are reported with their byte offsets, so only its errors pass.
logging.getLogger('ccsdspy').addFilter(_errors_only)


def _ccsdspy():
    import ccsdspy  # imported on first use: most logs are not packets

    return ccsdspy


def gather(buf: NDArray[np.uint8], offsets: NDArray[np.int64], sizes: NDArray[np.int64]) -> bytes:
    """The rows ``buf[offsets[i] : offsets[i] + sizes[i]]`` back to back, in one indexing pass."""
    if offsets.shape[0] == 0:
        return b''
    if bool(np.all(sizes == sizes[0])):
        return buf[offsets[:, None] + np.arange(int(sizes[0]))].tobytes()
    starts = np.zeros(sizes.shape[0], np.int64)
    np.cumsum(sizes[:-1], out=starts[1:])
    index = np.arange(int(sizes.sum()), dtype=np.int64) + np.repeat(offsets - starts, sizes)
    return buf[index].tobytes()


def calibrate(raw: NDArray, cal: Calibration) -> NDArray[np.float64]:
    """Engineering values from raw ones: Σ cₖ rawᵏ, or linear in the table (held at its ends)."""
    x = np.asarray(raw, dtype=np.float64)
    if cal.polynomial:
        return np.polynomial.polynomial.polyval(x, np.asarray(cal.polynomial))
    pts = np.asarray(cal.table, dtype=np.float64)
    return np.interp(x, pts[:, 0], pts[:, 1])


class PacketDecoder:
    """Columns of one APID's packets, by its layout.

    Args:
        path: The packet file (named in errors).
        layout: The APID's layout.
    """

    def __init__(self, path: Path, layout: ApidLayout) -> None:
        self.path = path
        self.layout = layout
        ccsdspy = _ccsdspy()
        fields = []
        for f in layout.fields:
            kw = {'name': f.name, 'data_type': f.data_type, 'bit_length': f.bit_length}
            if f.bit_offset is not None:
                kw['bit_offset'] = f.bit_offset
            if f.shape is None:
                fields.append(ccsdspy.PacketField(**kw))
            else:
                fields.append(ccsdspy.PacketArray(array_shape=f.shape, **kw))
        variable = layout.fixed_length is None
        self._packet = (ccsdspy.VariableLength if variable else ccsdspy.FixedLength)(fields)

    @property
    def leaf_paths(self) -> list[str]:
        """The columns a batch decodes to (fill fields dropped)."""
        out = [f.name for f in self.layout.fields if f.data_type != 'fill']
        out += [f'raw.{name}' for name in self.layout.calibration]
        return out

    def decode(self, batch: RawBatch, paths: list[str]) -> dict[str, NDArray]:
        """The chosen columns of a batch of this APID's packets.

        Raises:
            FormatError: If ccsdspy cannot decode them (naming the first packet's offset).
        """
        if len(batch) == 0:
            return {p: np.zeros(0) for p in paths}
        data = gather(batch.buffer, batch.offsets, batch.sizes)
        try:
            with warnings.catch_warnings():  # ccsdspy < 2 warns of sequence counts: ours says them
                warnings.filterwarnings('ignore', category=UserWarning, module='ccsdspy')
                decoded = self._packet.load(io.BytesIO(data))
        except Exception as err:  # ccsdspy raises plain exceptions: wrapped with the offset
            raise FormatError(
                self.path,
                int(batch.offsets[0]),
                f'packets of APID {self.layout.apid} in its layout',
                f'{type(err).__name__}: {err}',
            ) from err
        cols: dict[str, NDArray] = {}
        for p in paths:
            name = p.removeprefix('raw.')
            raw = np.asarray(decoded[name])
            if raw.dtype.kind in 'uif' and not raw.dtype.isnative:
                raw = raw.astype(raw.dtype.newbyteorder('='))  # ccsdspy keeps the packet's order
            cal = self.layout.calibration.get(name)
            cols[p] = raw if (cal is None or p.startswith('raw.')) else calibrate(raw, cal)
        return cols


__all__ = ['PacketDecoder', 'calibrate', 'gather']
