"""A plate ends: the wall above and below it is not the plate (issue 16, item 3).

A wall plate is a patch on a wall, 4.5-5 in tall: above and below it the wall is
the wall.  A cord hanging down the wall, the vertical corner where the wall meets
another, a door casing's edge, a chair or table leg are *long* vertical structures:
a fit on them finds the same structure directly above and below the outline as
inside it.  Seen edge on (beyond 75 degrees from the wall's normal) such a fit is a
sliver 1-4 px wide whose edges are a pixel beside the structure's, so a test of the
outline's own edges continuing past its corners does not catch it
(docs/plate_checks.md, "tried and not kept"); the image's cross-section does.

:func:`plate_ends` measures, per pose, the horizontal cross-section of the image
through the plate's vertical centre line (``half_width_px`` either side of it,
following the line's projection as it is vertical in the room) in three bands of
heights on the plate's plane: inside the plate (its central ``inside`` fraction), a
band above it and a band below it (``gap``-``reach`` of the plate's height beyond its
top and bottom edges).  Each band's cross-section is the median over its rows.  The
plate is *continuous* with what is above (below) it when the two cross-sections
differ nowhere by more than ``same_ratio`` of the inside's own range (at the best
sub-pixel shift and brightness offset), and that while the inside's cross-section has
structure (its range at least ``min_structure_sigma`` noise sigmas): a plain wall
patch is not judged.  A fit continuous
with both what is above and what is below it is a long structure, not a plate:
``plate_ends: the image above and below the fit continues it (a line, a corner or
a leg; differences 0.10 and 0.12 of its range < 0.3)``.  A cord plugged into an outlet hangs
below it only; a plate next to a corner or a cord adds its own cross-section
inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..features import to_gray
from ..features._order import median, median_rows
from ._plate_view import normal_view_angle

__all__ = ["PlateEndsParams", "plate_ends", "plate_ends_reasons"]


@dataclass(frozen=True)
class PlateEndsParams:
    """Parameters of :func:`plate_ends`.

    Attributes
    ----------
    min_view_deg : float
        Only poses seen at least this far from the wall's normal are judged (75:
        edge on, where the plate check's slits are read; nearer square on the
        outline's corners and the inner features decide).
    half_width_px : int
        The cross-section's half width in pixels beyond the plate's projected half
        width (4).
    inside : float
        The band inside the plate: its central fraction of the height (0.7).
    gap, reach : float
        The bands above and below: from ``gap`` to ``reach`` of the plate's height
        beyond its edge (0.2-0.8: 2.4-9.6 cm for a 4.75 in cover).
    rows : int
        Rows sampled per band (12).
    same_ratio : float
        Cross-sections are the same when, at the best of sub-pixel shifts up to
        ``max_shift_px`` (2 px: a hanging cord waves) and a brightness offset (the
        light falls off with height), their largest difference is below this
        fraction of the inside's own range (0.3).  Measured at the fits of 372 room
        images at 85 degrees: fits on a cord 0.1 / 0.1-0.2, true covers 0.5-1.6 (one
        side at least), fits at a wall's end or corner 0.6 / 0.1.
    min_structure_sigma : float
        The inside's cross-section must range over at least this many sigmas for the
        test to judge (4).
    """

    min_view_deg: float = 75.0
    half_width_px: int = 4
    inside: float = 0.7
    gap: float = 0.2
    reach: float = 0.8
    rows: int = 12
    same_ratio: float = 0.3
    min_structure_sigma: float = 4.0
    max_shift_px: float = 2.0


def _bilinear(g, u, v):
    h, w = g.shape
    u = np.clip(u, 0, w - 1.001)
    v = np.clip(v, 0, h - 1.001)
    u0, v0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = u - u0, v - v0
    return (g[v0, u0] * (1 - fu) * (1 - fv) + g[v0, u0 + 1] * fu * (1 - fv)
            + g[v0 + 1, u0] * (1 - fu) * fv + g[v0 + 1, u0 + 1] * fu * fv)


def plate_ends(gray, model, camera, camera_in_base, pose, params=None):
    """(difference above, difference below, inside structure): the differences as
    fractions of the inside's range, the range in noise sigmas of a band's median,
    for one pose; None where undetermined (not edge on enough,
    a band out of the image, behind the camera)."""
    q = params or PlateEndsParams()
    if normal_view_angle(camera_in_base, pose) < q.min_view_deg:
        return None
    g = to_gray(gray)          # sampled as it is: the same values as a float copy
    R = pose.rotation.as_matrix()
    x0 = np.asarray(pose.xyz, float)
    pts = np.asarray(model.points, float)
    half_h = float(np.max(np.abs(pts[:, 2])))
    inv = camera_in_base.inverse()

    def band(z0, z1):
        z = np.linspace(z0, z1, q.rows)
        p = x0[None] + z[:, None] * R[:, 2][None]
        return np.asarray(camera.project_points(inv.apply(p)), float)

    H = 2 * half_h
    bands = [band(-q.inside * half_h, q.inside * half_h),
             band(half_h + q.gap * H, half_h + q.reach * H),
             band(-half_h - q.reach * H, -half_h - q.gap * H)]
    # the plate's projected half width (px) at its centre
    corners = np.asarray(camera.project_points(inv.apply(
        x0[None] + pts[:, 1:2] * R[:, 1][None] + pts[:, 0:1] * R[:, 0][None])), float)
    if not all(np.all(np.isfinite(b)) for b in bands) or not np.all(np.isfinite(corners)):
        return None
    hw = 0.5 * float(np.ptp(corners[:, 0]))
    k = int(np.ceil(hw)) + q.half_width_px
    h, w = g.shape
    for b in bands:
        if b[:, 0].min() - k < 0 or b[:, 0].max() + k > w - 1 or b[:, 1].min() < 0 or \
                b[:, 1].max() > h - 1:
            return None
    step = 0.25
    m = int(round(q.max_shift_px / step))
    du = np.arange(-k - q.max_shift_px, k + q.max_shift_px + 1e-9, step)
    prof = []
    noise = []
    for b in bands:
        s = _bilinear(g, b[:, 0:1] + du[None], np.repeat(b[:, 1:2], len(du), 1))
        prof.append(median_rows(s.T))        # np.median(s, 0)'s values
        # the noise: differences between successive rows (a vertical structure is
        # the same in every row)
        noise.append(median(np.abs(np.diff(s[:, ::4], axis=0))) * 1.4826 / np.sqrt(2))
    sig = max(float(np.median(noise)), 0.5) * 1.2533 / np.sqrt(q.rows)
    inner = prof[0][m:len(du) - m]
    struct = float(np.ptp(inner))

    def residual(other):
        # the best of sub-pixel shifts (a hanging cord waves) and a brightness offset
        # (the light falls off with height)
        # every shift at once: row j is inner - other[j:j + len(inner)], its median
        # per row (median_rows: np.median's values), the least of the rows' maxima in
        # the order of the shifts (a NaN row skipped, as the scalar min did)
        d = inner[None] - np.lib.stride_tricks.sliding_window_view(
            other, len(inner))[:2 * m + 1]
        worst = np.max(np.abs(d - median_rows(d)[:, None]), 1)
        best = np.inf
        for v in worst.tolist():
            best = min(best, v)
        return best

    d_above, d_below = residual(prof[1]), residual(prof[2])
    return d_above / max(struct, 1e-6), d_below / max(struct, 1e-6), struct / sig
    return d_above, d_below, struct


def plate_ends_reasons(gray, model, camera, camera_in_base, poses, params=None) -> list:
    """Per pose: None, or the reason the fit is a long structure, not a plate
    (``plate_ends: ...``)."""
    q = params or PlateEndsParams()
    out = []
    for pose in poses:
        m = plate_ends(gray, model, camera, camera_in_base, pose, q)
        if m is None or m[2] < q.min_structure_sigma or max(m[0], m[1]) >= q.same_ratio:
            out.append(None)
            continue
        out.append(f"plate_ends: the image above and below the fit continues it (a line, "
                   f"a corner or a leg; differences {m[0]:.2f} and {m[1]:.2f} of its "
                   f"range < {q.same_ratio:g})")
    return out
