"""A cover of another colour than its wall: its outline in chroma (issue 16, items 4-5;
docs/plate_checks.md, "Plates6").

An ivory cover on a gray wall (``room-furniture``) differs from the wall by 0-4 gray
levels -- under the frame's noise no edge of its outline is measured in gray
(``edge_z`` at most 2.5 at its true pose), and nothing on the bound line is tried --
while its blue-minus-luminance differs by 10-12 levels (the wall's spread 2.7).  The
detector builds such channels for the wall's foot (:mod:`._colour_boundary`); here the
line's faint-cover sensor (:func:`._line_faint.sense_faint`) is given one for the
*outline* only:

* the **chroma distance** of each pixel of the line's region from the region's median
  chroma (the wall's, which fills most of it): ``|(R - Y, B - Y) - median|`` in gray
  levels.  A cover of any hue steps up from 0 at its outline, whatever the sign of
  its hue difference; a shadow (which scales R, G, B alike) moves a pixel along its
  luminance and hardly changes it.
* the **sockets stay in gray**: the faint sensor's inner-feature test (every socket
  seen, or both openings at the model's extent in the face's profile) reads the gray
  gradient and the gray frame, as everywhere; a blank, decora or coloured box face
  has no sockets and fails it, a data jack is rejected afterwards by the plate check's
  pitch test (``Detector._verify``), as every fit.

It runs only when the frame is colour, the line's gray sensors (top-down, the pair,
the faint sensor in gray) accepted nothing, and not edge on: one gradient of one
extra channel over the line's region, not a second search
(:func:`._line_partial.sense_line_partial`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["chroma_distance"]


def chroma_distance(frame, roi, pad: int = 0) -> "np.ndarray | None":
    """The chroma distance (float32, gray levels scaled to 0..1 as a float gray frame;
    zero outside ``roi`` grown by ``pad`` pixels) of a BGR ``frame`` (8-bit; 16-bit and
    float scaled as :func:`bpcsp.features.to_gray` scales them) over ``roi`` (x0, y0, x1,
    y1) from the region's median chroma, or None for a gray frame, a frame whose colour
    cannot be read, or a region under 16 pixels.  ``pad``: the margin the gradient of it
    reads (:meth:`bpcsp.features.FrameGradient.from_gray` pads its roi for the blur and
    takes the noise over the padded region: zeros there would pull the noise down and put
    a step on the roi's border)."""
    from ._colour_boundary import chroma_planes

    img = np.asarray(frame)
    if img.ndim != 3 or img.shape[2] < 3:
        return None
    h, w = img.shape[:2]
    x0, y0 = max(0, int(np.floor(roi[0]))), max(0, int(np.floor(roi[1])))
    x1, y1 = min(w, int(np.ceil(roi[2]))), min(h, int(np.ceil(roi[3])))
    if (x1 - x0) * (y1 - y0) < 16 or x1 <= x0 or y1 <= y0:
        return None
    pad = max(0, int(pad))
    X0, Y0, X1, Y1 = max(0, x0 - pad), max(0, y0 - pad), min(w, x1 + pad), min(h, y1 + pad)
    planes = chroma_planes(img[Y0:Y1, X0:X1])
    if planes is None:
        return None
    _, cr, cb = planes
    inner = (slice(y0 - Y0, y1 - Y0, 2), slice(x0 - X0, x1 - X0, 2))
    r0 = float(np.median(cr[inner]))
    b0 = float(np.median(cb[inner]))
    out = np.zeros((h, w), np.float32)
    out[Y0:Y1, X0:X1] = np.minimum(np.hypot(cr - r0, cb - b0), 255.0) / 255.0
    return out
