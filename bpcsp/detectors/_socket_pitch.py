"""How far apart the openings are: a duplex cover's pitch, not a data jack's (issue 16.4).

A data-jack plate is a duplex cover's size (2.75 x 4.5 in against 3 x 4.75), lies at
its height and has two dark openings one above the other: small and seen obliquely,
its keystone openings pass for foreshortened sockets (docs/plate_checks.md).  What
foreshortening does not change is the *vertical* geometry: a plate on a wall turns
about the vertical, so along its vertical centre line the openings keep their true
extent.  A duplex cover's receptacle faces (the model's inner features: 1.15 in
between the flats, centres 1.56 in apart) are dark from 0.2 to 1.36 in either side of
the centre; a data jack's 0.78 in openings, centres 1.1 in apart, from 0.16 to 0.94
in: the same pattern scaled by 0.7.

:func:`socket_pitch` samples the image along the fitted face's vertical centre line
(averaged over ``columns`` offsets of a fraction of the socket's width), and matches
it against the model's darker openings scaled about the plate's centre by ``s``
(0.55-1.25) and shifted by up to ``max_shift_m`` (the fit is 3-12 mm off): the best
Pearson correlation of the darkness with the openings' indicator, smoothed to the
pixel.  It needs no other plate's model: the scale at which the model's own openings
best explain the image says whether they are the model's.

``pitch_reasons`` rejects a fit whose best scale is at most ``max_reject_scale``
(0.825) with a correlation of at least ``min_correlation`` (0.7), at least
``min_margin`` (0.2) above the best at the model's own scale (``model_scales``), both
openings dark (``min_pair_ratio`` 0.5 of each other's contrast: tape over one socket
leaves it undetermined) and the face *bright* where the model's opening would go on
beyond the scaled one (``min_beyond`` 0.5 of the openings' contrast: tape over the
plate's top half is bright there too, a cover whose sockets are dark on is not).
Measured at the renderer's true poses on the 96 rooms (seed 3): 31 of 40 data jacks
rejected, 0 of 64 covers (seen edge on, 85 degrees, not applied: 29 of 72 jacks and
0 of 116 covers on 228 room images, but no fit changed); at the fits of six room sets (372 images) the
four data jacks reported as outlets rejected and no true positive.  The protocol's
``challenge`` cover (white, its slots, not a dark receptacle face, show) correlates
0.47-0.57 at scale 0.55: below the bar, but the bar is what separates them -- a
renderer (or a room) whose covers show slots only is where this test is weakest.

:func:`pitch_confirms` is the converse: a fit the verifier rejects (no socket's sides
seen) passes when the model's openings at their own extent explain the profile
(correlation 0.7, both dark by 4 gray levels): faint sockets of a green cover at 1.5-
2.25 m.  No decoy plate at its true pose passes it (141 on 228 room images).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..features import to_gray
from ._pitch_templates import centred_templates
from ._plate_ends import _bilinear
from ._plate_view import normal_view_angle

__all__ = ["SocketPitchParams", "socket_pitch", "pitch_reasons", "pitch_confirms",
           "pitch_confirms_visible", "confirming_columns", "margins_dark"]


@dataclass(frozen=True)
class SocketPitchParams:
    """Parameters of :func:`socket_pitch` (see the module docstring)."""

    max_view_deg: float = 75.0
    scales: tuple = tuple(np.round(np.arange(0.55, 1.251, 0.05), 3))
    max_shift_m: float = 0.012
    shift_step_m: float = 0.001
    step_m: float = 0.0005
    columns: tuple = (-0.2, 0.0, 0.2)
    window: float = 1.45
    max_reject_scale: float = 0.825
    min_correlation: float = 0.7
    min_pair_ratio: float = 0.5
    min_margin: float = 0.2
    min_beyond: float = 0.5
    model_scales: tuple = (0.9, 1.15)
    confirm_scales: tuple = (0.9, 1.15)
    min_confirm_correlation: float = 0.7
    min_confirm_contrast: float = 4.0


def _openings(model):
    """The model's darker openings as (centre z, half height) in metres on the face,
    and their width (m); None when it declares fewer than two."""
    feats = [f for f in model.inner_features if f.polarity < 0 and f.kind != "segment"]
    if len(feats) < 2:
        return None
    return ([(float(f.centre[1]), 0.5 * float(f.size[1])) for f in feats],
            max(float(f.size[0]) for f in feats))


def _face_profile(gray, camera, camera_in_base, pose, z, columns, width):
    """(profile (Z,), image points (C * Z, 2)) of the frame on the plate's face at
    ``pose``: the heights ``z`` (m, along its up axis) on each of ``columns`` (fractions
    of ``width`` across it), sampled bilinearly and averaged over the columns; None
    where a point falls off the frame."""
    R = pose.rotation.as_matrix()
    x0 = np.asarray(pose.xyz, float)
    pts = (x0[None, None] + np.asarray(z)[None, :, None] * R[:, 2][None, None]
           + (np.asarray(columns)[:, None, None] * width) * R[:, 1][None, None])
    uv = np.asarray(camera.project_points(camera_in_base.inverse().apply(
        pts.reshape(-1, 3))), float)
    g = to_gray(gray)          # sampled as it is: the same values as a float copy
    h, w = g.shape
    if not np.all(np.isfinite(uv)) or uv[:, 0].min() < 0 or uv[:, 0].max() > w - 1 or \
            uv[:, 1].min() < 0 or uv[:, 1].max() > h - 1:
        return None
    return _bilinear(g, uv[:, 0], uv[:, 1]).reshape(len(columns), len(z)).mean(0), uv


def socket_pitch(gray, model, camera, camera_in_base, pose, params=None):
    """(scale, shift_m, correlation, pair ratio) of the model's openings best
    explaining the darkness on the face's vertical centre line at ``pose``; None
    where undetermined (no openings declared, seen edge on, out of the image)."""
    q = params or SocketPitchParams()
    ops = _openings(model)
    if ops is None:
        return None
    boxes, width = ops
    if normal_view_angle(camera_in_base, pose) > q.max_view_deg:
        return None
    reach = max(abs(c) + h for c, h in boxes) * q.window
    z = np.arange(-reach, reach + 1e-9, q.step_m)
    sampled = _face_profile(gray, camera, camera_in_base, pose, z, q.columns, width)
    if sampled is None:
        return None
    prof, uv = sampled
    dark = -(prof - prof.mean())
    # the pixel's size along the line (m): the template is smoothed to it
    vpx = float(np.median(np.abs(np.diff(uv.reshape(len(q.columns), len(z), 2)[1, :, 1]))))
    px_m = q.step_m / max(vpx, 1e-9)
    shifts = np.arange(-q.max_shift_m, q.max_shift_m + 1e-9, q.shift_step_m)
    k = max(int(round(0.5 * px_m / q.step_m)), 1)
    kern = np.exp(-0.5 * (np.arange(-3 * k, 3 * k + 1) / k) ** 2)
    kern /= kern.sum()
    if len(kern) >= len(z):
        return None          # the openings span a pixel or two: not measurable
    inner = np.abs(z) <= reach / q.window
    # every (scale, shift) template at once: the openings' indicator on z, smoothed to
    # the pixel (np.convolve "same", zero beyond the ends), Pearson-correlated with the
    # darkness inside the window; the first best in scale-major order wins, as a loop
    sc = np.asarray(q.scales, float)
    cs = np.array([c for c, _ in boxes])
    hs = np.array([hh for _, hh in boxes])
    # (the frame-independent templates, built once per inputs: ._pitch_templates)
    a, aa = centred_templates(z, shifts, sc, cs, hs, kern, inner)
    b = dark[inner]
    den = np.sqrt(aa * (b @ b))
    num = a @ b
    rs = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    i = int(np.argmax(rs))
    s, d, r = float(sc[i // len(shifts)]), float(shifts[i % len(shifts)]), float(rs[i])
    in_model = (sc >= q.model_scales[0]) & (sc <= q.model_scales[1])
    r_model = float(rs.reshape(len(sc), len(shifts))[in_model].max()) if in_model.any() \
        else -np.inf
    con, band = [], []
    for c, hh in boxes:
        m = np.abs(z - d - s * c) <= s * hh * 0.7
        con.append(float(np.mean(dark[m])) if np.any(m) else 0.0)
        # where the model's opening goes on beyond the scaled one (outward from the
        # centre): a socket's is dark there, a smaller opening's face is not
        lo, hi = s * (abs(c) + hh) + q.step_m * 2, abs(c) + hh
        zz = np.sign(c) * (z - d)
        mb = (zz >= lo) & (zz <= hi)
        band.append(float(np.mean(dark[mb])) if hi > lo and np.any(mb) else np.nan)
    out_m = inner & ~np.any([np.abs(z - d - s * c) <= s * hh * 1.2 for c, hh in boxes], 0)
    base = float(np.mean(dark[out_m])) if np.any(out_m) else 0.0
    top = max(max(con) - base, 1e-6)
    # each opening darker than the model's opening beyond it, as a fraction of the
    # openings' contrast (tape over the plate's top half: the band is tape too)
    beyond = float(np.nanmin([(c - b) / top for c, b in zip(con, band)])) \
        if not np.all(np.isnan(band)) else 0.0
    con = [c - base for c in con]
    ratio = min(con) / max(max(con), 1e-6) if max(con) > 0 else 0.0
    return s, d, r, ratio, r_model, beyond, min(con)


def pitch_reasons(gray, model, camera, camera_in_base, poses, params=None) -> list:
    """Per pose: None, or the reason its openings are not the model's
    (``inner_features: openings 0.70 of the model's pitch ...``)."""
    q = params or SocketPitchParams()
    out = []
    for pose in poses:
        m = socket_pitch(gray, model, camera, camera_in_base, pose, q)
        if m is None or m[0] > q.max_reject_scale or m[2] < q.min_correlation or \
                m[3] < q.min_pair_ratio or m[2] - m[4] < q.min_margin or \
                not m[5] >= q.min_beyond:
            out.append(None)
            continue
        out.append(f"inner_features: openings {m[0]:.2f} of the model's extent along the "
                   f"plate's height (correlation {m[2]:.2f}, at the model's {m[4]:.2f}): "
                   f"narrower openings closer together, a data jack's, not "
                   f"{model.name}'s")
    return out


def pitch_confirms(gray, model, camera, camera_in_base, pose, params=None) -> bool:
    """Whether the model's own openings, at their own extent (best scale within
    ``confirm_scales``), explain the darkness on the face's centre line with a
    correlation of at least ``min_confirm_correlation``, both openings dark (pair
    ratio at least ``min_pair_ratio``, each at least ``min_confirm_contrast`` gray
    levels darker than the face).  Faint sockets (a green cover's at 2 m: 5-10 gray
    levels) that the verifier's per-feature sides miss show in the joint profile; a
    blank, decora or data-jack plate does not (measured at the true poses of 141
    decoy plates on 228 room images: none; covers 35 of 136).  Below the model's
    scale (0.9-0.95) the face must also be dark on to the model's extent (``beyond``
    at least ``min_beyond``): decoys there had -0.19 to 0.27, a green cover at 2.25 m
    0.78."""
    q = params or SocketPitchParams()
    m = socket_pitch(gray, model, camera, camera_in_base, pose, q)
    # below the model's scale, the face must be dark on to the model's extent too
    return m is not None and q.confirm_scales[0] <= m[0] <= q.confirm_scales[1] and \
        m[2] >= q.min_confirm_correlation and m[3] >= q.min_pair_ratio and \
        m[6] >= q.min_confirm_contrast and (m[0] >= 0.95 or m[5] >= q.min_beyond)


#: The face's columns (fractions of the openings' width from the centre line) where a
#: plate half hidden by an occluder -- a chair's slat or leg in front of one side --
#: still shows both openings: its left and its right side.
SIDE_COLUMNS = ((-0.3, -0.25, -0.2), (0.2, 0.25, 0.3))

#: A side's profile counts where its middle column lies at least this far (pixels)
#: from the centre line in the image, and its openings are at least this much darker
#: than the face (gray levels): a plate 9 px wide seen 71 degrees from its normal had
#: its sides half a pixel apart, and "confirmed" a fit on clutter at 4.7 gray levels;
#: half-hidden covers at 0-45 degrees measure 12-20.
SIDE_MIN_PX = 2.0
SIDE_MIN_CONTRAST = 8.0
#: Where the sides' middle columns (0.25 of the openings' width) lie closer than
#: ``SIDE_MIN_PX`` to the centre line, they are moved out to that distance, up to
#: this fraction of the width (0.3, the columns then 0.25-0.35: inside the straight
#: part of a duplex face, whose rounded ends shorten it farther out).  A white cover
#: at 45 degrees and 1.75 m behind a chair's slat had its sides 1.95 px from the
#: centre line, and its visible side showed both openings at the model's extent.
SIDE_MAX_FRACTION = 0.3


def pitch_confirms_visible(gray, model, camera, camera_in_base, pose, params=None) -> bool:
    """:func:`pitch_confirms` on the face's centre line, or on one side of it
    (``SIDE_COLUMNS``): an occluder across the plate (a chair's slat over half of it)
    hides the openings on its side, and the other side's vertical profile still shows
    both at the model's own extent.  The same bar on each side (correlation, both
    openings dark, the extent), with the openings ``SIDE_MIN_CONTRAST`` darker, where
    the side lies ``SIDE_MIN_PX`` from the centre line in the image; a blank, decora
    or data-jack plate fails it on every side."""
    return next(confirming_columns(gray, model, camera, camera_in_base, pose, params),
                None) is not None


def confirming_columns(gray, model, camera, camera_in_base, pose, params=None):
    """The parameters (:class:`SocketPitchParams`, their ``columns`` the centre line's
    or a side's) under which :func:`pitch_confirms_visible` confirms, lazily, the
    centre line first."""
    q = params or SocketPitchParams()
    if pitch_confirms(gray, model, camera, camera_in_base, pose, q):
        yield q
    ops = _openings(model)
    if ops is None:
        return
    width = ops[1]
    R = pose.rotation.as_matrix()
    x0 = np.asarray(pose.xyz, float)
    mid = float(np.mean(SIDE_COLUMNS[1]))
    pts = np.stack([x0, x0 + mid * width * R[:, 1]])
    uv = np.asarray(camera.project_points(camera_in_base.inverse().apply(pts)), float)
    if not np.all(np.isfinite(uv)):
        return
    px = float(np.linalg.norm(uv[1] - uv[0]))
    # the sides' middle columns where they lie SIDE_MIN_PX from the centre line (the
    # pixels per fraction of the width are the same on both sides to first order)
    out = max(mid, SIDE_MIN_PX * mid / max(px, 1e-9)) - mid
    if mid + out > SIDE_MAX_FRACTION + 1e-9:
        return
    side = replace(q, min_confirm_contrast=max(q.min_confirm_contrast, SIDE_MIN_CONTRAST))
    for c in SIDE_COLUMNS:
        sg = float(np.sign(np.mean(c)))
        qc = replace(side, columns=tuple(round(v + sg * out, 4) for v in c))
        if pitch_confirms(gray, model, camera, camera_in_base, pose, qc):
            yield qc


#: The face's margins beyond the openings' outer ends: from this far past them (m) to
#: this far inside the plate's top and bottom edges (clear of the bevel's shading).
MARGIN_GAP_M = 0.003
MARGIN_EDGE_M = 0.004
#: A margin darker than the face between the openings by more than this share of the
#: openings' own contrast is not the face's: at the true poses of 18 rendered covers
#: whose profile confirms (seeds 0-5, room, room-plates, room-furniture at 0 and 45
#: degrees) -0.19 to 0.9 (lit from above, the lower margin is a little darker); the
#: baseboard and floor planks fitted between a table's legs (held-out seed 22) 4.5-5.6.
MAX_MARGIN_DARK = 1.5


def margins_dark(gray, model, camera, camera_in_base, pose, params):
    """Whether, on the columns of ``params`` (one of :func:`confirming_columns`), the
    face's margins beyond the openings -- between their outer ends and the plate's top
    and bottom edges, a cover's plain face -- are darker than its face between the
    openings by more than ``MAX_MARGIN_DARK`` (1.5) of the openings' contrast.  A
    cover's openings are bounded by its face above and below; dark bands that pass for
    them -- a baseboard's top over floor planks seen between a table's legs -- go on
    past them.

    One frame, the pattern's: the openings are fixed on the plate, so the profile's
    measured shift ``d`` (the fit is a few millimetres off in height) moves the
    plate's edges with them -- the face between the openings, the openings and the
    margins up to ``MARGIN_EDGE_M`` inside the plate's top and bottom edges are all
    placed at the pose shifted by ``d`` (a fit 8 mm too high still reads its cover's
    margins, not the wall above its top edge: ``tests/test_plate_sides.py``).
    Returns True (dark), False (the face's) or None where it is undetermined (off the
    frame, openings no darker than the face between them, no margin left between an
    opening's end and the plate's edge); the caller decides what undetermined means (:func:`._line_faint._bounded_openings` refuses it)."""
    ops = _openings(model)
    m = socket_pitch(gray, model, camera, camera_in_base, pose, params)
    if ops is None or m is None:
        return None
    boxes, _ = ops
    s, d = m[0], m[1]
    top_h = float(np.max(np.abs(model.points[:, 2])))
    # the plate's face in the pattern's frame (shifted by d), to MARGIN_EDGE_M inside
    # its edges
    z = np.arange(-top_h + MARGIN_EDGE_M, top_h - MARGIN_EDGE_M + 1e-9, params.step_m)
    sampled = _face_profile(gray, camera, camera_in_base, pose, z + d, params.columns,
                            ops[1])
    if sampled is None:
        return None
    prof = sampled[0]
    cs = np.array([c for c, _ in boxes]) * s
    hs = np.array([hh for _, hh in boxes]) * s
    inner_end = float(np.min(np.abs(cs) - hs))
    between = np.abs(z) <= inner_end - MARGIN_GAP_M
    outer = float(np.max(np.abs(cs) + hs)) + MARGIN_GAP_M
    opening = np.any([np.abs(z - c) <= 0.7 * hh for c, hh in zip(cs, hs)], 0)
    if not between.any() or not opening.any():
        return None
    face = float(np.mean(prof[between]))
    contrast = face - float(np.mean(prof[opening]))
    if contrast <= 0:
        return None
    dark = max_margin_dark(z, prof, outer, face, contrast)
    if not np.isfinite(dark):
        return None               # no margin inside the plate beyond either opening
    return bool(dark > MAX_MARGIN_DARK)


def max_margin_dark(z, prof, outer, face, contrast) -> float:
    """The darker margin's darkness below the face, over the openings' contrast."""
    out = -np.inf
    for sg in (1.0, -1.0):
        mb = sg * z >= outer
        if mb.any():
            out = max(out, (face - float(np.mean(prof[mb]))) / contrast)
    return out
