"""Seen edge-on, the foot is the nearest of the baseboard's lines (issue 16, rooms5).

Looked along a wall (85 degrees off its normal), the wall's foot, the baseboard's top
and the lines on its face are 1-8 cm apart on the floor and a few pixels apart in the
image.  Bound on the baseboard's *top* (h = 4-20 cm up), the wall's plane lies
``rho h / (H - h)`` behind the foot -- 3-7 cm in the rooms -- and every target found
on it is placed ``e / tan(5 deg)``, 0.3-0.8 m, along the wall from where it is: on
the held-out rooms (seeds 45, 48, 51, 52, 77) 7 of the 23 images with a false outlet
were this (the true cover, mis-placed on a wall 3-5 cm behind its own).

Nothing of a wall lies nearer than its foot: where a floor line parallel to the bound
candidate, supported over ``min_support`` of the candidate's supported length, lies
where its baseboard's foot would be (``rho (H - h) / H`` for h in ``heights_m``, at
least ``min_px`` from it in the image: the candidate's own line is not its foot), the
candidate is that baseboard's top and the strongest such line is the wall's foot.  The
caller (:func:`bpcsp.detectors.wall.detect_wall`) verifies it as a hypothesis with the
candidate as its top (``_wall_verdicts._as_foot``); when it does not verify, no wall is bound
and the hypotheses stay for the target's vote.  Only planes seen more than
``min_oblique_deg`` off square (nearer square, the order tests and
``OrderParams.min_foot_below`` decide).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..errors import InputError, require_number

__all__ = ["EdgeFootParams", "foot_rhos", "foot_lines", "foot_below"]


@dataclass(frozen=True)
class EdgeFootParams:
    """Parameters of the edge-on foot test (SI units, degrees, pixels).

    Attributes
    ----------
    min_oblique_deg : float
        Tested on planes seen more than this off square (75).
    heights_m : tuple
        (lowest, highest) baseboard top above its foot ((0.03, 0.21)).
    step_m : float
        Height step of the primed foot lines (0.005).
    min_px : float
        A primed line nearer than this to the candidate in the image is the candidate
        itself (5 px: the line search reaches 3 px either side).
    min_support : float
        The foot's supported length, as a fraction of the candidate's (0.8; true edge-on
        walls in the tuning rooms had at most 0.72 in front of their foot).
    """

    min_oblique_deg: float = 75.0
    heights_m: tuple = (0.03, 0.21)
    step_m: float = 0.005
    min_px: float = 5.0
    min_support: float = 0.8

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "heights_m":
                if not isinstance(v, tuple) or len(v) != 2:
                    raise InputError(f"expected (lowest, highest), got {v!r:.40}",
                                     field=f.name)
                for x in v:
                    require_number(x, f.name)
                if v[0] >= v[1]:
                    raise InputError(f"expected lowest < highest, got {v!r:.40}",
                                     field=f.name)
                continue
            require_number(v, f.name)


def foot_rhos(rho: float, camera_height: float, heights_m, image_pos, min_px: float, *,
              step_m: float | None = None, floor_step_m: float | None = None) -> np.ndarray:
    """The distances ``rho (H - h) / H`` of the floor lines where the foot of a baseboard
    whose top is the floor line at ``rho`` would lie, for h in ``heights_m`` (lowest,
    highest) every ``step_m`` of height -- or, with ``floor_step_m``, every that much of
    floor from the highest's foot to the lowest's -- at least ``min_px`` from the line
    in the image (``image_pos(rhos)``: image positions, px along the line's image
    normal).  Empty when the camera is not above the highest baseboard.  The priming
    of the edge-on foot test here and of ``_wall_verdicts._foot_below_verdict``."""
    H = float(camera_height)
    lo, hi = heights_m
    if H <= hi:
        return np.zeros(0)
    if floor_step_m is not None:
        rs = np.arange(rho * (H - hi) / H, rho * (H - lo) / H + 1e-9, floor_step_m)
    else:
        rs = rho * (H - np.arange(lo, hi + 1e-9, step_m)) / H
    if rs.size == 0:
        return rs
    u = np.asarray(image_pos(np.append(rs, rho)), float)
    off = np.abs(u[:-1] - u[-1])
    return rs[np.isfinite(off) & (off >= min_px)]


def foot_lines(near: dict, camera_height: float, image_pos, ep: EdgeFootParams) -> list:
    """The primed floor lines ``(phi, rho, 0.0)`` where the foot of a baseboard whose top
    is candidate ``near`` would lie (:func:`foot_rhos` every ``ep.step_m`` of height,
    at least ``ep.min_px`` from it in the image)."""
    rs = foot_rhos(near["rho"], camera_height, ep.heights_m, image_pos, ep.min_px,
                   step_m=ep.step_m)
    return [(float(near["phi"]), float(r), 0.0) for r in rs]


def foot_below(near: dict, lines, sensed, ep: EdgeFootParams):
    """The strongest sensed primed line (``sensed``: one run dict or None per line) that
    is supported over ``ep.min_support`` of ``near``'s supported length, as a candidate
    dict ``(phi, rho, bottom)``, or None."""
    n_sup = float(near["bottom"]["n_sup"])
    best = None
    for (phi, rho, _), b in zip(lines, sensed):
        if b is None or b["n_sup"] < ep.min_support * n_sup:
            continue
        if best is None or b["n_sup"] > best["bottom"]["n_sup"]:
            best = dict(phi=phi, rho=rho, bottom=b, foot=False)
    return best
