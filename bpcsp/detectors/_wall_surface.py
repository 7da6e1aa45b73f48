"""Floor on both sides: the surface a wall candidate would stand up as (issue 13.2).

A wall is a vertical plane standing on its foot: above the foot line the image shows
the plane -- paint, a baseboard -- and not the floor.  A plank seam, a card's edge, a
grout line seen along the view direction has floor on both sides: the pixels where the
candidate's plane would be seen (5-55 cm up it, read as a vertical plane) show the
floor behind the line, of the floor's own colour.  The luminance cannot tell (planks
differ in tone, a card is lighter than the floor), the chromaticity can: on the
synthesized bare floors (wood of rg 0.03-0.08 from neutral) the plane's pixels and
the strip just in front of the line differed by at most 0.001 in rg, on every true
wall of the wall variants by 0.009 or more.

:func:`surface_above` measures it for one candidate; it abstains (``floor_like`` None)
on a gray floor (rg within ``min_floor_sat`` of neutral: a white wall over a gray tile
floor has the floor's chromaticity too), and when fewer than 8 of either set of
pixels are in the frame.  A wall of the floor's own hue (wood panelling over a wood
floor) is lost by it: ``WallParams.surface_evidence`` turns it off.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..errors import InputError, require_number

__all__ = ["SurfaceParams", "surface_above", "TERMS"]

#: the measurements that go to a hypothesis's ``terms``
TERMS = ("floor_sat", "above_to_front")


@dataclass(frozen=True)
class SurfaceParams:
    """Parameters of the floor-on-both-sides test (rg chromaticity units).

    Attributes
    ----------
    heights_m : tuple
        Heights up the candidate's plane sampled as "the surface above" (5-55 cm: a
        baseboard's face and the wall above it).
    low_heights_m : tuple
        ... and, alone, just above the foot (3-8 cm: where a seam's plane still shows
        the floor when a wall stands a few ten cm behind it); either band of the floor's
        colour is floor on both sides.  Only its samples, and those of the floor in
        front, at least ``min_low_px`` (3) from the foot in the image count.
    front_m : tuple
        Distances in front of the line sampled as the floor (3-30 cm).
    min_floor_sat : float
        The test abstains when the floor's rg is within this of neutral (0.02).
    max_same : float
        ... and rejects when the surface above is within ``max(max_same, same_frac *
        floor_sat)`` of the floor in front (0.003, 0.1; a true wall over a barely coloured floor, rg 0.025 from gray, measured 0.004).
    """

    heights_m: tuple = (0.05, 0.1, 0.15, 0.2, 0.25, 0.35, 0.45, 0.55)
    low_heights_m: tuple = (0.03, 0.05, 0.08)
    min_low_px: float = 3.0
    front_m: tuple = (0.03, 0.1, 0.2, 0.3)
    min_floor_sat: float = 0.02
    max_same: float = 0.003
    same_frac: float = 0.1

    def __post_init__(self):
        # every value a number (the tuples: positive heights / distances; low_heights_m
        # may be empty, which turns the low band off), an InputError naming the field
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name.endswith("_m"):
                if not isinstance(v, tuple) or (not v and f.name != "low_heights_m"):
                    raise InputError(f"expected a tuple of distances in metres, got "
                                     f"{v!r:.40}", field=f.name)
                for x in v:
                    require_number(x, f.name)
                continue
            require_number(v, f.name, allow_zero=f.name == "min_low_px")
        if self.same_frac > 1:
            raise InputError(f"expected a fraction <= 1, got {self.same_frac!r:.40}",
                             field="same_frac")


_DEFAULT = SurfaceParams()


def surface_above(view, chroma, c: dict, line_points, floor_ref=None,
                  sp: SurfaceParams | None = None) -> dict:
    """``floor_sat`` (the floor in front's rg distance from neutral), ``above_to_front``
    (the rg distance of the candidate's plane 5-55 cm up from that floor) and
    ``floor_like`` (True: floor on both sides, not a wall; None abstains) for the
    candidate dict ``c`` (``phi``, ``rho``, ``bottom`` with ``s0``, ``s1``).

    With ``floor_ref`` (the rg of the floor nearest the camera) the strip in front must
    be that floor too (within the same tolerance): in front of a baseboard's top
    taken for a foot is the baseboard's face, and a face and a wall of one colour are
    a line *on* a wall (``_wall_order.surface_of_front``'s case), not floor on both
    sides."""
    sp = sp or _DEFAULT
    out = dict(floor_sat=float("nan"), above_to_front=float("nan"), floor_like=None)
    if not getattr(chroma, "ok", False):
        return out
    b = c["bottom"]
    s = np.linspace(b["s0"], b["s1"], 24)
    front = line_points(view, c["phi"], c["rho"] - np.asarray(sp.front_m)[:, None],
                        s[None, :], 0.0)
    up = line_points(view, c["phi"], c["rho"], s[None, :], np.asarray(sp.heights_m)[:, None])
    foot = view.project(line_points(view, c["phi"], c["rho"], s, 0.0))
    front = view.project(front)
    with np.errstate(invalid="ignore"):
        # resolved samples only: within a pixel or two of the foot the blur mixes the
        # two sides (the first cm of a plane seen edge-on, the floor just in front
        # of a far line)
        front = front[np.hypot(*(front - foot[None]).transpose(2, 0, 1)) >= sp.min_low_px]
    cf = chroma.median(front)
    cu = chroma.median(view.project(up))
    if cf is None or cu is None:
        return out
    sat = float(np.hypot(*(cf - 1.0 / 3.0)))
    d = float(np.hypot(*(cu - cf)))
    if sp.low_heights_m:
        low = view.project(line_points(view, c["phi"], c["rho"], s[None, :],
                                       np.asarray(sp.low_heights_m)[:, None]))
        with np.errstate(invalid="ignore"):
            far = np.hypot(*(low - foot[None]).transpose(2, 0, 1)) >= sp.min_low_px
        cl = chroma.median(low[far])
        if cl is not None:
            d = min(d, float(np.hypot(*(cl - cf))))
    out.update(floor_sat=sat, above_to_front=d)
    if sat >= sp.min_floor_sat:
        tol = max(sp.max_same, sp.same_frac * sat)
        out["floor_like"] = bool(d < tol and (
            floor_ref is None or float(np.hypot(*(cf - floor_ref))) < 2 * tol))
    return out
