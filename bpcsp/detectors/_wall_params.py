"""The wall detector's parameters (:class:`WallParams`), one dataclass with every rule
of :mod:`bpcsp.detectors.wall` named, its unit and what its default was measured on."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from numbers import Integral

from ..errors import InputError, require_number
from . import _edge_foot as _edge
from . import _wall_evidence as _ev
from . import _faint_foot as _faint
from . import _baseboard_face as _face
from . import _farther_foot as _far
from . import _foot_search as _foot
from . import _foot_gamma as _gamma
from . import _wall_crossing as _cross
from . import _wall_order as _ord
from . import _floor_only as _fo

#: numeric fields that may be 0 (every other one must be positive)
_ZERO_FIELDS = ("baseboard_depth", "blur_sigma", "min_gradient", "min_distance",
                "min_confidence", "min_bound_run_m", "min_confidence_boundary_only",
                "min_top_prominence", "max_clipped_candidates")
_BOOL_FIELDS = ("require_top_edge", "use_top_edge", "fit_top_edge", "near_relaxed",
                "keep_apart_duplicates", "edge_on_tops",
                "occlusion_evidence", "order_evidence", "order_colour", "top_refine",
                "crossing_evidence", "foot_search", "colour_retry", "surface_evidence",
                "farther_evidence", "edge_foot", "clip_far_edges", "floor_only_evidence")
#: counts (whole numbers: they cap lists and slices)
_INT_FIELDS = ("max_hypotheses", "max_candidates", "max_clipped_candidates", "max_verify",
               "refine_iterations")


@dataclass(frozen=True)
class WallParams:
    """Parameters of :func:`detect_wall`; SI units (metres, radians unless ``_deg``).

    Attributes
    ----------
    baseboard_depth : float
        How far the baseboard's front face stands in front of the wall plane (0.015 m;
        real baseboards 0.010–0.020 m).  The detector measures the floor line of the
        front face and moves the plane back by this much.
    min_baseboard_height, max_baseboard_height : float
        Range of the baseboard's top edge above the floor searched in verification
        (0.04–0.20 m; common trim is 2.5–7 in, 6–18 cm).
    use_top_edge : bool
        Look for the baseboard's top edge as supporting evidence (default True); off,
        walls come from the floor–wall boundary alone.
    require_top_edge : bool
        Reject floor lines without a verified top edge (default False: the boundary
        alone is accepted when its plane above is free of floor texture).
    candidate_scale : float
        Candidate lines are found on the band downscaled by this factor (0.5).
    max_texture_ratio : float
        A candidate whose plane above the line (wall side) has a median gradient at
        least this fraction of the floor's in front of it, the floor being textured
        (median at least twice the sensor noise), is floor continuing past a seam, a
        card's edge or a shadow, not a wall (0.8): rejected without a baseboard top,
        down-weighted with one.
    texture_max_oblique_deg : float
        The texture test above abstains on a candidate whose plane is seen more than
        this far off square (55°, as the occlusion evidence's anisotropy test): a wall
        looked along has its paint foreshortened into a strong gradient (ratio 2.3 on
        a bare wall at 85° over a mottled floor), and the floor "in front" of a wall
        0.16 m beside the camera is mostly behind it.  Such a wall is accepted or
        rejected by the occlusion, order and crossing evidence, which read any angle.
    max_hypotheses : int
        Wall hypotheses scored and returned, best first (4).
    min_run_boundary_only_m : float
        A wall accepted on its boundary alone (no top edge) needs a seen extent this
        long on the floor (1.0 m): a card or a rug on the floor, a plank's edge, are
        shorter.
    max_range : float
        Floor points farther than this from the camera (horizontally) are ignored (6 m):
        beyond it a pixel spans several centimetres of floor.
    min_distance : float
        A floor line must pass at least this far from the camera's foot (0.05 m);
        vertical 3-D edges back-project to lines through the foot.
    min_edge_px : float
        Shortest oriented edge that seeds a candidate (15 px).
    collinear_px, collinear_deg : float
        Edges within this distance (px) of a seed's image line and this angle are one
        candidate line (2 px, 3°).
    max_candidates : int
        Candidate lines sensed, longest first (12).
    max_verify : int
        Candidates with the best-supported bottom lines that get the top-edge
        verification (6).
    blur_sigma : float
        Gaussian pre-blur (px) before the Sobel gradient (1.0).
    min_gradient : float
        Absolute floor of the support threshold, gray levels per pixel (1.0).
    noise_factor : float
        The support threshold is this many times the image's median gradient magnitude,
        a robust noise level (5.0), but at least ``min_gradient``.
    canny_noise_factor : float
        Canny's high threshold for the candidate edges is this many times the median
        gradient magnitude (8.0; the low threshold a third of it), at least
        ``min_gradient``: thresholds follow the image's exposure and noise.
    alignment_deg : float
        A supporting gradient points within this angle of the line normal (30°).
    search_px : float
        Half-width of the across-line search in the primed line search (3 px); the
        first refinement round reaches twice as far to the floor side.
    gap_px : float
        Gaps in the support along a line up to this long are bridged (30 px: a
        tracking ball, a cable, a chair leg).
    min_run_px : float
        Shortest supported run of the bottom line (60 px).
    min_run_m : float
        Shortest supported run of the bottom line on the floor (0.25 m).
    min_bottom_fraction : float
        Fraction of the run's samples that must support it (0.6).
    min_step_ratio : float
        The bottom line must be a step edge: the mean intensity 3–5 px either side of it
        differs by at least this many times its peak gradient (1.0 px; a blurred step
        gives ~3.5, a thin seam or grout line ~0).
    min_top_fraction : float
        Fraction of the extent that must support the best top-edge height (0.5).
    top_refine : bool
        Where no top edge stands parallel to the candidate bottom line, it is searched
        parallel to the line the boundary's sub-pixel ridge points support (a robust
        fit within ``search_px``; True): a line is *supported* within ``search_px`` (3
        px), so a candidate can be tilted by that much against the boundary it stands
        for -- under a 1-px blur or sensor noise the best-supported of near-duplicate
        candidates often is -- and a top edge parallel to the true boundary then
        crosses the hypothesised lines and is voted for by few samples (the ridge
        tolerance is 1 px).  One more line, the one the data support: searching the
        lines 2 px either side at either end instead (8 more) found baseboards on
        plank floors (walls 84: 15 -> 18 of 24 no-wall images with a wall).
    min_top_prominence : float
        A baseboard's face is flat: a top edge found by the vote must stand above the
        gradient across the face just below it (2-5 px toward the foot) by this many
        times the support threshold, as a median along the extent (0.5; 0 turns the
        test off).  On a wall without a baseboard seen nearly edge-on (85°) the wall's
        own shading ramps up toward the foot, the vote finds a "top" in the ramp
        (the gradient below it as strong as at it: prominence about 0) and the plane
        was put ``baseboard_depth`` behind the foot, 17 cm along the wall at the
        outlet; real tops on the synthesized sets gave 1.0 or more.  Faces narrower
        than 5 px in the image are not tested (:func:`_face_prominence`).
    edge_on_tops : bool
        With the order evidence, on a plane seen edge-on (``texture_max_oblique_deg``),
        a boundary-only candidate of the opposite polarity lying where a nearer
        boundary-only candidate's baseboard top would be is that top, unverified
        (:func:`_drop_unverified_tops`; True).
    keep_apart_duplicates : bool
        Two supported candidates within 1.5° and 3 cm on the floor are one line sensed
        twice and only the better supported is kept -- unless they are two edges of
        one polarity, each supported on its own line where their images lie more than
        ``2 search_px`` apart (:func:`_two_edges`; True): then the nearer is kept, as
        nothing of a wall lies nearer than its foot.  A wall looked along (85°, 0.15 m
        away) has its baseboard's foot and the lines on its face and top 2-3 cm apart
        on the floor, 3 px apart in the image at the far end and 11 px at the near
        one, and the better-supported top was kept as the foot (the plane 2.3 cm
        behind, the outlet 23 cm along the wall).
    min_separation_px : float
        A hypothesised top edge closer than this to the bottom line in the image cannot
        be told from it and gets no vote (2.5 px).
    floor_peak_ratio : float
        In refinement the bottom line takes, at each sample, the gradient peak nearest the
        floor among those at least this fraction of the strongest one in the search
        window (0.4): the floor–baseboard boundary, not the chamfer above it.
    floor_valley_ratio : float
        ... provided the profile between it and the strongest peak stays above this
        fraction of the strongest (0.25): one blurred edge structure, not a separate
        seam or shadow on the floor in front of the baseboard.
    height_step : float
        Height step of the top-edge vote (0.001 m).
    refine_search_px : float
        Half-width of the across-line ridge search in refinement (2 px).
    loss_scale_px : float
        Scale of the robust (soft-L1) loss of the line fit (0.5 px).
    refine_iterations : int
        Ridge-collection / fit rounds (2).
    fit_top_edge : bool
        Fit the plane to the bottom and top lines jointly (they share a vanishing
        point).  Off by default: the top edge is a composite of chamfer, cap and caulk
        lines whose mix changes along the wall, and on the synthesized protocol it
        biased the yaw (median 0.04° joint vs 0.01° bottom-only); the top edge still
        verifies the wall and gives the height.
    merge_px : float
        When the baseboard's face is narrower than this in the image (5 px) its bottom
        and top edges blur together; the result says so (``details["merged"]``) and
        ``distance_sigma`` includes half the bottom/top ambiguity.
    near_rho_m, near_yaw_deg : float
        Reach of the primed search ``detect_wall(near=pose)`` around the given plane:
        ±0.10 m in distance (an unbound plate's range is a few centimetres short,
        issue 13) and ±3° in yaw.
    near_relaxed : bool
        With ``near=``, a supported line in the window is taken as the plate's wall
        without the tests made for lines found bottom-up (the baseboard-top ambiguity,
        floor texture above it, the 1 m run of a boundary-only wall): the plate is
        re-found on the line afterwards (default True).  Room clutter (furniture in
        front of the wall, textured paint) fails those tests on the true wall.
    occlusion_evidence : bool
        A candidate that would rank first must hide the floor behind it
        (:mod:`bpcsp.detectors._wall_evidence`; default True).
    order_evidence : bool
        A wall hides all the floor behind it and objects stand in front of walls
        (:mod:`bpcsp.detectors._wall_order`; default True): a candidate with a
        repeating family of parallel floor lines behind it is rejected, and one that
        would hide a farther accepted candidate seen beyond its own ends is demoted
        below it (into ``details["rejected"]``).  Not applied to the primed ``near=``
        search.
    order : OrderParams
        The order evidence's own parameters (:class:`bpcsp.detectors._wall_order.OrderParams`).
    order_colour : bool
        The order evidence's colour tests (default True): the surface just in front of a
        foot has the floor's chromaticity, not its wall's, and a strip of floor colour
        behind a nearer line shows it lies on the floor.  Off, only the geometry decides.
    crossing_evidence : bool
        With the order evidence: a candidate with straight segments of the floor's
        crossing lines seen just behind it (floor past it, where a wall would hide it)
        is rejected (:mod:`bpcsp.detectors._wall_crossing`; default True).
    crossing : CrossingParams
        Its parameters (:class:`bpcsp.detectors._wall_crossing.CrossingParams`).
    min_bound_run_m : float
        :func:`detect_wall` reports no wall when its best hypothesis's foot is seen
        over less floor than this (0.6 m; 0 turns it off): a box's, a table's or a
        chair's front edge is 0.3-0.6 m long and stands on the floor as a wall's foot
        does, so a foot seen only that long cannot be told from it (on four room sets
        4 true and 29 wrong walls bound had shorter runs).  Not applied
        to the primed ``near=`` search (a plate found on the wall votes for it).
    min_confidence_boundary_only : float
        ... and when its best hypothesis has no baseboard top verified above it and a
        confidence below this (0.5; 0 turns it off), on a plane seen within
        ``order.max_oblique_deg`` of square: seen from the front a boundary-only line
        is as often a baseboard's top or a line on the wall behind furniture as a
        foot (on five sets, boundary-only walls at 0/45° below 0.5: 3 true, 12 wrong).
        Seen obliquely the protocol's own walls are boundary-only at 0.37-0.39.
    min_confidence : float
        :func:`detect_wall` reports no wall when its best hypothesis's confidence is
        below this (0.35; 0 turns it off): a wrong wall misleads the search, no wall
        lets it fall back to the unbound space.  On the synthesized rooms (seed 3) 8
        of 9 walls found below 0.35 were wrong; the protocol's boundary-only walls at
        85° and 2.25 m score 0.37-0.39.  Not applied to the primed ``near=`` search;
        :func:`detect_walls` still lists every hypothesis.
    colour_retry : bool
        When the gray frame binds no wall, or a boundary-only one (and without
        ``near``), rerun the search on the frame's two chroma channels ``Y ±
        colour_gain * c`` (:mod:`bpcsp.detectors._colour_boundary`: a foot between
        surfaces of one gray level and different colour): without a wall, bind the
        most confident wall they give; with a boundary-only one, replace it by a wall
        of the channels whose verified baseboard top is that line (on).
    colour_gain : float
        Gray levels added per gray level of chroma along the band's principal chroma
        axis (2.0; 1 and 3 bound 3 and 1 fewer true walls on the held-out walls of seed 21).
    colour_min_eta, colour_min_layered : float
        No retry unless the band's chroma splits in two colours (between-class share of
        the variance >= 0.8; one normal cluster gives 0.64, the bare floors of the
        synthesized sets 0.55-0.73) one above the other (top quarter minus bottom
        quarter of the band's rows in one class >= 0.25; a card on the floor 0.11 at
        most): a surface standing behind the floor.
    surface_evidence : bool
        A candidate is not a wall when its plane 5-55 cm up is seen with the colour of
        the floor in front of it (:mod:`bpcsp.detectors._wall_surface`: a seam's or a
        card's edge, floor on both sides; abstains over a gray floor); on.
    farther_evidence : bool
        No wall is bound where a farther floor boundary is seen behind the best
        hypothesis, supported as much as it and where its wall would hide it
        (:mod:`bpcsp.detectors._farther_foot`: the foot is the farthest floor boundary;
        the hypotheses stay for the target's vote); on.
    farther : FartherParams
        That test's parameters.
    clip_far_edges : bool
        A long edge of the band with one end beyond ``max_range`` (a wall's foot seen
        along the wall, running to the corner near the horizon) is cut to its part
        within range, not dropped; on.  A frame with such edges gets up to
        ``max_clipped_candidates`` (3) more candidates after the ``max_candidates`` of
        the edges wholly in range (not displacing any): the next best supported lines
        of all the edges, cut ones included -- in-range lines past the cap may be among
        them (measured: they found true walls too, held walls seed 98 darkwall 85°) --
        each supported over at least
        ``min_clipped_px`` in range (200 px: the edge-on feet and the 45° feet these
        recovered on held-out walls had 339-683 px; the cut lines that displaced or
        outranked true walls on wide 120, rooms 96 and protocol 600 63-117 px).
    edge_foot : bool
        Seen edge-on, a bound line with a supported line below it where its baseboard's
        foot would be is that baseboard's top: the foot below is bound instead, or no
        wall (:mod:`bpcsp.detectors._edge_foot`); on.
    edge : EdgeFootParams
        That test's parameters.
    faint : FaintFootParams
        A boundary-only best seen near square whose baseboard's foot, below it, is a
        step too faint for the line search (seen averaged along the run, with a face
        free of the floor's texture between them) is that baseboard's top: the foot is
        bound instead (:mod:`bpcsp.detectors._faint_foot`); on (``faint.enabled``).
    face : FaceParams
        A boundary-only best seen near square with a baseboard's face below it (a
        parallel step where its foot would be, the face between smoother than the
        floor, no cap needed) is that baseboard's top: no wall, the hypotheses kept
        (``face.rebind``: the foot bound instead when it verifies; off)
        (:mod:`bpcsp.detectors._baseboard_face`); on (``face.enabled``).
    evidence : EvidenceParams
        The occlusion evidence's thresholds, their soft bands and whether a ranking in
        doubt binds no wall (:class:`bpcsp.detectors._wall_evidence.EvidenceParams`,
        :mod:`bpcsp.detectors._wall_doubt`).
    floor_only_evidence : bool
        The line that would be the wall must show a wall above it: its plane in view
        and a surface there that is not the floor's colour and brightness (a receding
        seam, a grout line, a card's far edge have floor on both sides;
        :mod:`bpcsp.detectors._floor_only`); on.
    floor_only : FloorOnlyParams
        That test's parameters.
    search_scale : float
        1 (default): the hypotheses are searched on the frame; 0.5: on the frame halved
        (``cv2.resize`` INTER_AREA, the camera's intrinsics halved, every pixel-unit
        parameter halved: :mod:`bpcsp.detectors._wall_pyramid`), and only the bound
        hypothesis is refined on the full frame.  Not applied to ``near=``.
    foot_gamma : FootGammaParams
        The refinement's last round takes the foot's ridge points in linear light (the
        camera's tone curve undone, ``gamma`` 2.2) on walls seen at least
        ``min_oblique_deg`` (60) off square, where a millimetre of plane error moves a
        plate centimetres along the wall (:mod:`bpcsp.detectors._foot_gamma`).
    """

    baseboard_depth: float = 0.015
    min_baseboard_height: float = 0.04
    max_baseboard_height: float = 0.20
    use_top_edge: bool = True
    require_top_edge: bool = False
    candidate_scale: float = 0.5
    max_texture_ratio: float = 0.8
    texture_max_oblique_deg: float = 55.0
    max_hypotheses: int = 4
    min_run_boundary_only_m: float = 1.0
    max_range: float = 6.0
    min_distance: float = 0.05
    min_edge_px: float = 15.0
    collinear_px: float = 2.0
    collinear_deg: float = 3.0
    max_candidates: int = 12
    max_clipped_candidates: int = 3
    min_clipped_px: float = 200.0
    max_verify: int = 6
    blur_sigma: float = 1.0
    min_gradient: float = 1.0
    noise_factor: float = 5.0
    canny_noise_factor: float = 8.0
    alignment_deg: float = 30.0
    search_px: float = 3.0
    gap_px: float = 30.0
    min_run_px: float = 60.0
    min_run_m: float = 0.25
    min_bottom_fraction: float = 0.6
    min_step_ratio: float = 1.0
    min_top_fraction: float = 0.5
    top_refine: bool = True
    min_top_prominence: float = 0.5
    edge_on_tops: bool = True
    keep_apart_duplicates: bool = True
    min_separation_px: float = 2.5
    floor_peak_ratio: float = 0.4
    floor_valley_ratio: float = 0.25
    height_step: float = 0.001
    refine_search_px: float = 2.0
    loss_scale_px: float = 0.5
    refine_iterations: int = 2
    fit_top_edge: bool = False
    merge_px: float = 5.0
    near_rho_m: float = 0.10
    near_yaw_deg: float = 3.0
    near_relaxed: bool = True
    occlusion_evidence: bool = True
    order_evidence: bool = True
    min_confidence: float = 0.35
    min_bound_run_m: float = 0.6
    min_confidence_boundary_only: float = 0.5
    order: _ord.OrderParams = field(default_factory=_ord.OrderParams)
    order_colour: bool = True
    crossing_evidence: bool = True
    crossing: _cross.CrossingParams = field(default_factory=_cross.CrossingParams)
    foot_search: bool = False
    foot: _foot.FootParams = field(default_factory=_foot.FootParams)
    colour_retry: bool = True
    colour_gain: float = 2.0
    colour_min_eta: float = 0.8
    colour_min_layered: float = 0.25
    surface_evidence: bool = True
    farther_evidence: bool = True
    farther: _far.FartherParams = field(default_factory=_far.FartherParams)
    edge_foot: bool = True
    clip_far_edges: bool = True
    edge: _edge.EdgeFootParams = field(default_factory=_edge.EdgeFootParams)
    faint: _faint.FaintFootParams = field(default_factory=_faint.FaintFootParams)
    face: _face.FaceParams = field(default_factory=_face.FaceParams)
    evidence: _ev.EvidenceParams = field(default_factory=_ev.EvidenceParams)
    floor_only_evidence: bool = True
    floor_only: _fo.FloorOnlyParams = field(default_factory=_fo.FloorOnlyParams)
    search_scale: float = 1.0
    foot_gamma: _gamma.FootGammaParams = field(default_factory=_gamma.FootGammaParams)

    def __post_init__(self):
        nested = {"order": _ord.OrderParams, "crossing": _cross.CrossingParams,
                  "edge": _edge.EdgeFootParams, "farther": _far.FartherParams,
                  "foot": _foot.FootParams, "faint": _faint.FaintFootParams,
                  "face": _face.FaceParams, "foot_gamma": _gamma.FootGammaParams,
                  "evidence": _ev.EvidenceParams, "floor_only": _fo.FloorOnlyParams}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in nested:
                if not isinstance(v, nested[f.name]):
                    raise InputError(f"expected {nested[f.name].__name__}, got {v!r}",
                                     field=f.name)
                continue
            if f.name in _BOOL_FIELDS:
                if not isinstance(v, bool):
                    raise InputError(f"expected true or false, got {v!r}", field=f.name)
                continue
            if f.name in _INT_FIELDS and (isinstance(v, bool) or not isinstance(v, Integral)):
                raise InputError(f"expected a whole number, got {v!r}", field=f.name)
            require_number(v, f.name, allow_zero=f.name in _ZERO_FIELDS)
        if self.min_baseboard_height >= self.max_baseboard_height:
            raise InputError("min_baseboard_height must be below max_baseboard_height",
                             field="min_baseboard_height")
        if self.search_scale not in (0.5, 1.0):
            raise InputError(f"expected 0.5 or 1, got {self.search_scale!r}",
                             field="search_scale")
        if self.candidate_scale > 1:
            raise InputError(f"expected a factor in (0, 1], got {self.candidate_scale!r}",
                             field="candidate_scale")
        for name in ("min_bottom_fraction", "min_top_fraction"):
            if getattr(self, name) > 1:
                raise InputError(f"expected a fraction in [0, 1], got {getattr(self, name)!r}",
                                 field=name)
