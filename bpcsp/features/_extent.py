"""Where an outline's edges end: a plate's at its corners, a leg's or a casing's beyond.

A rectangle fitted on a wall can be made of the edges of longer things: a table leg and
its shadow, a door casing, a box's side.  A plate's own edges stop at its corners.  For
each edge of a fitted outline the gradient is measured (top-down, :func:`sense_edges`)
on its two extensions past the corners, ``extension`` of the edge's length long and
starting ``gap_px`` beyond the corner; an edge *continues* when one of them is supported
on at least ``min_support`` of its samples.  Issue 16 ("tell a plate from a
rectangle").
"""

from __future__ import annotations

import numpy as np

from ._sensing import FrameGradient, sense_edges

__all__ = ["edge_extensions"]


def edge_extensions(gray, corners_px, *, extension: float = 0.5, gap_px: float = 1.5,
                    min_visible: float = 0.5, grad: FrameGradient | None = None
                    ) -> np.ndarray:
    """(N, E) supported fraction of the better-supported extension of each outline edge.

    Parameters
    ----------
    gray : ndarray
        The frame (only read when ``grad`` is not given).
    corners_px : (N, E, 2) or (E, 2) array_like
        Closed outlines, corner i to corner i + 1 (the last to the first).
    extension : float
        Length of each extension, as a fraction of its edge (0.5).
    gap_px : float
        The extensions start this far past the corners (1.5 px: off the corner's blur).
    min_visible : float
        An extension with less than this fraction of its samples inside the image
        counts as unsupported (0.5): one or two samples at the border say nothing.
    grad : FrameGradient, optional
        The frame's gradient, if already computed.

    The outline is taken as a closed polygon in corner order (a model's rectangle, as
    ``Detection.corners_px`` gives it).
    """
    c = np.asarray(corners_px, float)
    if c.ndim == 2:
        c = c[None]
    n, e = c.shape[:2]
    if n == 0:
        return np.zeros((0, e))
    a = c
    b = np.roll(c, -1, axis=1)
    d = b - a
    length = np.linalg.norm(d, axis=2, keepdims=True)
    u = d / np.maximum(length, 1e-9)
    ext = extension * length
    p1 = np.stack([b + gap_px * u, a - gap_px * u], 2)               # (N, E, 2, 2)
    p2 = np.stack([b + (gap_px + ext) * u, a - (gap_px + ext) * u], 2)
    ok = np.all(np.isfinite(p1), -1) & np.all(np.isfinite(p2), -1) & (length >= 4.0)
    if not ok.any():
        return np.zeros((n, e))
    okf = ok.reshape(-1)
    p1 = p1.reshape(-1, 2)
    p2 = p2.reshape(-1, 2)
    if grad is None:
        pts = np.concatenate([p1[okf], p2[okf]])         # the region of the valid ones
        lo, hi = pts.min(0) - 8.0, pts.max(0) + 8.0
        grad = FrameGradient.from_gray(gray, roi=(lo[0], lo[1], hi[0], hi[1]))
    res = sense_edges(grad, p1[okf], p2[okf], polarity=0)
    # an extension mostly outside the image says nothing
    valid = np.asarray(res.n_valid) >= np.maximum(1.0, min_visible * np.asarray(res.n_samples))
    sup = np.zeros(len(okf))
    sup[okf] = np.where(valid, np.asarray(res.support, float), 0.0)
    return sup.reshape(n, e, 2).max(2)
