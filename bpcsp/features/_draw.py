"""Pictures of top-down sensing next to bottom-up edges (``bpcsp show``-style)."""

from __future__ import annotations

import cv2
import numpy as np

from ._gray import to_gray

__all__ = ["draw_sensing", "draw_edges"]

#: BGR colours: predicted edge, supported sample, found off the prediction, not found
PREDICTED = (255, 160, 0)
SUPPORTED = (0, 200, 0)
OFF = (0, 200, 255)
MISSED = (0, 0, 255)


def _canvas(gray, roi, scale):
    g = to_gray(gray)
    x0, y0 = 0, 0
    if roi is not None:
        x0, y0 = max(0, int(roi[0])), max(0, int(roi[1]))
        g = g[y0:min(g.shape[0], int(np.ceil(roi[3]))), x0:min(g.shape[1], int(np.ceil(roi[2])))]
    img = cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)
    img = cv2.resize(img, (img.shape[1] * scale, img.shape[0] * scale),
                     interpolation=cv2.INTER_NEAREST)
    return img, np.array([x0, y0], float)


def _px(p, origin, scale):
    """Sub-pixel image point -> integer canvas point (pixel centres at (i + 0.5) * scale)."""
    return tuple(np.round((np.asarray(p) - origin + 0.5) * scale).astype(int))


def draw_sensing(gray, p1, p2, result, *, roi=None, scale: int = 1) -> np.ndarray:
    """The predicted edges and what :func:`sense_edges` measured along them.

    Parameters
    ----------
    gray : ndarray
        The frame (gray or BGR).
    p1, p2 : (M, 2) array_like
        The predicted edges passed to :func:`sense_edges`, pixels.
    result : SensingResult
    roi : (x0, y0, x1, y1), optional
        Crop of the frame to draw.
    scale : int
        Nearest-neighbour magnification of the crop.

    Returns
    -------
    (H, W, 3) uint8 BGR image: predicted edges in blue, each sample's profile as a short
    line across the edge, and its measured point: green where it supports the edge,
    yellow where an edge was found off the prediction, red where none was found.
    """
    img, origin = _canvas(gray, roi, scale)
    for a, b in zip(np.asarray(p1, float), np.asarray(p2, float)):
        cv2.line(img, _px(a, origin, scale), _px(b, origin, scale), PREDICTED, 1, cv2.LINE_AA)
    for i in range(len(result.base)):
        colour = SUPPORTED if result.supported[i] else OFF if result.found[i] else MISSED
        if not result.valid[i]:
            continue
        if result.found[i]:
            cv2.circle(img, _px(result.points[i], origin, scale), max(1, scale // 3), colour,
                       -1, cv2.LINE_AA)
        else:
            base, nrm = result.base[i], result.normal[i]
            cv2.line(img, _px(base - 0.6 * nrm, origin, scale),
                     _px(base + 0.6 * nrm, origin, scale), colour, 1, cv2.LINE_AA)
    return img


def draw_edges(gray, edges, *, roi=None, scale: int = 1, canny=None) -> np.ndarray:
    """Bottom-up oriented edges (:func:`extract_oriented_edges`) over the frame, and the
    raw Canny pixels (``canny``: the binary edge map) in dark red beneath them."""
    img, origin = _canvas(gray, roi, scale)
    if canny is not None:
        c = canny
        if roi is not None:
            c = c[int(origin[1]):int(origin[1]) + img.shape[0] // scale,
                  int(origin[0]):int(origin[0]) + img.shape[1] // scale]
        big = cv2.resize(c, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_NEAREST)
        img[big > 0] = (0.5 * img[big > 0] + 0.5 * np.array([0, 0, 160])).astype(np.uint8)
    for a, b in zip(edges.p1, edges.p2):
        cv2.line(img, _px(a, origin, scale), _px(b, origin, scale), (255, 0, 255), 1,
                 cv2.LINE_AA)
    return img
