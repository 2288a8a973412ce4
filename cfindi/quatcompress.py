"""The firmware's compressed quaternion (``quatcompress.h``, log ``stateEstimateZ.quat``).

Bit-level codec used by :mod:`cfindi.frames` (re-exported there as ``quat_compress`` /
``quat_decompress``); tested in tests/test_frames.py against cflib's implementation.
"""
from __future__ import annotations

import numpy as np

_MASK9 = (1 << 9) - 1
_SQRT1_2 = np.sqrt(0.5)


def quat_compress(q):
    """Compress unit quaternions [x, y, z, w] (..., 4) to uint32 like the firmware's quatcompress.h
    (``stateEstimateZ.quat``): 2 bits index of the largest |component| (made positive), then the
    other three as sign bit + 9-bit magnitude scaled by 1/sqrt(2), most significant first.
    """
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    flat = q.reshape(-1, 4)
    out = np.empty(flat.shape[0], dtype=np.uint32)
    for n, v in enumerate(flat):
        il = int(np.argmax(np.abs(v)))  # first maximum, as the C loop with '>'
        negate = v[il] < 0
        comp = il
        for i in range(4):
            if i != il:
                negbit = int((v[i] < 0) ^ negate)
                mag = int(_MASK9 * (abs(v[i]) / _SQRT1_2) + 0.5)
                comp = (comp << 10) | (negbit << 9) | mag
        out[n] = comp
    return out.reshape(q.shape[:-1]) if q.ndim > 1 else out[0]


def quat_decompress(comp):
    """Inverse of :func:`quat_compress`: uint32 (...) -> quaternions [x, y, z, w] (..., 4)."""
    c = np.asarray(comp, dtype=np.uint64)
    flat = c.reshape(-1)
    out = np.empty((flat.shape[0], 4))
    for n, word in enumerate(flat):
        word = int(word)
        il = word >> 30
        ss = 0.0
        for i in range(3, -1, -1):
            if i != il:
                mag = word & _MASK9
                neg = (word >> 9) & 1
                word >>= 10
                val = _SQRT1_2 * mag / _MASK9
                out[n, i] = -val if neg else val
                ss += val * val
        out[n, il] = np.sqrt(max(0.0, 1.0 - ss))
    return out.reshape(*c.shape, 4)
