"""The wall search on a half-resolution frame (coarse to fine, issue 14 item 1).

The floor lines, heights and runs of :mod:`bpcsp.detectors.wall` are metric (a floor
line is its normal angle and distance from the camera's foot, a run metres along it),
so a hypothesis found on a downscaled frame is a hypothesis of the full frame.  Only
the pixel-unit parameters change with the frame's scale: :func:`scaled_params` lists
them and scales them; :func:`half_camera` is the camera of ``cv2.resize(..., 0.5,
INTER_AREA)`` (the pixel-centre convention: c' = (c + 0.5) / 2 - 0.5; distortion is
a property of normalised coordinates and stays)."""

from __future__ import annotations

from dataclasses import replace

import os

import cv2
import numpy as np

from ..geometry import Camera
from ._wall_params import WallParams

#: WallParams fields in pixels of the frame (or per pixel: ``min_step_ratio`` is an
#: intensity step over a gradient, i.e. px)
PX_FIELDS = ("min_edge_px", "collinear_px", "search_px", "gap_px", "min_run_px",
             "min_separation_px", "refine_search_px", "loss_scale_px", "merge_px",
             "blur_sigma", "min_step_ratio", "min_clipped_px")
#: the nested parameters' pixel fields (``evidence.min_px_per_m`` is px per metre)
NESTED_PX_FIELDS = {
    "order": ("min_px",),
    "crossing": ("step_px", "min_run_px", "min_sep_px", "line_px"),
    "foot": ("min_px", "gap_px", "step_px", "sense_gap_px"),
    "farther": ("step_px", "gap_px"),
    "edge": ("min_px",),
    "faint": ("step_px", "min_px", "cap_px", "row_px", "sample_px"),
    "evidence": ("min_px_per_m",),
    "floor_only": ("side_search_px", "ridge_centre_px", "ridge_near_px",
                   "ridge_far_px"),
    "foot_gamma": ("window_px",),
}


def scaled_params(p: WallParams, s: float, *, candidate_scale: float | None = None) -> WallParams:
    """``p`` for a frame scaled by ``s`` (every pixel-unit parameter times ``s``; the
    candidates' own downscale divided by ``s`` up to 1, so candidates are found at the
    same resolution unless ``candidate_scale`` says otherwise)."""
    kw = {f: getattr(p, f) * s for f in PX_FIELDS}
    for name, fs in NESTED_PX_FIELDS.items():
        sub = getattr(p, name)
        kw[name] = replace(sub, **{f: getattr(sub, f) * s for f in fs})
    kw["candidate_scale"] = min(1.0, p.candidate_scale / s) if candidate_scale is None \
        else candidate_scale
    return replace(p, **kw)


def half_camera(camera: Camera) -> Camera:
    """The camera of the frame ``cv2.resize`` halves (INTER_AREA, sizes rounded down)."""
    k = np.array(camera.K, float)
    k2 = k.copy()
    k2[0, 0] *= 0.5
    k2[0, 1] *= 0.5
    k2[1, 1] *= 0.5
    k2[0, 2] = (k[0, 2] + 0.5) / 2 - 0.5
    k2[1, 2] = (k[1, 2] + 0.5) / 2 - 0.5
    return Camera(k2, camera.width // 2, camera.height // 2, dist=camera.dist,
                  name=camera.name, distortion_model=camera.distortion_model)


