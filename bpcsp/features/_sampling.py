"""Bilinear sampling of an image (one or several channels) at arbitrary sub-pixel points."""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["sample_image"]

_COLS = 4096          # cv2.remap wants maps of fewer than 32767 columns


def sample_image(img: np.ndarray, xy, *, offset=(0.0, 0.0), replicate: bool = False
                 ) -> np.ndarray:
    """Bilinear samples of ``img`` at pixels ``xy`` ``(..., 2)`` in one ``cv2.remap``.

    Parameters
    ----------
    img : (H, W) or (H, W, C) ndarray
        uint8, int16, float32 (the types cv2.remap interpolates); several channels are
        sampled at once (e.g. the gradient's x and y parts and the intensity).
    xy : (..., 2) array_like
        Pixel coordinates (x right, y down) in the coordinates of the full image of
        which ``img`` is a crop whose top-left pixel is ``offset``.
    replicate : bool
        Outside the image: the nearest border pixel (True) or 0 (False).

    Returns
    -------
    (...) or (..., C) ndarray of float32
        Interpolated on OpenCV's 1/32 px grid.
    """
    q = np.asarray(xy, np.float32)
    shape = q.shape[:-1]
    flat = q.reshape(-1, 2)
    if offset[0] or offset[1]:
        flat = flat - np.asarray(offset, np.float32)
    n = len(flat)
    nch = 1 if img.ndim == 2 else img.shape[2]
    if n == 0:
        return np.zeros(shape + ((nch,) if img.ndim == 3 else ()), np.float32)
    rows = -(-n // _COLS) if n > _COLS else 1
    cols = _COLS if n > _COLS else n
    if rows * cols != n:
        m = np.full((rows * cols, 2), -1e4, np.float32)
        m[:n] = flat
    else:
        m = np.ascontiguousarray(flat)
    border = cv2.BORDER_REPLICATE if replicate else cv2.BORDER_CONSTANT
    out = cv2.remap(img, m.reshape(rows, cols, 2), None, cv2.INTER_LINEAR,
                    borderMode=border, borderValue=0)
    out = out.reshape(rows * cols, nch)[:n]
    out = out.astype(np.float32, copy=False)
    return out.reshape(shape + ((nch,) if img.ndim == 3 else ()))
