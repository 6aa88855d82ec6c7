"""Row and block copies for compiled kernels, element by element.

numba compiles an array-to-slice assignment (``a[k] = row``, ``m[:3, :3] = block``) with a
formatted shape-mismatch error (f-strings, str of ints, joins): 12 s of the demo's first-run
compilation, measured, for copies whose shapes are right by construction. These loops
compile in a fraction of a second.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def put1(dst, src):
    """``dst[:] = src`` for 1-D arrays (``dst`` a view: a row of a larger array)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@njit(cache=True)
def put2(dst, src):
    """``dst[:, :] = src`` for 2-D arrays."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


__all__ = ['put1', 'put2']