def half_image(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return cv2.resize(image[: h // 2 * 2, : w // 2 * 2], (w // 2, h // 2),
                      interpolation=cv2.INTER_AREA)


# --- the search frame and the lift back to full resolution --------------------------
#: (camera, half camera) and (params, scaled params) last built: one per batch's camera
_CACHE: dict = {}


def search_frame(image, camera: Camera, p: WallParams, near=None):
    """(image, camera, params) the hypotheses are searched on: the frame itself, or with
    ``p.search_scale`` 0.5 (and no ``near=``, whose primed search is already narrow)
    the half-resolution frame, its camera and the scaled parameters."""
    if p.search_scale >= 1.0 or near is not None:
        return image, camera, p
    key = (camera.width, camera.height, camera.K.tobytes(), camera.dist.tobytes(),
           camera.distortion_model, id(p))
    hit = _CACHE.get("k")
    if hit is None or hit[0] != key or hit[1] is not p:
        _CACHE["k"] = hit = (key, p, half_camera(camera),
                             scaled_params(replace(p, search_scale=1.0), 0.5))
    return half_image(np.asarray(image)), hit[2], hit[3]


#: the half frame's wall is taken only when every hypothesis it ranked is seen within this
#: of square (degrees): looked along, a wall's foot and baseboard lines are a few pixels
#: apart at full resolution and merge when halved (on the wide lens at 85°, the end
#: wall 4.5-5 m away outranked the main wall's merged lines, or the full frame's ridge
#: search missed the halved line's foot)
MAX_OBLIQUE_DEG = 70.0
#: the safety nets above and the full frame's search where the half binds no wall (a
#: blurred or faint foot lost in the halving); False: the half frame's answer stands
#: (faster, less accurate: docs/performance.md, eighth round)
FALLBACK = True


def search_frames(image, camera: Camera, p: WallParams, near=None):
    """The frames :func:`detect_wall` searches in turn until one binds a wall it takes:
    the half frame (:func:`search_frame`), then the frame itself; or only the frame."""
    first = search_frame(image, camera, p, near)
    yield first
    if first[1] is not camera and FALLBACK:
        yield image, camera, p


def _strip_rows(view, best, p: WallParams, rows):
    """Image rows (y0, y1) the refinement of ``best`` reads: its foot's and (with one)
    its top's image over the run, plus the ridge search's reach, the blur's and a
    margin, within the band's rows ``rows``."""
    from ._wall_view import _line_points
    b, t = best["bottom"], best["top"]
    ss = np.linspace(min(b["s0"], b["s1"]), max(b["s0"], b["s1"]), 17)
    hs = [0.0] + ([t["h"]] if t is not None else [])
    vs = [view.project(_line_points(view, best["phi"], best["rho"], ss, h))[:, 1] for h in hs]
    v = np.concatenate(vs)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return rows
    m = 4 * p.search_px + 3 * p.blur_sigma + 12
    y0 = max(rows[0], int(np.floor(v.min() - m)))
    y1 = min(rows[1], int(np.ceil(v.max() + m)) + 1)
    return (y0, y1) if y1 - y0 >= 8 else rows


def _strip_gray(image, half, channel, y0: int, y1: int, p: WallParams):
    """The full frame's intensity channel the half frame's search sensed, as a frame
    whose rows y0:y1 are filled: its gray level, or the chroma channel ``channel = (k,
    half rows)`` of :func:`._colour_boundary.chroma_channels` with the chroma axis and
    centre of the half frame's band (INTER_AREA keeps the band's mean colours)."""
    from ..features import to_gray
    if channel is None:
        return to_gray(image)
    from . import _colour_boundary as _colour
    from . import _colour_kernels as _ck
    k, (r0, r1) = channel
    img = _colour._bgr8(image)
    st = _colour.chroma_split(_colour._bgr8(half), r0, r1)
    gray = cv2.cvtColor(np.ascontiguousarray(img[..., :3]), cv2.COLOR_BGR2GRAY)
    out = [gray.copy(), gray.copy()]
    axis, centre = st["axis"], st["centre"]
    _ck.chroma_pair(img[y0:y1], gray[y0:y1], float(centre[0]), float(centre[1]),
                    float(axis[0]), float(axis[1]), float(p.colour_gain), out[0][y0:y1],
                    out[1][y0:y1])
    return out[k]


def lift(out, image, half, camera: Camera, camera_in_base, p: WallParams):
    """The search's output on the half frame, ``out = (view, band, thr, cands,
    scored)``, for the full frame's refinement: the full camera's view, the full
    frame's band on the rows the best hypothesis (or the foot bound below it) is seen
    in, and that band's support threshold.  The hypotheses are metric and pass
    unchanged; a faint foot's own threshold keeps its ratio to the frame's.  None when
    the half frame's answer is not taken (a hypothesis seen more than
    ``MAX_OBLIQUE_DEG`` off square, or its foot without 10 ridge points on the full
    frame): the caller searches the frame itself.""" 
    from ._wall_view import _Band, _View, _band_rows_cached
    from . import _wall_order as _ord
    from ._wall_boundary import _ridge_points
    view_s, band_s, thr_s, cands, scored = out
    if FALLBACK and any(_ord.oblique_deg(view_s, c) > MAX_OBLIQUE_DEG for c in scored):
        return None
    view = _View(camera, camera_in_base)
    rows, cached = _band_rows_cached(view, camera_in_base, p)
    foot = getattr(band_s, "edge_foot", None)
    best = foot if foot is not None else scored[0]
    y0, y1 = _strip_rows(view, best, p, rows)
    band = _Band(_strip_gray(image, half, getattr(band_s, "channel", None), y0, y1, p),
                 y0, y1, p.blur_sigma)
    thr = max(p.min_gradient, p.noise_factor * band.noise)
    band.rows_cached = cached          # (the full frame's band rows, as queried here)
    for a in ("rejected", "foot"):
        if hasattr(band_s, a):
            setattr(band, a, getattr(band_s, a))
    if foot is not None and "thr" in foot:
        foot = dict(foot, thr=foot["thr"] * thr / max(thr_s, 1e-9))
    band.edge_foot = foot
    # the refinement's first round must find the foot on the full frame
    b = best["bottom"]
    s0, s1 = sorted((b["s0"], b["s1"]))
    pts = _ridge_points(view, band, foot.get("thr", thr) if foot is not None else thr,
                        best["phi"], best["rho"], 0.0, s0, s1, b["sign"], p, p.search_px,
                        floor_most=True, floor_half=2 * p.search_px, spacing=2.0, step=0.5)
    if FALLBACK and len(pts) < 10:
        return None
    return view, band, thr, cands, scored


def default_params() -> WallParams:
    """``WallParams()``, with ``search_scale`` from the environment variable
    ``BPCSP_WALL_SEARCH_SCALE`` when it is set (0.5 or 1; an experiment's switch for
    whole runs such as ``detect --batch``, whose workers inherit it)."""
    v = os.environ.get("BPCSP_WALL_SEARCH_SCALE")
    if not v:
        return WallParams()
    from ..errors import InputError
    try:
        return WallParams(search_scale=float(v))
    except (ValueError, InputError):
        raise InputError(f"expected 0.5 or 1, got {v!r}",
                         field="BPCSP_WALL_SEARCH_SCALE") from None
