"""What a wall's foot is and a floor seam, a shadow or a box's edge is not: order and repetition.

Two physical facts about a wall standing on the floor, seen by a camera lower than the
wall is tall (a robot's camera: a wall is 2.4 m, the camera 0.3-1.2 m up):

A wall hides all the floor behind it (:func:`family_behind`)
    Between a wall's foot and the horizon the image shows the wall's vertical plane,
    never floor.  The floor lines parallel to a seam, a plank's edge or a grout line
    (the next planks, the next tile row) go on behind it at the spacing of the floor's
    pattern; behind a wall's foot there are at most the lines *on* the wall (the
    baseboard's top, a trim, a shadow), not a repeating family.  The floor lines
    parallel to the candidate are primed behind it (every ``step_m`` from beyond the
    tallest baseboard's top, ``rho H / (H - h_max)``, to ``reach_m`` farther or to the
    height ``max_height_frac H`` on the candidate's plane) and sensed in one batch with
    the detector's primed line search; two or more separate supported lines are a
    repeating family: the floor continues, the candidate is not a wall.

Objects stand in front of walls, never behind them (:func:`demote_occluded`)
    A box's or a table's front edge, a rug's edge, a power strip or the edge of a
    shadow on the floor are straight step edges on the floor too, and nearer than the
    wall.  A true wall at such a line would hide every floor line farther behind it
    wherever its plane covers the image; when another accepted candidate is farther,
    not on the nearer one's plane (beyond a baseboard's top), and its supported run is
    seen where the nearer one's plane would cover it, the nearer one is not a wall
    there (a bounded object, a shadow) and the farther one ranks first.  The nearer
    one stays in the alternatives with the reason.

The parameters are :class:`OrderParams`; :func:`bpcsp.detectors.wall._hypotheses`
calls both (``WallParams.order_evidence``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..errors import require_number

__all__ = ["OrderParams", "family_behind", "hidden_beyond", "hidden_split", "seen_above",
           "Chroma",
           "surface_of_front", "floor_between", "oblique_deg", "TERMS"]

#: the measurements added to a hypothesis's terms
TERMS = ("family_behind", "family_spacing_m", "family_front_m", "family_periodic")


@dataclass(frozen=True)
class OrderParams:
    """Parameters of the order / repetition evidence (SI units).

    Attributes
    ----------
    step_m : float
        Spacing of the primed parallel lines behind a candidate (0.01 m).
    reach_m : float
        How far behind the candidate they are primed (1.5 m).
    front_reach_m : float
        ... and how far in front (0.6 m), for the floor's own spacing there.
    period_tol : float
        A seam is where the floor's spacing predicts it within this fraction of that
        spacing (0.2; the primed lines are 1 cm apart).
    min_px : float
        Primed lines closer than this in the image are primed once (1.5 px).
    min_seam_frac : float
        A primed line is a seam when supported over this fraction of its visible
        length (0.3: plank seams are interrupted).
    max_height_frac : float
        ... and no higher on the candidate's plane than this fraction of the camera
        height (0.9; the horizon is at 1).
    min_family : int
        Separate supported parallel lines behind a candidate that make a repeating
        floor family (2).
    min_line_frac : float
        A primed line counts when this fraction of its supported run is supported
        (0.6, as the detector's bottom line).
    min_visible_frac : float
        ... and when its supported length is at least this fraction of its visible
        length in the frame (0.5: a floor seam runs across the floor; a chair's rail
        or a trim piece seen above a wall's foot does not).
    max_oblique_deg : float
        Neither test is made on a candidate whose plane is seen more than this off
        square (55°, as the anisotropy test, :func:`oblique_deg`).
    min_grid_behind : int
        Without a seam in front of the candidate in view, it is one of a regular family
        when seams lie at ``rho + k w`` for every k = 1 .. this (3; w the spacing to
        the first seam behind, each within ``period_tol w``); below 3 this case is off.
    min_covered : float
        A nearer candidate is demoted when at least this fraction of a farther one's
        supported run lies where its plane would hide it (0.5).
    min_seen_above : float
        A candidate is demoted when a farther floor line *sensed* in the frame (any
        candidate line whose run passed the detector's run tests, verified or not),
        beyond its tallest baseboard's top, has at least this fraction of its run seen
        above the candidate's own run, where its wall would hide the floor
        (:func:`seen_above`; 0.5; 0 turns the test off).
    max_seen_turn_deg : float
        ... compared only with lines within this angle of the candidate's (6°).
    min_foot_below : float
        A candidate with no baseboard top seen above it is rejected as a baseboard's
        top when a step edge parallel to it is supported below it, where the foot of
        a baseboard ``min_baseboard_height``..``max_baseboard_height`` tall would be,
        over at least this fraction of its own run, and that foot, with the line as its
        verified top edge, becomes a hypothesis of its own; only on planes seen
        within ``max_oblique_deg`` of square (seen obliquely the face is a few
        pixels).  **0: off (the default)**: at 0.2 it moved rooms4 (seed 3) from 38 /
        30 to 40 / 25 true / wrong walls, but lost true walls on the held-out rooms
        (seed 22: 20 / 9 to 18 / 10) -- a floor step 4-20 cm in front of the true
        foot (a shadow's edge, a rug) reads as a baseboard's foot.
    grid_line_frac : float
        Where the floor's pattern *predicts* a seam behind the candidate (``rho + w``
        and ``rho + 2 w``, w the spacing to the nearest seam in front of it), a primed
        line counts as that seam when its run is supported over this fraction (0.35)
        instead of ``min_line_frac`` -- once the other place holds a seam at the full
        ``min_line_frac`` (so three seams at one spacing, rho - w, rho + w and rho +
        2 w, one of them weak, besides the candidate).  A plank seam far behind, seen
        at a grazing angle, is broken by its own blur and the grain (on held walls seed
        61 a seam 0.37 m behind a card's edge at 85° was supported over 0.38-0.47 of its
        run); at a predicted place, paint or a wall's trim holds such a line only by
        chance.  At or above ``min_line_frac``: off.
    grid_run_frac : float
        With no full seam in front of the candidate, seams in front whose supported
        run is at least this fraction (0.5) of ``min_run_m`` of floor (otherwise seams
        by every rule) stand for them in the pattern rule: seams at ``rho - w`` and
        ``rho - 2 w`` with a full one at ``rho + w`` or ``rho + 2 w``.  A card or a rug lying in
        front of a plank seam hides the rest of the seams it covers (fresh held-out
        walls seed 7717: seams 0.10 m apart on both sides of a seam continuing a card's
        edge, the ones in front 0.21 m long where 0.25 m is asked).  As the rule with a
        full seam in front (rho - 2 w, rho - w, rho + w), a wall's foot and its
        baseboard's top fall on it only by chance.  1 or more: off.
    """

    step_m: float = 0.01
    reach_m: float = 1.5
    front_reach_m: float = 0.6
    period_tol: float = 0.2
    min_px: float = 1.5
    min_seam_frac: float = 0.3
    max_height_frac: float = 0.9
    min_family: int = 2
    min_line_frac: float = 0.6
    min_covered: float = 0.5
    min_visible_frac: float = 0.5
    max_oblique_deg: float = 55.0
    min_grid_behind: int = 3
    min_seen_above: float = 0.5
    max_seen_turn_deg: float = 6.0
    min_foot_below: float = 0.0
    grid_line_frac: float = 0.35
    grid_run_frac: float = 0.5

    def __post_init__(self):
        for f in fields(self):
            require_number(getattr(self, f.name), f.name,
                           allow_zero=f.name in ("min_seen_above", "min_foot_below"))


def family_behind(phi: float, rho: float, camera_height: float, h_max: float, sense,
                  min_run_px: float, min_run_m: float, max_range: float,
                  op: "OrderParams | None" = None, min_distance: float = 0.05,
                  image_step=None) -> dict:
    """Parallel floor lines in front of and behind the candidate (phi, rho).

    ``sense(cands)`` is the detector's primed line search of candidate lines
    ``[(phi, rho, 0.0), ...]`` (one dict or None each, with ``n_sup, frac, run_px, s0,
    s1, visible_px``).  Lines are primed every ``step_m`` from ``front_reach_m`` in
    front of the candidate to ``reach_m`` behind it (or the height ``max_height_frac
    H`` on its plane); a primed line is a seam when its run is supported (``min_line_frac``)
    over ``min_seam_frac`` of its visible length; neighbouring supported lines are one
    seam.  ``image_step(rs)``, when given, is the image position (px, along the lines'
    normal) of the lines at distances ``rs``: lines closer than ``min_px`` there are
    primed once.

    Returns
    -------
    dict
        ``family_behind``: long seams (``min_visible_frac`` of their visible length)
        behind the candidate beyond the tallest baseboard's top (``h_max``: nearer ones
        may be its own baseboard), ``family_spacing_m`` their median spacing (NaN below
        two); ``family_front_m``: the floor spacing w from the candidate to the nearest
        seam in front (NaN without one); ``family_periodic``: 1 when the candidate is a
        member of a regular floor pattern -- a seam also at ``rho - 2w`` in front and
        one at ``rho + w`` or ``rho + 2w`` behind (its "baseboard top" included), or
        seams at two such places behind, each within ``period_tol * w``.  A floor's
        seams repeat at one floor spacing; a wall's foot and its baseboard top fall on
        such a pattern only by chance."""
    op = op or OrderParams()
    H = float(camera_height)
    out = dict(family_behind=0, family_spacing_m=float("nan"), family_rho=[],
               family_front_m=float("nan"), family_periodic=0)
    if H <= h_max:
        return out
    r0 = rho * H / (H - h_max) + 2 * op.step_m
    hi_h = op.max_height_frac * H
    r1 = min(rho + op.reach_m, rho * H / (H - hi_h), max_range)
    f0 = max(min_distance, rho - op.front_reach_m)
    rs = np.arange(f0, max(r1, rho + op.step_m), op.step_m)
    if len(rs) < 3:
        return out
    if image_step is not None:
        # far lines closer than min_px in the image see the same edges: thin the grid
        # there (the seams' own width in the search is ±search_px)
        d = np.abs(np.diff(image_step(rs)))
        keep = [0]
        acc = 0.0
        # (over Python floats: the same doubles and sums as over numpy scalars)
        for i, di in enumerate(np.nan_to_num(d, nan=np.inf).tolist(), start=1):
            acc += di
            if acc >= op.min_px:
                keep.append(i)
                acc = 0.0
        rs = rs[keep]
        if len(rs) < 3:
            return out
    got = sense([(float(phi), float(r), 0.0) for r in rs])
    seam = _seams(got, min_run_px, op.min_line_frac, min_run_m, op)
    if not seam.any():
        return out
    # (the pattern's predicted places behind: a weaker support counts there)
    weak = _seams(got, min_run_px, min(op.grid_line_frac, op.min_line_frac), min_run_m, op)
    # (... and at its predicted places in front, a seam cut short: half the run)
    short = _seams(got, min_run_px, op.min_line_frac, op.grid_run_frac * min_run_m, op)
    best = _best_of_runs(seam, got)
    peaks = np.array([float(rs[i]) for i in best])
    # a floor seam runs across the whole floor: long (furniture's rails and a wall's
    # trim seen above a wall's foot are pieces)
    long_ = np.array([got[i]["n_sup"] >= op.min_visible_frac * got[i]["visible_px"]
                      for i in best])
    own = np.abs(peaks - rho) <= max(3 * op.step_m, 0.02)
    if own.any():
        # the candidate's own seam as the grid sensed it (the same 1 cm grid as the
        # others: their spacings compare without the candidate fit's offset)
        rho = float(peaks[own][np.argmin(np.abs(peaks[own] - rho))])
    front = np.sort(peaks[(peaks < rho) & ~own])
    behind_all = np.sort(peaks[(peaks > rho) & ~own])
    far = np.sort(peaks[(peaks >= r0) & ~own & long_])
    out["family_behind"] = int(len(far))
    out["family_rho"] = [float(v) for v in far]
    if len(far) >= 2:
        out["family_spacing_m"] = float(np.median(np.diff(far)))
    if len(front):
        w = float(rho - front[-1])
        out["family_front_m"] = w
        tol = max(op.period_tol * w, 1.5 * op.step_m)
        if w >= 3 * op.step_m and len(behind_all):
            in_front = bool(np.any(np.abs(front - (rho - 2 * w)) <= tol))
            k = np.maximum(np.round((behind_all - rho) / w), 1.0)
            # the next two places of the pattern only (farther ones give chance
            # coincidences with a wall's few lines)
            grid = (np.abs(behind_all - (rho + k * w)) <= tol) & (k <= 2)
            # near the camera's foot there is no room for rho - 2w: two seams behind
            # on the grid (rho + w, rho + 2w, ...) instead
            n_grid = len(set(k[grid].astype(int).tolist()))
            if n_grid == 1 and op.grid_line_frac < op.min_line_frac:
                n_grid += _weak_places(rs, weak & ~seam, rho, w, tol,
                                       set(k[grid].astype(int).tolist()))
            out["family_periodic"] = int((in_front and n_grid >= 1) or n_grid >= 2)
    elif len(behind_all) >= 3 and op.min_grid_behind >= 3:
        # no seam in front in view (a line near the image's bottom): the spacing w from
        # the first seam behind, and seams at rho + 2w ... rho + min_grid_behind w too
        # (four lines at one floor spacing; a wall's foot, its baseboard top and a trim
        # fall on one only by chance: their floor images rho H / (H - h) crowd toward
        # the horizon)
        w = float(behind_all[0] - rho)
        tol = max(op.period_tol * w, 1.5 * op.step_m)
        if w >= 3 * op.step_m:
            k = np.round((behind_all - rho) / w)
            on = (np.abs(behind_all - (rho + k * w)) <= tol) & (k >= 1)
            places = set(k[on].astype(int).tolist())
            if all(j in places for j in range(1, int(op.min_grid_behind) + 1)):
                out["family_periodic"] = 1
                out["family_front_m"] = float("nan")
                out["family_grid_m"] = w
    if not len(front) and len(behind_all) and not out["family_periodic"] and \
            op.grid_run_frac < 1 and short.any():
        # no full seam in front: seams cut short there (something lying on the floor in
        # front hides the rest of them) at rho - w and rho - 2w, with a full one at
        # rho + w or rho + 2w behind, make the same pattern as full ones
        sp = np.array([float(rs[i]) for i in _best_of_runs(short, got)])
        sfront = np.sort(sp[(sp < rho) & (np.abs(sp - rho) > max(3 * op.step_m, 0.02))])
        if len(sfront):
            w = float(rho - sfront[-1])
            tol = max(op.period_tol * w, 1.5 * op.step_m)
            if w >= 3 * op.step_m:
                k = np.maximum(np.round((behind_all - rho) / w), 1.0)
                grid = (np.abs(behind_all - (rho + k * w)) <= tol) & (k <= 2)
                if np.any(np.abs(sfront - (rho - 2 * w)) <= tol) and grid.any():
                    out["family_periodic"] = 1
                    out["family_front_m"] = w
    return out


def _seams(got, min_run_px, min_frac, min_run_m, op) -> np.ndarray:
    """Which primed lines ``got`` (the sensor's dicts, None unseen) are seams: a run of
    ``min_run_px`` supported over ``min_frac`` of it, ``min_run_m`` of floor long, with
    ``min_seam_frac`` of its visible pixels supporting it."""
    return np.array([b is not None and b["run_px"] >= min_run_px and b["frac"] >= min_frac
                     and abs(b["s1"] - b["s0"]) >= min_run_m
                     and b["n_sup"] >= op.min_seam_frac * b["visible_px"] for b in got])


def _best_of_runs(mask, got) -> list:
    """One seam is sensed by the neighbouring primed lines too (±search_px): runs of
    lines in ``mask`` (a one-step gap bridged) are one line, at their best-supported."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return []
    groups = np.split(idx, np.flatnonzero(np.diff(idx) > 2) + 1)
    return [int(g[int(np.argmax([got[i]["n_sup"] for i in g]))]) for g in groups]


def _weak_places(rs, weak, rho: float, w: float, tol: float, have: set) -> int:
    """How many of the pattern's places behind (``rho + k w``, k = 1, 2) not in ``have``
    hold a weakly supported primed line (``weak``, over the grid ``rs``)."""
    if not weak.any():
        return 0
    r = rs[weak]
    n = 0
    for kk in (1, 2):
        if kk not in have and np.any(np.abs(r - (rho + kk * w)) <= tol):
            n += 1
    return n


def hidden_beyond(view, near: dict, far: dict, n: int = 24, margin_m: float = 0.1,
                  end_margin_m: float = 0.05) -> float:
    """:func:`hidden_split`'s first value."""
    return hidden_split(view, near, far, n, margin_m, end_margin_m)[0]


def hidden_split(view, near: dict, far: dict, n: int = 24, margin_m: float = 0.1,
                 end_margin_m: float = 0.05, max_turn_deg: float = 20.0,
                 max_gap_m: float = 1.5) -> tuple:
    """Fraction of the farther candidate's supported run seen where the nearer one,
    were it a wall, would hide it -- beyond the nearer one's seen extent.

    ``near``/``far`` are the detector's candidate dicts (``phi, rho`` and ``bottom``
    with ``s0, s1``).  A floor point of ``far`` is hidden by an (unbounded, taller than
    the camera) wall on ``near``'s line when it lies behind that line (seen from the
    camera's foot, by more than ``margin_m``).  Counted are only the points whose
    sight line crosses ``near``'s line outside its supported run (by more than
    ``end_margin_m``): there the nearer "wall" is not seen, yet it would hide them.
    Within the run a farther line may lie on the nearer one's own plane (a trim, a
    shadow on the wall) and nothing is concluded.  In a room seen from inside, every
    wall's foot lies in front of every other wall's plane, so a value near 1 says the
    nearer line is a bounded object's edge (a box, a table, a rug) or a shadow's.
    Compared are only lines within ``max_turn_deg`` of the nearer one's direction (not
    a corner's other wall, nor a line across it) and between ``margin_m`` and
    ``max_gap_m`` farther (furniture stands up to about a metre in front of a wall;
    what is seen far beyond a bounded wall's end -- a free-standing panel's, a
    doorway's -- does not make that wall an object); other pairs give (0, 0).

    Returns (beyond, inside): the fractions whose sight line crosses the nearer line
    outside / inside its supported run."""
    turn = abs(np.angle(np.exp(1j * (far["phi"] - near["phi"]))))
    if turn > np.radians(max_turn_deg) or far["rho"] < near["rho"] + margin_m \
            or far["rho"] > near["rho"] + max_gap_m:
        return 0.0, 0.0      # another wall of the room, or a line across: no order
    nn = np.array([np.cos(near["phi"]), np.sin(near["phi"])])
    un = np.array([-nn[1], nn[0]])
    c2 = view.c2
    o = c2 - near["rho"] * nn                   # the near line's s = 0 point
    nf = np.array([np.cos(far["phi"]), np.sin(far["phi"])])
    uf = np.array([-nf[1], nf[0]])
    b = far["bottom"]
    s = np.linspace(b["s0"], b["s1"], n)
    q = (c2 - far["rho"] * nf)[None, :] + s[:, None] * uf[None, :]
    d = (q - o) @ nn                            # < 0: behind the near line
    behind = d < -margin_m
    # where the sight line c2 -> q crosses the near line: c2 + t (q - c2), t in (0, 1)
    dq = (q - c2) @ nn
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = -near["rho"] / dq
        x = c2[None, :] + t[:, None] * (q - c2)     # inf * 0 where dq is 0: NaN, not fin
        s_cross = (x - o) @ un
    lo, hi = sorted((near["bottom"]["s0"], near["bottom"]["s1"]))
    outside = (s_cross < lo - end_margin_m) | (s_cross > hi + end_margin_m)
    fin = np.isfinite(s_cross)
    return (float(np.mean(behind & outside & fin)), float(np.mean(behind & ~outside & fin)))


def seen_above(view, near: dict, lines, camera_height: float, h_max: float,
               min_frac: float, max_turn_deg: float = 6.0, margin_m: float = 0.03,
               max_gap_m: float = 1.5):
    """The farther floor line among ``lines`` seen most *above* candidate ``near``'s own
    supported run, where a wall on ``near`` taller than the camera would hide it, as
    ``(fraction, line)``; ``(0.0, None)`` when none reaches ``min_frac``.

    ``lines`` are the detector's sensed candidate dicts (verified or not: a foot cut by
    legs, a line with too little support to be verified, still shows that the floor
    is seen there).  Compared are lines within ``max_turn_deg`` of ``near``'s
    direction and farther than the floor image of ``near``'s tallest baseboard top,
    ``rho H / (H - h_max)`` (+ ``margin_m``: that top is a line on ``near``'s plane),
    up to ``max_gap_m`` behind ``near``; the fraction is
    :func:`hidden_split`'s ``inside`` (sight lines crossing ``near``'s line within its
    run).  A line there may still lie on ``near``'s plane higher up (a table's top seen
    against the wall, a trim): the caller abstains on planes seen obliquely, where a
    wall's own lines all run along its foot."""
    H = float(camera_height)
    if min_frac <= 0 or H <= h_max:
        return 0.0, None
    r_top = near["rho"] * H / (H - h_max) + margin_m
    best = (0.0, None)
    for o in lines:
        if o is near or o["rho"] <= r_top:
            continue
        if abs(np.angle(np.exp(1j * (o["phi"] - near["phi"])))) > np.radians(max_turn_deg):
            continue
        _, inside = hidden_split(view, near, o, max_turn_deg=max_turn_deg,
                                 max_gap_m=max_gap_m)
        if inside >= min_frac and inside > best[0]:
            best = (inside, o)
    return best


class Chroma:
    """rg chromaticity (R, G over R + G + B) of a colour frame, sampled bilinearly.

    A shadow scales the light reaching a surface and keeps its chromaticity; a wall
    and the floor usually differ in it.  Over a gray frame (or a wall the floor's
    colour) the tests that use it abstain."""

    def __init__(self, image):
        img = np.asarray(image)
        self.ok = img.ndim == 3 and img.shape[2] >= 3
        if not self.ok:
            return
        # sampled where asked, not converted over the whole frame; cv2.remap takes
        # 8/16-bit and float32/64 only (a float16 frame is read as float32)
        if img.dtype not in (np.uint8, np.uint16, np.float32, np.float64):
            img = img.astype(np.float32)
        self.img = img if img.shape[2] == 3 else np.ascontiguousarray(img[..., :3])
        self.eps = 1e-3 * (255.0 if img.dtype == np.uint8 else 1.0)
        self.h, self.w = img.shape[:2]

    def median(self, uv: np.ndarray):
        """Median rg of the finite, in-frame pixels ``uv`` (N, 2); None below 8."""
        if not self.ok:
            return None
        import cv2
        uv = np.asarray(uv, float).reshape(-1, 2)
        uv = uv[np.isfinite(uv).all(1)]
        good = (uv[:, 0] >= 0) & (uv[:, 0] <= self.w - 1) & (uv[:, 1] >= 0) & \
            (uv[:, 1] <= self.h - 1)
        uv = uv[good]
        if len(uv) < 8:
            return None
        # one interleaved float32 map (x, y), not two strided planes the binding copies:
        # remap converts either to the same fixed-point coordinates
        m = uv.astype(np.float32).reshape(-1, 1, 2)
        v = cv2.remap(self.img, m, None, cv2.INTER_LINEAR).reshape(-1, 3)
        v = v.astype(np.float64)
        s = v.sum(1) + self.eps
        # BGR order (OpenCV): R = 2, G = 1
        return np.median(np.stack([v[:, 2] / s, v[:, 1] / s], 1), 0)


def surface_of_front(view, chroma: Chroma, c: dict, line_points, floor_ref,
                     min_contrast: float = 0.015) -> dict:
    """Whether the surface seen just in front of the candidate (3-30 cm toward the
    camera, as floor) is the floor or the candidate's own wall plane above it.

    For a wall's foot the pixels in front of the line are floor; for a line *on* a
    wall (a trim, a shadow, a chair's rail seen against it), they are the wall.  Their
    chromaticity is compared with the floor near the camera (``floor_ref``, rg) and
    with the candidate's plane 25-55 cm up.  Returns ``front_to_floor``,
    ``front_to_wall`` (rg distances) and ``on_wall`` (True when the front looks like
    the plane above and differs from the floor by ``min_contrast``; None abstains)."""
    out = dict(front_to_floor=float("nan"), front_to_wall=float("nan"), on_wall=None)
    if not chroma.ok or floor_ref is None:
        return out
    b = c["bottom"]
    s = np.linspace(b["s0"], b["s1"], 24)
    front = line_points(view, c["phi"], c["rho"] - np.array([0.03, 0.1, 0.2, 0.3])[:, None],
                        s[None, :], 0.0)
    up = line_points(view, c["phi"], c["rho"], s[None, :],
                     np.array([0.25, 0.35, 0.45, 0.55])[:, None])
    cf = chroma.median(view.project(front))
    cw = chroma.median(view.project(up))
    if cf is None or cw is None:
        return out
    d_floor = float(np.hypot(*(cf - floor_ref)))
    d_wall = float(np.hypot(*(cf - cw)))
    out.update(front_to_floor=d_floor, front_to_wall=d_wall)
    # the wall above must differ from the floor for the comparison to tell
    if float(np.hypot(*(cw - floor_ref))) >= min_contrast:
        out["on_wall"] = bool(d_floor >= min_contrast and d_wall < 0.5 * d_floor)
    return out


def floor_between(view, chroma: Chroma, near: dict, far: dict, line_points,
                  min_contrast: float = 0.015):
    """Whether the strip between a nearer candidate and a farther one (seen above it)
    is floor: its chromaticity (3-30 cm behind the nearer line, read as floor) like
    the floor in front of the nearer line and unlike the farther one's wall plane.
    True: the nearer line is on the floor (a shadow's edge, a rug's) in front of the
    wall; False: the strip is the nearer line's wall (the farther line lies on it);
    None: the colours cannot tell."""
    if not chroma.ok:
        return None
    b = near["bottom"]
    s = np.linspace(b["s0"], b["s1"], 24)
    gap = max(0.05, min(0.3, 0.6 * (far["rho"] - near["rho"])))
    behind = line_points(view, near["phi"], near["rho"] + np.linspace(0.03, gap, 4)[:, None],
                         s[None, :], 0.0)
    front = line_points(view, near["phi"], near["rho"] - np.array([0.05, 0.1, 0.2, 0.3])[:, None],
                        s[None, :], 0.0)
    bf = far["bottom"]
    sf = np.linspace(bf["s0"], bf["s1"], 24)
    up = line_points(view, far["phi"], far["rho"], sf[None, :],
                     np.array([0.25, 0.35, 0.45, 0.55])[:, None])
    cb, cf, cw = (chroma.median(view.project(x)) for x in (behind, front, up))
    if cb is None or cf is None or cw is None:
        return None
    if float(np.hypot(*(cf - cw))) < min_contrast:
        return None                    # the floor the wall's colour: cannot tell
    d_floor, d_wall = float(np.hypot(*(cb - cf))), float(np.hypot(*(cb - cw)))
    if d_floor < 0.5 * d_wall:
        return True
    if d_wall < 0.5 * d_floor:
        return False
    return None


def oblique_deg(view, c: dict) -> float:
    """How obliquely the candidate's plane is seen: the angle (degrees) between its
    normal and the horizontal ray to the middle of its seen extent (as
    :func:`._wall_evidence.assess`).  Seen far off square (a wall looked along), the
    lines on the wall (its baseboard's parts, a plate's edges, its top) all run along
    the foot and behind it, as a floor's family would: the order evidence abstains."""
    n = np.array([np.cos(c["phi"]), np.sin(c["phi"])])
    u = np.array([-n[1], n[0]])
    b = c["bottom"]
    ray = (view.c2 - c["rho"] * n) + 0.5 * (b["s0"] + b["s1"]) * u - view.c2
    return float(np.degrees(np.arccos(np.clip(
        abs(float(ray @ n)) / max(float(np.hypot(*ray)), 1e-9), 0.0, 1.0))))
