"""A floor–wall boundary seen in colour where the luminance does not show it (issue 13.2).

A wall and its floor differ in *reflectance spectrum*, not necessarily in luminance: a
beige floor under a gray wall, a white-painted baseboard on a light oak floor, can
give the same gray level on both sides of the foot (0.5–2 gray levels on the
synthesized ``wall-nobase`` / ``wall-samecolour`` / ``wall-darkwall`` frames whose
wall was not found) while the blue and red channels differ by 10–25 levels there.
The detector senses one intensity channel (:class:`bpcsp.detectors._wall_view._Band`); this
module gives it the channels in which such a boundary has contrast, built from the
frame itself (no colour is assumed for the floor or the wall):

* the **chroma plane** of each pixel: (R − Y, B − Y) with Y the gray level, in gray
  levels (a shadow scales all three channels and moves a pixel along its luminance,
  roughly not across this plane);
* its **principal axis** over the floor band's pixels (every 4th row and column): in a
  frame that shows the floor and a wall of another colour the band's pixels form two
  clusters along the difference of their chroma, which this axis follows, and the
  wall's cluster fills the top of the band (:func:`chroma_split`); over a floor of one
  colour, or a card lying on it, they do not, and nothing is added;
* two channels ``Y + c`` and ``Y − c`` (c the projection on that axis, centred on the
  band's median, clipped to 0..255): whatever the signs of a boundary's luminance and
  chroma steps, in one of the two they add (|ΔY| + |Δc|), and the luminance's own
  texture (plank seams, a card's edge, the grain the occlusion evidence reads) is
  kept in both.

The detector runs its whole search (candidates, evidence, order, refinement) on these
channels only when the gray frame binds no wall or a boundary-only one (whose line may
be a baseboard's top seen in gray; :func:`bpcsp.detectors.wall.detect_wall` with
``WallParams.colour_retry``), so frames whose wall is seen in gray with its baseboard
top are unchanged and pay nothing; a boundary-only wall pays the retry (about twice
the gray search).
"""

from __future__ import annotations

import numpy as np

__all__ = ["chroma_channels", "chroma_planes", "chroma_split"]


def _planes(sub: np.ndarray):
    """(Y, R − Y, B − Y) float32 of an 8-bit BGR image."""
    import cv2
    sub = np.ascontiguousarray(sub[..., :3])
    f = sub.astype(np.float32)
    y = cv2.cvtColor(sub, cv2.COLOR_BGR2GRAY).astype(np.float32)
    return y, f[..., 2] - y, f[..., 0] - y


def _bgr8(image) -> np.ndarray:
    """An 8-bit view of a colour frame, scaled as :func:`bpcsp.features.to_gray` scales
    its gray (16-bit by 1/257, float as 0..1): the retry then reads a 16-bit or float
    frame as it reads the 8-bit one."""
    img = np.asarray(image)
    if img.dtype == np.uint16:
        return (img.astype(np.float32) / 257.0 + 0.5).astype(np.uint8)
    if np.issubdtype(img.dtype, np.floating):
        return (np.clip(np.nan_to_num(img, nan=0.0), 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    return img


def chroma_planes(image):
    """(Y, R − Y, B − Y) float32 of a BGR frame (8-bit; 16-bit and float scaled as
    :func:`bpcsp.features.to_gray` scales them), or None for a gray frame."""
    img = _bgr8(image)
    if img.ndim != 3 or img.shape[2] < 3 or img.dtype != np.uint8:
        return None
    return _planes(img)


def chroma_split(image: np.ndarray, y0: int, y1: int):
    """How the band rows y0:y1 of a BGR frame (8-bit; 16-bit and float scaled to it)
    split in colour, or None for a gray frame or a band under 16 samples.

    Every 4th pixel's chroma (R − Y, B − Y) is projected on its principal axis and split
    in two by Otsu's threshold; returns a dict with ``axis`` (2,), ``centre`` (2,) (the
    median chroma), ``eta`` (the between-class share of the variance: 2/π ≈ 0.64 for
    one normal cluster, near 1 for two distinct colours) and ``layered`` (the class
    share of the band's top quarter of rows minus that of its bottom quarter, in
    [-1, 1]: a surface standing behind the floor fills the top of the band and the
    floor its bottom, whatever the view; a card or a rug lying on the floor is inside
    the floor's class at both)."""
    img = _bgr8(image)
    if img.ndim != 3 or img.shape[2] < 3 or img.dtype != np.uint8 or y1 - y0 < 16:
        return None
    _, cr, cb = _planes(img[y0:y1:4, ::4])
    a = np.stack([cr.ravel(), cb.ravel()], 1).astype(np.float64)
    if len(a) < 16:
        return None
    centre = np.median(a, 0)
    d = a - centre
    w, v = np.linalg.eigh(d.T @ d / len(d))
    axis = v[:, int(np.argmax(w))]
    proj = d @ axis
    srt = np.sort(proj)
    n = len(srt)
    cs = np.cumsum(srt)
    k = np.arange(1, n)
    m0 = cs[:-1] / k
    m1 = (cs[-1] - cs[:-1]) / (n - k)
    sb = (k / n) * (1 - k / n) * (m0 - m1) ** 2
    var = float(np.var(proj))
    j = int(np.argmax(sb))
    eta = float(sb[j] / var) if var > 0 else 0.0
    hi = (proj > srt[j]).reshape(cr.shape)
    q = max(1, hi.shape[0] // 4)
    layered = float(hi[:q].mean() - hi[-q:].mean())
    return dict(axis=axis, centre=centre, eta=eta, layered=layered)


def chroma_channels(image: np.ndarray, y0: int, y1: int, gain: float = 1.0,
                    min_eta: float = 0.8, min_layered: float = 0.25):
    """The two 8-bit frames ``Y ± gain * c`` (full size; rows outside y0:y1 are the gray
    frame) for the band rows y0:y1 of a BGR frame, or [] unless the band shows two
    colours (:func:`chroma_split`'s ``eta >= min_eta``) one above the other
    (``|layered| >= min_layered``): over a floor of one colour, or a card of another
    colour lying on it, the channels would add the floor's own chroma noise and the
    card's edge, not a wall."""
    import cv2
    image = _bgr8(image)
    st = chroma_split(image, y0, y1)
    if st is None or st["eta"] < min_eta or abs(st["layered"]) < min_layered:
        return []
    axis, centre = st["axis"], st["centre"]
    gray = cv2.cvtColor(np.ascontiguousarray(image[..., :3]), cv2.COLOR_BGR2GRAY)
    from . import _colour_kernels as _ck
    if _ck.USE_KERNEL:
        # the channels below in one compiled pass (the same values)
        out = [gray.copy(), gray.copy()]
        _ck.chroma_pair(image[y0:y1], gray[y0:y1], float(centre[0]), float(centre[1]),
                        float(axis[0]), float(axis[1]), float(gain), out[0][y0:y1],
                        out[1][y0:y1])
        return out
    # float64 throughout, explicitly (NumPy 2's promotion; 1.x would keep float32
    # with a float64 scalar, and the kernel computes in float64)
    y, cr, cb = (x.astype(np.float64) for x in _planes(image[y0:y1]))
    c = gain * ((cr - float(centre[0])) * float(axis[0])
                + (cb - float(centre[1])) * float(axis[1]))
    out = []
    for sign in (1.0, -1.0):
        ch = gray.copy()
        ch[y0:y1] = np.clip(np.rint(y + sign * c), 0, 255).astype(np.uint8)
        out.append(ch)
    return out
