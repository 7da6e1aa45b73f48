"""A fast decoder for the plain PNGs a renderer or a camera driver writes.

``cv2.imdecode`` of a 640x480 RGB PNG costs about 8 ms, and 5-6 of them are zlib's
inflate: a noisy frame barely compresses (430 kB for 920 kB of pixels).  libdeflate's
inflate (the ``deflate`` package) does the same in 2 ms, into a buffer of exactly the
size the header gives (a stream that inflates to more is refused, not allocated); the
PNG row filters are then undone with one numpy call per filter kind (an RGB frame read
to gray or in colour: the filters and the gray, or the BGR order, in one compiled pass,
:mod:`._png_kernels`).  The
result is the same array, bit for bit, as ``cv2.imdecode(..., IMREAD_UNCHANGED)`` (BGR channel order) -- PNG is lossless,
there is nothing to round -- and :func:`decode_png` returns ``None`` for everything
outside the plain case (other bit depths, palettes, alpha, interlacing, the Average and
Paeth row filters, ancillary chunks that may change the pixels, a bad CRC or a
truncated stream), where the caller decodes with OpenCV as before.

Plain case: 8-bit gray or RGB, not interlaced, row filters None / Sub / Up only (what
libpng's writer chooses for noisy frames: every protocol, room and wall frame of
``bpcsp synth`` uses Sub on every row), chunks IHDR, IDAT, IEND and text / time /
physical-size chunks only.
"""

from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np

try:                                    # libdeflate: 2.5x zlib's inflate on noisy frames
    from deflate import crc32 as _crc32
    from deflate import zlib_decompress as _libdeflate
except ImportError:                     # pragma: no cover - zlib's is correct, only slower
    _libdeflate = None
    _crc32 = zlib.crc32

__all__ = ["decode_png", "PNG_SIGNATURE", "FAST_INFLATE"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Whether libdeflate's inflate is used (else zlib's).
FAST_INFLATE = _libdeflate is not None
#: RGB read to gray (or to BGR): the row filters and the gray (the channel order) in one
#: compiled pass (:mod:`._png_kernels`, the same pixels); False: numpy's unfilter, then
#: cv2.cvtColor (the reversed-channel copy)
USE_KERNEL = True
#: Ancillary chunks that cannot change what OpenCV decodes.
_HARMLESS = frozenset((b"tEXt", b"zTXt", b"iTXt", b"tIME", b"pHYs"))
_CHANNELS = {0: 1, 2: 3}                # colour type -> channels (gray, RGB)


def _chunks(data: bytes):
    """(type, payload) of each chunk up to IEND; None on a cut file or a bad CRC."""
    i, n = 8, len(data)
    out = []
    while i + 12 <= n:
        length, kind = struct.unpack(">I4s", data[i:i + 8])
        end = i + 8 + length
        if end + 4 > n:
            return None
        payload = data[i + 8:end]
        crc = struct.unpack(">I", data[end:end + 4])[0]
        if _crc32(payload, _crc32(kind)) != crc:
            return None
        out.append((kind, payload))
        if kind == b"IEND":
            return out
        i = end + 4
    return None


def _inflate(stream: bytes, size: int) -> bytes:
    """The zlib ``stream`` inflated to at most ``size`` bytes (raises when corrupt or
    longer with libdeflate; zlib stops at ``size + 1``)."""
    if _libdeflate is not None:
        return _libdeflate(stream, size)
    return zlib.decompressobj().decompress(stream, size + 1)


def _unfilter(raw: np.ndarray, h: int, w: int, ch: int) -> np.ndarray | None:
    """Undo the row filters of ``raw`` ((h, 1 + w*ch) uint8); None with Average/Paeth."""
    kinds = raw[:, 0]
    if kinds.max(initial=0) > 2:
        return None
    px = raw[:, 1:].reshape(h, w, ch)
    sub = kinds == 1
    if sub.all():
        out = np.cumsum(px, axis=1, dtype=np.uint8)      # Sub: running sum along the row
    else:
        out = px.copy()
        if sub.any():
            out[sub] = np.cumsum(px[sub], axis=1, dtype=np.uint8)
    up = np.flatnonzero(kinds == 2)
    if len(up):
        # Up: the row above plus this one; a run of Up rows is a running sum down the
        # columns from the row before the run (zeros above the first row)
        breaks = np.flatnonzero(np.diff(up) > 1)
        starts = np.r_[up[0], up[breaks + 1]]
        ends = np.r_[up[breaks], up[-1]] + 1
        for a, b in zip(starts.tolist(), ends.tolist()):
            a0 = max(a - 1, 0)
            out[a0:b] = np.cumsum(out[a0:b], axis=0, dtype=np.uint8)
    return out


def decode_png(data: bytes, *, gray: bool = False) -> np.ndarray | None:
    """The pixels of a plain PNG (see the module notes), or None to decode otherwise.

    Returns what ``cv2.imdecode(data, cv2.IMREAD_UNCHANGED)`` returns (H x W gray or
    H x W x 3 BGR uint8); with ``gray`` an RGB file is returned as
    ``cv2.cvtColor(bgr, COLOR_BGR2GRAY)`` of that, bit for bit.
    """
    if data[:8] != PNG_SIGNATURE:
        return None
    chunks = _chunks(data)
    if not chunks or chunks[0][0] != b"IHDR" or len(chunks[0][1]) != 13:
        return None
    w, h, depth, ctype, comp, filt, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
    ch = _CHANNELS.get(ctype)
    if depth != 8 or ch is None or comp or filt or interlace or not w or not h:
        return None
    idat = []
    for kind, payload in chunks[1:]:
        if kind == b"IDAT":
            idat.append(payload)
        elif kind != b"IEND" and kind not in _HARMLESS:
            return None
    row = 1 + w * ch
    size = h * row
    try:
        raw = _inflate(b"".join(idat), size)
    except Exception:                    # noqa: BLE001 - a corrupt stream: OpenCV's message
        return None
    if len(raw) != size:
        return None
    rows = np.frombuffer(raw, np.uint8).reshape(h, row)
    if gray and ch == 3 and USE_KERNEL:
        # the row filters and the gray in one compiled pass (cv2's gray, bit for bit)
        from ._png_kernels import unfilter_gray
        return unfilter_gray(rows, h, w)
    if ch == 3 and not gray and USE_KERNEL:
        # the row filters and the channel order in one compiled pass (the same pixels)
        from ._png_kernels import unfilter_bgr
        return unfilter_bgr(rows, h, w)
    out = _unfilter(rows, h, w, ch)
    if out is None:
        return None
    if ch == 1:
        return out.reshape(h, w)
    if gray:
        return cv2.cvtColor(out, cv2.COLOR_RGB2GRAY)
    return np.ascontiguousarray(out[:, :, ::-1])
