"""The wall's foot is the farthest floor boundary in its direction (issue 16, rooms5).

A table's front edge, a box's or a chair's on the floor, or the edge of a table's
shadow, is a long straight step edge on the floor *in front of* the wall.  Bound as the
wall, it puts the wall 0.2-1.2 m in front of the true one, turned by the 1-4 degrees the
furniture stands off square, and the search then commits to it.  The true foot behind
it is often not among the detector's candidates (cut into pieces by the legs in front
of it), so the order tests, which compare candidates, have no witness against it.

:func:`farther_witness` looks for that witness top-down, where the physics puts it:

* floor lines *behind* the bound candidate, beyond the floor image of its tallest
  baseboard top (``rho H / (H - h_max)``: nearer lines could be on its own plane), up
  to ``reach_m`` behind it, at its yaw and ``turns_deg`` either side (furniture stands
  a few degrees off the wall), primed ``step_px`` apart in the image and sensed in
  **one** batch of the detector's primed line search, gaps up to ``gap_px`` bridged (the
  true foot is seen in pieces between the legs in front of it: its pieces are collinear
  in the floor plane);
* a witness is supported over at least ``min_support`` of the candidate's own
  supported length, seen where a wall on the candidate would hide it
  (:func:`bpcsp.detectors._wall_order.hidden_split`'s ``inside``, at least
  ``min_inside``), over ``min_visible`` of its visible length, and the strip between the two lines reads as *floor*
  (:func:`bpcsp.detectors._wall_order.floor_between` not False: its chromaticity the
  floor's in front, not the farther line's wall plane above it).  A line on the wall
  above a true foot (a trim, a shadow, a plate's edge) has the wall between: False,
  and is not a witness; where the colours cannot tell (None: a gray frame, a floor the
  wall's colour) the witness still counts -- the cost of a wrong abstention is a wall
  not bound, that of a wrong wall a false outlet.

A witness does not promote the farther line (it may be a line on the floor too): the
detector binds **no** wall and keeps its hypotheses for the target's vote
(:func:`bpcsp.detectors.wall._bound_or_fail`), which is what the issue's bar asks (a
wrong wall bound in at most 1 % of images; none bound is allowed).  Only planes seen
within ``max_oblique_deg`` of square are tested (seen along the wall every line on it
runs along the foot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..errors import require_number

__all__ = ["FartherParams", "farther_lines", "farther_witness"]


@dataclass(frozen=True)
class FartherParams:
    """Parameters of the farthest-foot test (SI units, degrees, pixels).

    Attributes
    ----------
    reach_m : float
        How far behind the candidate the floor lines are primed (1.5 m).
    margin_m : float
        Beyond the floor image of the candidate's tallest baseboard top by this (0.03).
    step_px : float
        Image spacing of the primed lines along the candidate's normal (4 px).
    turns_deg : tuple
        Yaws of the primed lines relative to the candidate's (-3 to 3 in 0.75 steps).
    gap_px : float
        Gaps bridged in a primed line's run (120 px: legs in front of the foot).
    min_support : float
        A witness's supported length, as a fraction of the candidate's (0.5).
    min_inside : float
        Fraction of the witness's run seen where the candidate's wall would hide it (0.5).
    min_visible : float
        ... and over at least this fraction of its visible length (0.3: a floor
        boundary runs across the frame between the legs in front of it).
    max_oblique_deg : float
        Tested only on planes seen within this of square (75; seen along the wall,
        lines on it crowd within 10-20 cm of its foot and the strip between reads as
        floor where the baseboard has the floor's colour).
    """

    reach_m: float = 1.5
    margin_m: float = 0.03
    step_px: float = 4.0
    turns_deg: tuple = (-3.0, -2.25, -1.5, -0.75, 0.0, 0.75, 1.5, 2.25, 3.0)
    gap_px: float = 120.0
    min_support: float = 0.5
    min_inside: float = 0.5
    min_visible: float = 0.3
    max_oblique_deg: float = 75.0

    def __post_init__(self):
        for f in fields(self):
            if f.name == "turns_deg":
                if not isinstance(self.turns_deg, tuple) or not self.turns_deg:
                    from ..errors import InputError
                    raise InputError(f"expected a non-empty tuple of degrees, got "
                                     f"{self.turns_deg!r:.40}", field="turns_deg")
                for t in self.turns_deg:
                    if isinstance(t, bool) or not isinstance(t, (int, float)):
                        from ..errors import InputError
                        raise InputError(f"expected degrees, got {t!r:.40}",
                                         field="turns_deg")
                    require_number(abs(t), "turns_deg", allow_zero=True)
                continue
            require_number(getattr(self, f.name), f.name)
            if f.name in ("min_support", "min_inside", "min_visible") and \
                    getattr(self, f.name) > 1.0:
                from ..errors import InputError
                raise InputError(f"expected a fraction in (0, 1], got "
                                 f"{getattr(self, f.name)!r}", field=f.name)


def farther_lines(near: dict, camera_height: float, h_max: float, image_pos,
                  fp: FartherParams) -> list:
    """The primed floor lines ``(phi, rho, 0.0)`` behind candidate ``near``: at each of
    ``fp.turns_deg``, from beyond the floor image of its tallest baseboard top to
    ``fp.reach_m`` behind it, ``fp.step_px`` apart in the image (``image_pos(phi,
    rhos)``: the lines' image positions, px along their image normal, NaN where not
    seen)."""
    H = float(camera_height)
    if H <= h_max:
        return []
    r0 = near["rho"] * H / (H - h_max) + fp.margin_m
    r1 = near["rho"] + fp.reach_m
    if r1 <= r0:
        return []
    grid = np.arange(r0, r1, 0.01)
    out = []
    for t in fp.turns_deg:
        phi = float(near["phi"] + np.radians(t))
        pos = np.asarray(image_pos(phi, grid), float)
        last = None
        # (over Python floats: the same doubles and arithmetic as over the arrays'
        # numpy scalars, without a ufunc call per grid line -- 9 x ~150 a frame)
        for r, u in zip(grid.tolist(), pos.tolist()):
            if not math.isfinite(u):
                continue
            if last is None or abs(u - last) >= fp.step_px:
                out.append((phi, r, 0.0))
                last = u
    return out


def farther_witness(view, near: dict, lines, sensed, chroma, line_points, hidden_split,
                    floor_between, fp: FartherParams):
    """The best witness among the sensed primed ``lines`` (their runs ``sensed``, one
    dict or None each) that candidate ``near`` is not the farthest boundary, as
    ``(line dict, inside fraction)``, or ``(None, 0.0)``."""
    n_sup = float(near["bottom"]["n_sup"])
    best = (None, 0.0)
    order = sorted((i for i, b in enumerate(sensed) if b is not None
                    and b["n_sup"] >= fp.min_support * n_sup),
                   key=lambda i: -sensed[i]["n_sup"])
    for i in order[:8]:
        phi, rho, _ = lines[i]
        o = dict(phi=phi, rho=rho, bottom=sensed[i])
        _, inside = hidden_split(view, near, o)
        if inside < fp.min_inside:
            continue
        if sensed[i]["n_sup"] < fp.min_visible * max(float(sensed[i]["visible_px"]), 1.0):
            continue
        if floor_between(view, chroma, near, o, line_points) is False:
            continue
        if inside > best[1]:
            best = (o, inside)
    return best
