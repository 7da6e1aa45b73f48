"""Wall detection from one image and the known floor (DESIGN.md §5, "Search").

The floor is base_link's z = 0 plane and the camera pose in base_link is known, so
every image point below the horizon back-projects to one floor point, and an image
line below the horizon maps to a line on the floor.  A wall standing on the floor
meets it in such a line (the floor–wall boundary, or the foot of the baseboard's face);
a baseboard adds a second line, its top edge, a horizontal line at an unknown height h
on the same vertical plane.  The boundary alone is enough to find the wall; the top
edge, when there is one, is supporting evidence.  The detector is prime/sense applied
to lines, top-down wherever it can be:

1. **Band.**  The camera pose fixes where the floor within ``max_range`` can appear in
   the image: rows outside that band (plus the height of a baseboard above its far
   end) are never looked at.  The gradient (Gaussian pre-blur, Sobel, gray levels per
   pixel) and the smoothed intensity are computed on the band only, the gradient as
   one 2-channel image so that one ``cv2.remap`` samples both components.
2. **Candidates.**  Long straight edges of the band downscaled by ``candidate_scale``
   (:func:`~bpcsp.features.extract_oriented_edges` without refinement, Canny thresholds
   set from the band's own gradient noise), grouped into collinear image lines whose
   endpoints lie on the floor; each group back-projects to a candidate floor line
   (normal toward the camera; lines through the camera's foot, i.e. vertical edges,
   dropped).
3. **Primed line search (bottom), all candidates in one batch.**  Every candidate floor
   line is projected into the image at 2 px steps over its visible length, and the
   gradient across it (±``search_px``, one sign) is sampled for all candidates in one
   remap.  A sample supports the line when the across-line gradient is above the
   noise threshold and aligned with the line's normal; supported samples separated
   by gaps of at most ``gap_px`` form runs, the longest is the seen extent of the
   wall's foot.  It must be a step edge, not a thin seam.
4. **Hypotheses.**  The best-supported candidates are scored by evidence a floor seam,
   a shadow or a box's edge lacks (see :class:`WallHypothesis`): support along the
   line, continuity across the frame, a plane above it free of floor texture, and the
   baseboard's top edge where there is one (horizontal lines on the candidate's
   vertical plane at every height in [``min_baseboard_height``,
   ``max_baseboard_height``] are primed and sensed; a sample votes for h where the
   gradient across that line is a ridge).  They are ranked; the best one is refined
   and returned, the rest are its ``alternatives``.  :func:`detect_walls` returns them
   all as a list.  A candidate that would rank first must also hide the floor behind
   it (``occlusion_evidence``, :mod:`bpcsp.detectors._wall_evidence`: the floor's lines
   do not continue across it, no receding floor texture just behind it, its extent
   not ending inside the frame at both ends); the ones that fail are in
   ``details["rejected"]`` with the reason, and when all fail there is no wall.
   With ``order_evidence`` (:mod:`bpcsp.detectors._wall_order`) the floor's parallel
   seams must not go on behind it as a regular family, a nearer candidate that would
   hide a farther one seen beyond its own ends is demoted below it (objects stand in
   front of walls), a line whose front has its wall's colour is a line on a wall, and
   a candidate where another's baseboard top lies is that top; below
   ``min_confidence`` no wall is reported.
5. **Refinement.**  Sub-pixel ridge points (parabolic peak of the aligned gradient
   along the line normal) along the whole bottom line, taking at each sample the peak
   nearest the floor among those of one blurred edge structure (the floor–baseboard
   boundary, not the brighter chamfer above it), and the wall's floor line is fitted
   to them by a robust (soft-L1, iteratively reweighted) total-least-squares line on
   the undistorted image plane, whose plane through the camera centre meets the
   floor in the wall's foot (closed form).  The baseboard height is fitted to the top
   edge's ridge points.  Two rounds.

Which edge is measured
    The floor–baseboard boundary, i.e. the bottom of the baseboard's *front face*, or
    the floor–wall boundary where there is no baseboard.  The wall plane lies
    ``baseboard_depth`` behind a found baseboard's face (default 15 mm; real
    baseboards protrude 10–20 mm, so the default costs at most ±5 mm of distance on an
    unknown one); a wall accepted on its boundary alone is not moved back.

Wall frame (DESIGN.md §2)
    X is the wall normal pointing into the room (toward the camera), Z up, Y = Z × X;
    the origin lies on the wall's front plane at floor height.  Its position *along* the
    wall is a convention, not a measurement: it is the point of the floor–wall line
    below where the camera's optical axis meets the wall plane, clamped to the seen
    extent of the boundary (the middle of the extent when the axis does not meet the
    plane in front of the camera).  Compare walls by their plane only (yaw and the
    distance of the plane from the camera), e.g. with
    :func:`bpcsp.evaluate._wall_measure.wall_errors`.

API (for the hierarchical search)
    ``detect_wall(image, camera, camera_in_base, *, params=None) -> WallResult``: the
    best hypothesis, refined, truthy with ``pose`` (the wall frame in base_link),
    ``confidence`` in [0, 1], ``reason`` / ``accepted_because`` ("boundary only",
    "boundary + baseboard"), ``alternatives`` (the other :class:`WallHypothesis`, best
    first; ``hypotheses`` = the result's own + the alternatives), ``distance``,
    ``baseboard_height`` (NaN without a top edge), sigmas and the measured lines; falsy
    with the ``reason`` when there is no wall.
    ``detect_walls(...) -> list[WallHypothesis]``: the same ranking without the
    refinement ([] when there is no wall).  Each hypothesis has ``pose``,
    ``distance``, ``confidence``, ``quality``, ``evidence`` (the ranking key),
    ``reason`` and the evidence ``terms``.
    A search binds ``result.pose`` when ``result.confidence`` is high (on the
    protocol, walls with a found baseboard score 0.8–1.0, walls from the boundary
    alone 0.3–0.75, and two comparable walls in view halve it), tries the
    alternatives next, and falls back to the unbound pose space when no hypothesis is
    clearly best.

Cost and caching
    The band rows (step 1) depend only on the camera, the params and the camera pose:
    a frame whose camera and params are the previous cold frame's and whose pose is
    within 1e-4 m / 1e-5 (quaternion components) of it reuses them (a one-entry cache;
    ``details["band_rows_cached"]`` says whether a frame hit it).  Nothing else is
    reused across frames.  The hot paths avoid numpy's per-call overhead where it
    costs without changing a value (tests/test_wall_fast.py compares each against the
    computation it replaced): the pinhole projection inline, one (N, N) membership
    array for the candidate grouping, the band image shifted in place, percentiles and
    medians from one partition / sort.

``bpcsp measure-wall DIR`` (implemented in
:mod:`bpcsp.evaluate._wall_measure`) runs the detector on a data set written by
:func:`bpcsp.synth.write_dataset` and prints the fraction of images (with the boundary
in view) whose wall plane is within 2 cm and 1°.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace

import cv2
import numpy as np

from ..errors import InputError, require_number
from ..features import extract_oriented_edges, order_statistics, sample_image, to_gray
from ..geometry import Camera, Pose
from ..io import wall_record
from . import _colour_boundary as _colour
from . import _foot_search as _foot
from . import _farther_foot as _far
from . import _edge_foot as _edge
from . import _wall_evidence as _ev
from . import _wall_surface as _surf
from . import _wall_order as _ord
from . import _wall_crossing as _cross

__all__ = ["WallParams", "WallResult", "WallHypothesis", "detect_wall", "detect_walls",
           "floor_past"]

#: numeric fields that may be 0 (every other one must be positive)
_ZERO_FIELDS = ("baseboard_depth", "blur_sigma", "min_gradient", "min_distance",
                "min_confidence", "min_bound_run_m", "min_confidence_boundary_only",
                "min_top_prominence")
_BOOL_FIELDS = ("require_top_edge", "use_top_edge", "fit_top_edge", "near_relaxed",
                "keep_apart_duplicates", "edge_on_tops",
                "occlusion_evidence", "order_evidence", "order_colour", "top_refine",
                "crossing_evidence", "foot_search", "colour_retry", "surface_evidence",
                "farther_evidence", "edge_foot")
#: Camera.pinhole's nearest depth (points nearer or behind project to NaN); _View.project
#: inlines that projection and tests/test_wall_fast.py compares the two
_MIN_DEPTH = 1e-3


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
        When the gray frame binds no wall (and without ``near``), rerun the search on
        the frame's two chroma channels ``Y ± colour_gain * c``
        (:mod:`bpcsp.detectors._colour_boundary`: a foot between surfaces of one gray
        level and different colour) and bind the most confident wall they give (on).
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
    edge: _edge.EdgeFootParams = field(default_factory=_edge.EdgeFootParams)

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "order":
                if not isinstance(v, _ord.OrderParams):
                    raise InputError(f"expected OrderParams, got {v!r}", field=f.name)
                continue
            if f.name == "crossing":
                if not isinstance(v, _cross.CrossingParams):
                    raise InputError(f"expected CrossingParams, got {v!r}", field=f.name)
                continue
            if f.name == "edge":
                if not isinstance(v, _edge.EdgeFootParams):
                    raise InputError(f"expected EdgeFootParams, got {v!r}", field=f.name)
                continue
            if f.name == "farther":
                if not isinstance(v, _far.FartherParams):
                    raise InputError(f"expected FartherParams, got {v!r}", field=f.name)
                continue
            if f.name == "foot":
                if not isinstance(v, _foot.FootParams):
                    raise InputError(f"expected FootParams, got {v!r}", field=f.name)
                continue
            if f.name in _BOOL_FIELDS:
                if not isinstance(v, bool):
                    raise InputError(f"expected true or false, got {v!r}", field=f.name)
                continue
            require_number(v, f.name, allow_zero=f.name in _ZERO_FIELDS)
        if self.min_baseboard_height >= self.max_baseboard_height:
            raise InputError("min_baseboard_height must be below max_baseboard_height",
                             field="min_baseboard_height")
        if self.candidate_scale > 1:
            raise InputError(f"expected a factor in (0, 1], got {self.candidate_scale!r}",
                             field="candidate_scale")
        for name in ("min_bottom_fraction", "min_top_fraction"):
            if getattr(self, name) > 1:
                raise InputError(f"expected a fraction in [0, 1], got {getattr(self, name)!r}",
                                 field=name)


@dataclass(frozen=True, eq=False)
class WallHypothesis:
    """One candidate wall, scored by evidence a floor seam or a box's edge lacks.

    Attributes
    ----------
    pose : Pose
        The wall frame in base_link (as :attr:`WallResult.pose`).  Only the best
        hypothesis (the one :func:`detect_wall` returns) is refined on sub-pixel ridge
        points; the others carry the pose of their candidate line (edge fit plus
        the primed line search; typically within 1–2 cm and 0.5°).
    distance : float
        Horizontal distance from the camera centre to the wall plane, metres.
    confidence : float
        In [0, 1]: ``quality`` times the separation from the strongest *other* wall
        (``1 - 0.5 * evidence_2 / evidence_1``; the baseboard top edge of the same wall
        and near-duplicate lines are not other walls).
    quality : float
        In [0, 1], the product of the evidence terms: ``bottom_fraction`` (support
        along the seen extent), ``continuity`` (seen extent over the line's visible
        length in the image, counted fully from 60 % or when the extent ends at a
        vertical edge on the wall's plane: a corner, the wall's end, a casing), the
        texture term (1 when the
        plane above the line is at most half as textured as the floor in front of it,
        falling to 0.25 at ``max_texture_ratio``; measured only where no top edge was
        seen, 1 otherwise) and the baseboard term
        ``0.75 + 0.25 * top_fraction``.
    evidence : float
        Ranking key: supported length (px) × continuity × (1 + 2 top_fraction) ×
        texture term.
    reason : str
        "boundary only" or "boundary + baseboard".
    terms : dict
        The evidence terms: ``bottom_fraction, continuity, corners (ends of the extent
        at a vertical edge), texture_ratio, top_fraction,
        supported_px, run_m, step_ratio`` and ``baseboard_height`` (NaN without one).
    """

    pose: Pose
    distance: float
    confidence: float
    quality: float
    evidence: float
    reason: str
    terms: dict = field(default_factory=dict, repr=False)

    @property
    def yaw(self) -> float:
        """Yaw of the wall frame in base_link, radians."""
        return float(self.pose.euler[0])

    def to_dict(self) -> dict:
        return {"frame": "base_link", **self.pose.to_dict(), "distance_m": float(self.distance),
                "yaw_deg": float(np.degrees(self.yaw)), "confidence": float(self.confidence),
                "quality": float(self.quality), "reason": self.reason,
                **{k: float(v) for k, v in self.terms.items()}}


@dataclass(frozen=True, eq=False)
class WallResult:
    """Outcome of :func:`detect_wall`; falsy (``pose is None``) with a ``reason``.

    Attributes
    ----------
    pose : Pose or None
        The wall frame in base_link (X the normal toward the camera, Z up, origin on
        the wall plane at floor height, see the module notes for its place along Y).
    score : float
        Mean support of the bottom and top lines over the seen extent, in [0, 1].
    reason : str
        Why the wall was accepted ("boundary only", "boundary + baseboard") or why no
        wall was found.
    confidence : float
        In [0, 1] (see :attr:`WallHypothesis.confidence`); 0 when no wall was found.
    alternatives : tuple of WallHypothesis
        The other hypotheses considered, best first (the chosen one is
        ``hypotheses[0]``).
    distance : float
        Horizontal distance from the camera centre to the wall plane, metres.
    baseboard_height : float
        Estimated height of the baseboard's top edge above the floor, metres (NaN when
        accepted on the boundary alone).
    bottom_line_px, top_line_px : (2, 2) ndarray
        Endpoints (pixels) of the measured floor–wall line and top edge over the seen
        extent (``top_line_px`` None without a top edge).
    extent_base : (2, 3) ndarray
        The two ends of the seen part of the wall's floor line, in base_link.
    yaw_sigma, distance_sigma : float
        One-sigma uncertainties of yaw (rad) and distance (m) from the fit.
    rms_px : float
        RMS residual of the ridge points used by the fit (robust inliers).
    n_points : int
        Ridge points used (bottom + top).
    n_candidates : int
        Candidate lines that were sensed.
    timing_ms : float
    """

    pose: Pose | None
    score: float = 0.0
    reason: str = ""
    confidence: float = 0.0
    alternatives: tuple = ()
    distance: float = float("nan")
    baseboard_height: float = float("nan")
    bottom_line_px: np.ndarray | None = None
    top_line_px: np.ndarray | None = None
    extent_base: np.ndarray | None = None
    yaw_sigma: float = float("nan")
    distance_sigma: float = float("nan")
    rms_px: float = float("nan")
    n_points: int = 0
    n_candidates: int = 0
    timing_ms: float = 0.0
    details: dict = field(default_factory=dict, repr=False)

    def __bool__(self) -> bool:
        return self.pose is not None

    @property
    def hypotheses(self) -> list:
        """All hypotheses, best first: this result's own, then the alternatives."""
        own = self.details.get("hypothesis")
        return ([own] if own is not None else []) + list(self.alternatives)

    @property
    def accepted_because(self) -> str | None:
        """Why the wall was accepted ("boundary only", "boundary + baseboard"); None
        when no wall was found."""
        return self.reason if self.pose is not None else None

    @property
    def pose_base(self) -> Pose | None:
        """The wall pose in base_link (what :meth:`SceneGraph.bind` reads)."""
        return self.pose

    @property
    def yaw(self) -> float:
        """Yaw of the wall frame in base_link, radians (NaN when not found)."""
        return float(self.pose.euler[0]) if self.pose is not None else float("nan")

    @property
    def normal(self) -> np.ndarray:
        """Unit wall normal in base_link, pointing into the room (toward the camera)."""
        if self.pose is None:
            return np.full(3, np.nan)
        return self.pose.rotation.as_matrix()[:, 0]

    def bind(self, graph, entity: str = "wall") -> None:
        """Bind the detected wall into a :class:`~bpcsp.constraints.SceneGraph`."""
        if self.pose is None:
            raise InputError(f"no wall to bind: {self.reason}", field="WallResult")
        graph.bind(entity, self.pose)

    def to_dict(self) -> dict:
        """The detection record (:func:`bpcsp.io.wall_record`: entity ``wall``, its floor
        line in ``corners_px``, ``confidence`` and ``accepted_because``) plus the fit's
        diagnostics and the alternatives; ``found: false`` and the ``reason`` when no
        wall was found."""
        if self.pose is None:
            return {"entity": "wall", "found": False, "reason": self.reason,
                    "timing_ms": self.timing_ms,
                    "rejected": list(self.details.get("rejected", ()))}
        return {**wall_record(self), "found": True, "reason": self.reason,
                "baseboard_height_m": float(self.baseboard_height),
                "top_line_px": (None if self.top_line_px is None
                                else np.asarray(self.top_line_px).tolist()),
                "yaw_sigma_deg": float(np.degrees(self.yaw_sigma)),
                "distance_sigma_m": float(self.distance_sigma),
                "rms_px": float(self.rms_px),
                "merged_edges": bool(self.details.get("merged", False)),
                "alternatives": [h.to_dict() for h in self.alternatives],
                "rejected": list(self.details.get("rejected", ())),
                "timing_ms": float(self.timing_ms)}


# --- geometry helpers ------------------------------------------------------------------
class _View:
    """Camera + pose in base_link: projection of base_link points (through
    :meth:`Camera.project_points`, distortion included), floor back-projection."""

    def __init__(self, camera: Camera, camera_in_base: Pose):
        self.camera = camera
        self.R = camera_in_base.rotation.as_matrix()      # optical -> base
        self.C = np.array(camera_in_base.xyz, float)
        self.c2 = self.C[:2]
        k = camera.K
        self._pinhole = None if camera.has_distortion else tuple(
            float(v) for v in (k[0, 0], k[0, 1], k[0, 2], k[1, 1], k[1, 2]))

    def to_cam(self, pts_base: np.ndarray) -> np.ndarray:
        return (pts_base - self.C) @ self.R

    def project(self, pts_base: np.ndarray) -> np.ndarray:
        """(..., 3) base_link points -> (..., 2) pixels, NaN behind the camera."""
        return self.project_cam(self.to_cam(pts_base))

    def project_cam(self, q: np.ndarray) -> np.ndarray:
        """(..., 3) camera-frame points -> (..., 2) pixels, NaN behind the camera (as
        :meth:`Camera.project_points`)."""
        if self._pinhole is None:
            return self.camera.project_points(q)
        # Camera.pinhole's arithmetic inline (the same values), without its input
        # checks and temporaries: this runs ~25 times per frame
        fx, skew, cx, fy, cy = self._pinhole
        z = q[..., 2]
        behind = z <= _MIN_DEPTH
        has_behind = bool(behind.any())
        if has_behind:
            z = np.where(behind, 1.0, z)
        uv = np.empty(q.shape[:-1] + (2,))
        u = fx * q[..., 0] / z
        if skew:
            u += skew * q[..., 1] / z
        uv[..., 0] = u + cx
        uv[..., 1] = fy * q[..., 1] / z + cy
        if has_behind:
            uv[behind] = np.nan
        return uv

    def rays_base(self, pixels: np.ndarray) -> np.ndarray:
        return self.camera.rays(pixels) @ self.R.T

    def floor_points(self, pixels: np.ndarray, max_range: float):
        """(..., 2) floor points (x, y) of pixels, and a validity mask (on the floor,
        in front of the camera, within ``max_range`` horizontally)."""
        r = self.rays_base(pixels)
        rz = r[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(rz < -1e-9, -self.C[2] / rz, np.nan)
        xy = self.c2 + t[..., None] * r[..., :2]
        ok = np.isfinite(t) & (np.hypot(xy[..., 0] - self.c2[0], xy[..., 1] - self.c2[1])
                               <= max_range)
        return xy, ok


def _line_points(view: _View, phi, rho, s, h=0.0) -> np.ndarray:
    """Points (..., 3) in base_link of the horizontal line at height ``h`` on the vertical
    plane whose floor line has normal angle ``phi`` (toward the camera) and distance
    ``rho`` from the camera's foot; ``s`` runs along it (Y of the wall frame).  All
    arguments broadcast."""
    c, sn = np.cos(phi), np.sin(phi)
    x = view.c2[0] - rho * c - s * sn
    y = view.c2[1] - rho * sn + s * c
    out = np.empty(np.broadcast_shapes(np.shape(x), np.shape(y), np.shape(h)) + (3,))
    out[..., 0], out[..., 1], out[..., 2] = x, y, h
    return out


#: Sense through the compiled kernels of :mod:`bpcsp.detectors._wall_kernels` (the same
#: values as the numpy code beside each call, which is their reference in the tests)
USE_KERNELS = True


def _kernels():
    """The compiled kernels (a module: numba is imported on the first frame, not with
    bpcsp), or None when the numpy reference is wanted."""
    if not USE_KERNELS:
        return None
    from . import _wall_kernels
    return _wall_kernels


#: columns of a compiled remap map (cv2.remap's maps stay below SHRT_MAX columns)
_REMAP_COLS = 16384


class _Band:
    """The image rows where the floor within range (and a baseboard on it) can appear:
    the Sobel gradient of the smoothed intensity (gray levels per pixel) as one
    2-channel image (int16 fixed point for 8-bit input), so one remap samples both
    components, and the smoothed intensity beside it (only the step-edge test samples
    it)."""

    def __init__(self, gray: np.ndarray, y0: int, y1: int, sigma: float):
        self.y0, self.y1 = y0, y1
        self.gray = gray[y0:y1]
        self.smoothed = None
        g = self.gray
        if sigma > 0:
            # 8-bit blur (fixed point, 4x less memory traffic than float); the Sobel of
            # it in float keeps the sub-gray-level slopes the ridge fit needs
            g = cv2.GaussianBlur(g, (0, 0), sigma) if g.dtype == np.uint8 else \
                cv2.GaussianBlur(g.astype(np.float32), (0, 0), sigma)
        kern = _kernels() if g.dtype == np.uint8 and min(g.shape) >= 2 else None
        self.kern = kern
        if kern is not None:
            # the branch below: OpenCV's Sobel, then one compiled pass for the shifts,
            # the interleaving and the subsample (the same values)
            gx, gy = cv2.spatialGradient(g)
            # the smoothed band and its Sobel, for the floor evidence's gradient
            # (_wall_evidence.FloorGradient reads its rows away from the band's edges)
            self.smoothed = (g, gx, gy)
            self.img, self.inten, gx, gy = kern.interleave_band(g, gx, gy)
            self.scale = np.array([1 / 128, 1 / 128], np.float32)
            self.iscale = np.float32(1 / 64)
        elif g.dtype == np.uint8:
            # one int16 pass for both Sobel derivatives (8x gray levels per pixel): a
            # 2-channel int16 image, half the bytes of float32, sampled (bilinear) by one
            # remap
            gx, gy = cv2.spatialGradient(g)
            self.smoothed = (g, gx, gy)
            # stored x16 (and the intensity x64: both below 2^15) so that remap's
            # rounding of the interpolated value costs at most 1/256 gray level;
            # shifted straight into the interleaved image (no temporaries, no merge)
            self.img = np.empty(g.shape + (2,), np.int16)
            np.left_shift(gx, 4, out=self.img[..., 0])
            np.left_shift(gy, 4, out=self.img[..., 1])
            self.inten = np.left_shift(g, 6, dtype=np.int16)
            self.scale = np.array([1 / 128, 1 / 128], np.float32)
            self.iscale = np.float32(1 / 64)
            gx = gx[::4, ::4].astype(np.float32) * 0.125
            gy = gy[::4, ::4].astype(np.float32) * 0.125
        else:
            self.kern = None
            gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
            gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
            self.img = cv2.merge([gx, gy])
            self.inten = g
            self.scale = self.iscale = None
            gx, gy = gx[::4, ::4].copy(), gy[::4, ::4].copy()
        # robust noise level: median gradient magnitude on a 1/16 subsample
        mag = cv2.magnitude(gx, gy)
        # the sensor's own share: in plain regions (a wall) the magnitude of Gaussian
        # noise is Rayleigh, whose median is 2.5x its 10th percentile
        p10, p50 = _percentiles(mag, (10, 50))
        self.noise, self.sensor = p50, 2.5 * p10

    def _remap(self, img: np.ndarray, xy: np.ndarray) -> np.ndarray:
        n = int(np.prod(np.shape(xy)[:-1]))
        if not 0 < n < 32767:
            return sample_image(img, xy, offset=(0.0, float(self.y0)))
        # sample_image's remap with the map as one row, without its copies
        q = np.array(xy, np.float32).reshape(1, n, 2)
        q[..., 1] -= np.float32(self.y0)
        return cv2.remap(img, q, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=0).reshape(np.shape(xy)[:-1] + img.shape[2:])

    def sample(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) [gx, gy] at full-image pixels ``xy`` (..., 2); 0 outside."""
        if self.kern is not None:
            shape = np.shape(xy)
            flat = np.ascontiguousarray(np.reshape(xy, (-1, 2)), dtype=float)
            return self.kern.remap_grad(self.img, self.y0, self.scale[0],
                                        flat).reshape(shape)
        v = self._remap(self.img, xy)
        return v * self.scale if self.scale is not None else v

    def intensity(self, xy: np.ndarray) -> np.ndarray:
        """(...) smoothed intensity at full-image pixels ``xy`` (..., 2); 0 outside."""
        v = self._remap(self.inten, xy)
        return v * self.iscale if self.iscale is not None else v

    def aligned(self, xy: np.ndarray, nrm: np.ndarray):
        """Signed gradient along ``nrm`` (..., 2) at ``xy`` (..., 2) and |gradient|."""
        g = self.sample(xy)
        gx, gy = g[..., 0], g[..., 1]
        return gx * nrm[..., 0] + gy * nrm[..., 1], np.sqrt(gx * gx + gy * gy)

    def across_grid(self, uv: np.ndarray, nrm: np.ndarray, offs: np.ndarray):
        """:meth:`across` at the grid ``uv[:, None] + offs[None, :, None] * nrm[:, None]``
        (a line search's samples, offsets ``offs`` along each point's normal): a (N, K)
        and g (N, K, 2)."""
        if self.kern is not None:
            # compiled map, cv2.remap, compiled reduction (the same values)
            nrm = np.ascontiguousarray(nrm, dtype=float)
            m = self.kern.grid_map(np.ascontiguousarray(uv, dtype=float), nrm,
                                   np.ascontiguousarray(offs, dtype=float), self.y0,
                                   _REMAP_COLS)
            return self.kern.across_from(self._remap_int(m), nrm, len(offs), self.scale[0])
        pts = uv[:, None, :] + offs[None, :, None] * nrm[:, None, :]
        return self.across(pts, nrm[:, None, :])

    def _remap_int(self, m: np.ndarray) -> np.ndarray:
        """cv2.remap of the int16 gradient image at a compiled map (rows, cols, 2)."""
        return cv2.remap(self.img, m, None, cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def aligned_grid(self, uv: np.ndarray, nrm: np.ndarray):
        """:meth:`aligned` of samples uv (H, S, 2) with one normal per column nrm (S, 2)."""
        if self.kern is None:
            return self.aligned(uv, nrm)
        m = self.kern.points_map(np.ascontiguousarray(uv.reshape(-1, 2), dtype=float),
                                 self.y0, _REMAP_COLS)
        return self.kern.aligned_from(self._remap_int(m), np.ascontiguousarray(nrm, dtype=float),
                                      uv.shape[0], self.scale[0])

    def across(self, xy: np.ndarray, nrm: np.ndarray):
        """The signed gradient of :meth:`aligned` and the samples (..., 2) it came from,
        for callers that need the magnitude at a few of the points only
        (:func:`_magnitude_at`)."""
        g = self.sample(xy)
        return g[..., 0] * nrm[..., 0] + g[..., 1] * nrm[..., 1], g


def _percentiles(a: np.ndarray, qs) -> list:
    """``np.percentile(a, qs)`` (the linear method, the same values) from
    single-kth partitions (:func:`bpcsp.features.order_statistics`), without
    percentile's overhead."""
    a = a.ravel()
    n = a.size
    vs = [(n - 1) * (q / 100) for q in qs]
    # the order statistics by single-kth partitions (numpy's with several kth is ~10x
    # slower; the same values)
    need = sorted({int(v) for v in vs} | {min(int(v) + 1, n - 1) for v in vs})
    part = dict(zip(need, order_statistics(a, need)))
    out = []
    for v in vs:
        i = int(v)
        t = v - i
        lo, hi = part[i], part[min(i + 1, n - 1)]
        d = float(hi - lo)                    # in the input's precision, as numpy's lerp
        out.append(float(hi) - d * (1 - t) if t >= 0.5 else float(lo) + d * t)
    return out


#: A frame whose camera pose is within these of a cached cold frame's (and whose
#: camera and params are the same) reuses its band rows, which depend on nothing else
#: (bpcsp.search's POSE_REUSE_M / POSE_REUSE_QUAT; 0.1 mm moves the band's edges by
#: well under a pixel, and the band has a 20 px margin)
_POSE_REUSE_M = 1e-4
_POSE_REUSE_QUAT = 1e-5
#: entries (camera key, xyz, quat, params, rows), most recent first: a batch from a few
#: tripod positions (or a bench cycling over its frames) keeps every pose's rows
_ROWS_CACHE: list = []
_ROWS_CACHE_SIZE = 16


def _magnitude_at(g: np.ndarray, rows, cols) -> np.ndarray:
    """|gradient| of :meth:`_Band.aligned` at samples ``g[rows, cols]`` only."""
    gx, gy = g[rows, cols, 0], g[rows, cols, 1]
    return np.sqrt(gx * gx + gy * gy)


def _band_rows_cached(view: _View, camera_in_base: Pose, p: "WallParams"):
    """(:func:`_band_rows`, whether it came from the pose cache).  An entry keeps the
    pose it was computed for (a hit does not move it), so a slowly drifting pose cannot
    walk away from it; a different camera, params or pose recomputes (least recently
    used entry dropped past ``_ROWS_CACHE_SIZE``)."""
    cam = view.camera
    key = (cam.width, cam.height, cam.K.tobytes(), np.asarray(cam.dist, float).tobytes(),
           getattr(cam, "distortion_model", None))
    xyz = np.asarray(camera_in_base.xyz, float)
    q = np.asarray(camera_in_base.quat_xyzw, float)
    q = -q if q[3] < 0 else q
    pk = _rows_params(p)
    for i, (key0, xyz0, q0, p0, rows0) in enumerate(_ROWS_CACHE):
        if key0 == key and p0 == pk and \
                float(np.abs(xyz - xyz0).max()) <= _POSE_REUSE_M \
                and float(np.abs(q - q0).max()) <= _POSE_REUSE_QUAT:
            if i:
                _ROWS_CACHE.insert(0, _ROWS_CACHE.pop(i))
            return rows0, True
    rows = _band_rows(view, p)
    _ROWS_CACHE.insert(0, (key, xyz, q, pk, rows))
    del _ROWS_CACHE[_ROWS_CACHE_SIZE:]
    return rows, False


def _rows_params(p: "WallParams") -> tuple:
    """The parameters :func:`_band_rows` reads (the cache's key: a vote's
    ``near_relaxed`` must not evict the frame's entry)."""
    return (p.max_range, p.max_baseboard_height, p.search_px)


def _band_rows(view: _View, p: "WallParams"):
    """(y0, y1) image rows that can show the floor within ``max_range`` or a baseboard
    on it, or None when no floor is in view."""
    cam = view.camera
    step = 16.0
    gx, gy = np.meshgrid(np.arange(0.0, cam.width + step - 1, step).clip(0, cam.width - 1),
                         np.arange(0.0, cam.height + step - 1, step).clip(0, cam.height - 1))
    xy, ok = view.floor_points(np.stack([gx, gy], -1), p.max_range)
    if not ok.any():
        return None
    rows = gy[ok]
    # the top of a baseboard (plus headroom) above the floor points seen
    up = view.project(np.concatenate([xy[ok], np.full((int(ok.sum()), 1),
                                                      p.max_baseboard_height + 0.05)], 1))
    with np.errstate(invalid="ignore"):
        top = np.nanmin(np.r_[up[:, 1], rows.min()])
    margin = 4 * p.search_px + 8
    y0 = int(np.clip(np.floor(min(top, rows.min() - step) - margin), 0, cam.height - 1))
    y1 = int(np.clip(np.ceil(rows.max() + step + margin), y0 + 1, cam.height))
    return y0, y1


# --- the detector ----------------------------------------------------------------------
def _fail(reason: str, t0: float, n_candidates: int = 0, alternatives=(),
          **details) -> WallResult:
    return WallResult(None, reason=reason, n_candidates=n_candidates,
                      alternatives=tuple(alternatives),
                      timing_ms=(time.perf_counter() - t0) * 1e3, details=details)


def _candidate_edges(band: _Band, p: "WallParams"):
    """Long straight edges of the downscaled band: (p1, p2, lengths) in full pixels."""
    sc = p.candidate_scale
    g = band.gray
    if sc < 1:
        k = int(round(1.0 / sc))
        h, w = g.shape[0] // k, g.shape[1] // k
        small = cv2.resize(g[:h * k, :w * k], (w, h), interpolation=cv2.INTER_AREA)
    else:
        k, small = 1, g
    # Canny thresholds relative to the band's own gradient noise (Canny sees the Sobel
    # magnitude unnormalised, 8x gray levels per pixel), so a dim or low-contrast image
    # still yields its long edges
    high = max(8.0 * p.canny_noise_factor * band.noise, 8.0 * p.min_gradient)
    edges = extract_oriented_edges(small, canny_high=high, canny_low=high / 3.0,
                                   refine=False, blur_sigma=0.7 if k > 1 else 1.0,
                                   min_length_px=p.min_edge_px / k)
    if len(edges) == 0:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)
    off = np.array([0.5 * (k - 1), 0.5 * (k - 1) + band.y0])
    p1, p2 = edges.p1 * k + off, edges.p2 * k + off
    return p1, p2, np.hypot(*(p2 - p1).T)


def _minor_axis(cov) -> np.ndarray:
    """Unit eigenvector of the smaller eigenvalue of a symmetric 2x2 matrix (closed
    form: the normal of a total-least-squares line)."""
    a, b, c = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
    th = 0.5 * np.arctan2(2.0 * b, a - c)            # the major axis
    return np.array([-np.sin(th), np.cos(th)])


def _candidates(p1, p2, L, view: _View, p: "WallParams"):
    """Candidate floor lines (phi, rho, image support px) from collinear edge groups.

    Greedy grouping, longest edge first: an unused edge seeds a group of the unused
    edges whose two endpoints lie within ``collinear_px`` of its image line and whose
    angle is within ``collinear_deg``; the group's floor points give a length-weighted
    TLS floor line.  The pairwise membership test is one (N, N) array op and the
    groups' TLS lines are computed only for the groups that can still be kept."""
    keep = L >= p.min_edge_px
    p1, p2, L = p1[keep], p2[keep], L[keep]
    if len(p1) == 0:
        return []
    f12, ok12 = view.floor_points(np.stack([p1, p2]), p.max_range)
    ok = ok12[0] & ok12[1]
    p1, p2, L, f1, f2 = p1[ok], p2[ok], L[ok], f12[0][ok], f12[1][ok]
    n = len(p1)
    if n == 0:
        return []
    d = p2 - p1
    u = d / np.maximum(L, 1e-9)[:, None]
    ang = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    nrm = np.stack([-u[:, 1], u[:, 0]], -1)                         # seeds' image normals
    # member[i, j]: edge j lies on seed i's image line (both ends) at a similar angle
    d1, d2 = p1[None, :, :] - p1[:, None, :], p2[None, :, :] - p1[:, None, :]
    # (matmul, as the per-seed dot product it replaces: the same rounding at the
    # collinear_px limit, which edges on the downscaled pixel grid do hit exactly)
    e1 = np.matmul(d1, nrm[:, :, None])[..., 0]
    e2 = np.matmul(d2, nrm[:, :, None])[..., 0]
    da = np.abs(ang[None, :] - ang[:, None])
    da = np.minimum(da, np.pi - da)
    member = (np.abs(e1) <= p.collinear_px) & (np.abs(e2) <= p.collinear_px) & \
        (np.cos(da) >= np.cos(np.radians(p.collinear_deg)))
    kern = _kernels()
    if kern is not None:
        # the grouping and the groups' lines below compiled (the same arithmetic)
        rows = kern.group_candidates(member, np.argsort(-L), L, np.ascontiguousarray(f1),
                                     np.ascontiguousarray(f2), float(view.c2[0]),
                                     float(view.c2[1]), float(p.min_distance),
                                     int(p.max_candidates), math.radians(0.5))
        return [(float(a), float(r), float(sup)) for a, r, sup in rows]
    group = np.full(n, -1)
    seeds = []
    for i in np.argsort(-L).tolist():
        if group[i] >= 0:
            continue
        mem = member[i] & (group < 0)
        mem[i] = True
        group[mem] = len(seeds)
        seeds.append(i)
    # the groups by support (stable: seed order on ties), each one's floor line through
    # its members' floor points (length-weighted TLS, per group as before so that the
    # lines are the same to the bit) only until max_candidates are kept
    mems = [group == g for g in range(len(seeds))]
    support = [float(L[m].sum()) for m in mems]
    out = []
    tol_dup = math.radians(0.5)
    for g in sorted(range(len(seeds)), key=lambda g: -support[g]):
        mem = mems[g]
        fq = np.concatenate([f1[mem], f2[mem]])
        fw = np.concatenate([L[mem], L[mem]])
        fc = (fw[:, None] * fq).sum(0) / fw.sum()
        fcov = np.einsum("n,ni,nj->ij", fw, fq - fc, fq - fc)
        n2 = _minor_axis(fcov)
        rho = float(n2 @ (view.c2 - fc))
        if rho < 0:
            n2, rho = -n2, -rho
        if rho < p.min_distance:
            continue
        c = (float(np.arctan2(n2[1], n2[0])), rho, support[g])
        # drop near-duplicates (the two contours of one edge)
        if any(abs(_wrap(c[0] - o[0])) < tol_dup and abs(c[1] - o[1]) < 0.005 for o in out):
            continue
        out.append(c)
        if len(out) == p.max_candidates:
            break
    return out


def _wrap(a: float) -> float:
    """Angle ``a`` wrapped to (-pi, pi] (Python floats: the scalar hot paths)."""
    return math.atan2(math.sin(a), math.cos(a))


def _line_samples(view: _View, phi, rho, h, max_range: float, step_px: float,
                  s_range=None, n_coarse: int = 240):
    """Samples ~``step_px`` image pixels apart along the longest visible stretch (inside
    the image, in front of the camera, within ``max_range``) of each line (phi[i],
    rho[i]) at height h, all lines at once: (s (N,), line id (N,)).

    Each line is projected at ``n_coarse`` points over ``s_range`` (default ±max_range);
    the longest run of visible ones is resampled uniformly in image arc length (one
    ``np.interp`` over all lines, their arcs offset apart)."""
    cam = view.camera
    phi = np.atleast_1d(np.asarray(phi, float))
    rho = np.atleast_1d(np.asarray(rho, float))
    C = len(phi)
    t = np.linspace(0.0, 1.0, n_coarse)
    if s_range is None:
        s = np.broadcast_to(-max_range + 2 * max_range * t, (C, n_coarse))
    else:
        lo, hi = (np.atleast_1d(np.asarray(v, float)) for v in s_range)
        s = lo[:, None] + (hi - lo)[:, None] * t[None, :]
    pts = _line_points(view, phi[:, None], rho[:, None], s, h)
    uv = view.project(pts)
    horiz = np.hypot(pts[..., 0] - view.c2[0], pts[..., 1] - view.c2[1])
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(uv[..., 0]) & (uv[..., 0] >= 1) & (uv[..., 0] <= cam.width - 2)
              & (uv[..., 1] >= 1) & (uv[..., 1] <= cam.height - 2)
              & (horiz <= max_range + 1e-9))
    if ok.all() and C == 1:
        # one line, every coarse point visible (the refinement's lines): the general
        # path below with its offsets all 0, without its bookkeeping (the same values)
        arc = np.zeros(n_coarse)
        np.cumsum(np.hypot(*np.diff(uv[0], axis=0).T), out=arc[1:])
        total = float(arc[-1])
        if total < 2 * step_px:
            return np.zeros(0), np.zeros(0, int)
        m = int(np.floor(total / step_px - 1e-9) + 1)
        return np.interp(np.arange(m) * step_px, arc, s[0]), np.zeros(m, int)
    if ok.all():
        inb = ok            # every coarse point visible: one run per line
    else:
        # the longest run of visible coarse points per line (the first of equal ones)
        starts = ok.copy()
        starts[:, 1:] &= ~ok[:, :-1]
        run_id = np.cumsum(starts, axis=1) * ok
        rows = np.repeat(np.arange(C), n_coarse)
        lengths = np.bincount(rows * (n_coarse + 1) + run_id.ravel(),
                              minlength=C * (n_coarse + 1)).reshape(C, n_coarse + 1)
        lengths[:, 0] = 0
        best = np.argmax(lengths, 1)
        inb = (run_id == best[:, None]) & ok & (lengths[np.arange(C), best] >= 2)[:, None]
    seg = np.hypot(*(np.diff(uv, axis=1).transpose(2, 0, 1)))
    seg = np.where(inb[:, 1:] & inb[:, :-1], seg, 0.0)
    arc = np.concatenate([np.zeros((C, 1)), np.cumsum(seg, 1)], 1)
    total = arc[:, -1]
    m = np.where(total >= 2 * step_px, np.floor(total / step_px - 1e-9) + 1, 0).astype(int)
    if m.sum() == 0:
        return np.zeros(0), np.zeros(0, int)
    big = float(total.max()) + 10.0 * step_px + 1.0
    off = np.arange(C) * big
    xp = (arc + off[:, None])[inb]
    fp = s[inb]
    ids = np.repeat(np.arange(C), m)
    k = np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)
    # the arc at a stretch's first point is that stretch's start
    first_arc = np.where(inb, arc, np.inf).min(1)
    return np.interp(first_arc[ids] + k * step_px + off[ids], xp, fp), ids


def _line_grid(view: _View, phi, rho, h, max_range: float, step_px: float, n_coarse: int,
               s_range=None):
    """:func:`_line_samples` of the lines and :func:`_image_of` of their samples, the
    finite ones only: (s, line ids, pixels (N, 2), image normals (N, 2)); one compiled
    pass for a pinhole camera (the same values to rounding)."""
    kern = _kernels()
    phi = np.atleast_1d(np.asarray(phi, float))
    rho = np.atleast_1d(np.asarray(rho, float))
    if kern is not None and view._pinhole is not None:
        if s_range is None:
            lo, hi = np.full(len(phi), -max_range), np.full(len(phi), float(max_range))
        else:
            lo, hi = (np.ascontiguousarray(np.broadcast_to(np.asarray(v, float), phi.shape))
                      for v in s_range)
        cam = view.camera
        return kern.line_grid(view.C, np.ascontiguousarray(view.R), np.array(view._pinhole),
                              _MIN_DEPTH, float(cam.width), float(cam.height), np.cos(phi),
                              np.sin(phi), rho, float(h), lo, hi, int(n_coarse),
                              float(max_range), float(step_px), 1e-3)
    s, ids = _line_samples(view, phi, rho, h, max_range, step_px, n_coarse=n_coarse,
                           s_range=s_range)
    if s.size == 0:
        return s, ids, np.zeros((0, 2)), np.zeros((0, 2))
    uv, nrm = _image_of(view, phi[ids], rho[ids], s, h)
    good = np.isfinite(uv).all(1)
    return s[good], ids[good], uv[good], nrm[good]


def _image_of(view: _View, phi, rho, s, h):
    """Pixels (N, 2) of the line points and unit image normals (N, 2) (left of the
    direction of increasing s); points behind the camera give NaN."""
    ds = 1e-3
    both = _line_points(view, phi, rho, np.stack([s, s + ds]), h)
    uv2 = view.project(both)
    uv, d = uv2[0], uv2[1] - uv2[0]
    d = d / np.maximum(np.hypot(d[..., 0], d[..., 1]), 1e-12)[..., None]
    return uv, np.stack([-d[..., 1], d[..., 0]], -1)


def _group_runs(sup: np.ndarray, ids: np.ndarray, n_lines: int, gap: int):
    """Per line id, the run of ``sup`` with most True samples when gaps of up to ``gap``
    samples are bridged: arrays (first index, last index, count), count 0 if none."""
    first = np.zeros(n_lines, int)
    last = np.zeros(n_lines, int)
    count = np.zeros(n_lines, int)
    idx = np.flatnonzero(sup)
    if idx.size == 0:
        return first, last, count
    brk = (np.diff(idx) > gap + 1) | (ids[idx[1:]] != ids[idx[:-1]])
    grp = np.concatenate([[0], np.cumsum(brk)])
    cnt = np.bincount(grp)
    starts = np.flatnonzero(np.r_[True, brk])
    ends = np.r_[starts[1:] - 1, len(idx) - 1]
    gid = ids[idx[starts]]
    # the longest group of each line, the first of equal ones
    order = np.lexsort((np.arange(len(cnt)), -cnt, gid))
    firsts = order[np.r_[True, gid[order][1:] != gid[order][:-1]]]
    line = gid[firsts]
    first[line], last[line], count[line] = idx[starts[firsts]], idx[ends[firsts]], cnt[firsts]
    return first, last, count


def _sense_bottoms(view, band, thr, cands, p: "WallParams", step: float = 3.0,
                   step_ratio: bool = True):
    """Primed line search of every candidate floor line over its whole visible length,
    all candidates in one remap, samples ``step`` px apart (3).

    Returns one dict per candidate (gradient ``sign``, supported run ``s0``..``s1``
    along the line, ``n_sup`` supported length in px, ``frac`` of the run, ``run_px``,
    ``visible_px``, ``step_ratio``) or None.  Without ``step_ratio`` (the family test's
    primed lines, which do not read it) the step-edge probes are not made and
    ``step_ratio`` is NaN."""
    phi = np.array([c[0] for c in cands])
    rho = np.array([c[1] for c in cands])
    s, ids, uv, nrm = _line_grid(view, phi, rho, 0.0, p.max_range, step, 240)
    if s.size == 0:
        return [None] * len(cands)
    reach = int(np.ceil(p.search_px))
    offs = np.arange(-reach, reach + 1, 1.0)
    cos_al = np.cos(np.radians(p.alignment_deg))
    gap = int(round(p.gap_px / step))
    kern = _kernels()
    per_sign = []
    if not step_ratio and kern is not None and band.kern is not None:
        # only the runs are read: the samples reduced to them in the remap's
        # compiled pass (_wall_kernels.runs_from, the same values)
        nrm = np.ascontiguousarray(nrm, dtype=float)
        m = band.kern.grid_map(np.ascontiguousarray(uv, dtype=float), nrm,
                               np.ascontiguousarray(offs, dtype=float), band.y0, _REMAP_COLS)
        i0s, i1s, cnts = kern.runs_from(band._remap_int(m), nrm, len(offs), band.scale[0],
                                        ids, len(cands), float(thr), float(cos_al), gap)
        per_sign = [(sign, None, None, None, i0s[j], i1s[j], cnts[j])
                    for j, sign in enumerate((1.0, -1.0))]
    else:
        a_w, g_w = band.across_grid(uv, nrm, offs)
        if kern is not None:
            # the loop below in one compiled pass (the same values)
            ks, vals, sups, i0s, i1s, cnts = kern.bottoms_core(
                a_w, g_w, ids, len(cands), float(thr), float(cos_al), gap)
            per_sign = [(sign, ks[j], vals[j], sups[j], i0s[j], i1s[j], cnts[j])
                        for j, sign in enumerate((1.0, -1.0))]
    for sign in (1.0, -1.0) if kern is None else ():
        rows = np.arange(len(a_w))
        v = sign * a_w
        k = np.argmax(v, axis=1)
        val = v[rows, k]
        sup = (val >= thr) & (val >= cos_al * _magnitude_at(g_w, rows, k))
        i0, i1, cnt = _group_runs(sup, ids, len(cands), gap)
        per_sign.append((sign, k, val, sup, i0, i1, cnt))
    counts = np.bincount(ids, minlength=len(cands))
    cnt_both = np.stack([per_sign[0][6], per_sign[1][6]])
    which = np.argmax(cnt_both, 0)                          # the first sign on ties
    out = [None] * len(cands)
    if not step_ratio:
        # the loop below without its probes, over arrays (the family test primes a
        # hundred lines or more; the same values)
        cs = np.flatnonzero(cnt_both.max(0) > 0)
        w = which[cs]
        pick = [np.where(w == 0, per_sign[0][j][cs], per_sign[1][j][cs]) for j in (4, 5, 6)]
        i0, i1, cnt = (x.astype(np.int64) for x in pick)
        n_sup = step * cnt
        run_px = step * (i1 - i0 + 1)
        cols = zip(cs.tolist(), np.where(w == 0, 1.0, -1.0).tolist(), n_sup.tolist(),
                   (n_sup / run_px).tolist(), s[i0].tolist(), s[i1].tolist(),
                   run_px.tolist(), (step * counts[cs]).tolist())
        for c, sign, ns, fr, a, b_, rp, vis in cols:
            out[c] = dict(sign=sign, n_sup=ns, frac=fr, s0=a, s1=b_, run_px=rp,
                          visible_px=vis, step_ratio=float("nan"))
        return out
    probes, owners = [], []
    for c in np.flatnonzero(cnt_both.max(0) > 0):
        sign, k, val, sup, i0, i1, cnt = per_sign[which[c]]
        i0, i1 = int(i0[c]), int(i1[c])
        n_sup = float(step * cnt[c])
        run_px = float(step * (i1 - i0 + 1))
        b = dict(sign=sign, n_sup=n_sup, frac=n_sup / run_px, s0=float(s[i0]),
                 s1=float(s[i1]), run_px=run_px, visible_px=float(step * counts[c]))
        out[c] = b
        if run_px < p.min_run_px or b["frac"] < p.min_bottom_fraction \
                or abs(b["s1"] - b["s0"]) < p.min_run_m:
            b["step_ratio"] = 0.0
            continue
        idx = np.flatnonzero(sup[i0:i1 + 1]) + i0
        idx = idx[np.linspace(0, len(idx) - 1, min(len(idx), 40)).astype(int)]
        probes.append((idx, uv[idx] + offs[k[idx], None] * nrm[idx], val[idx]))
        owners.append(c)
    if probes:
        # a step edge (floor | baseboard) and not a thin line (a seam, a grout line, a
        # cable): the mean intensity 3–5 px either side of the peak differs by several
        # times its gradient; one remap for all candidates that got this far
        band_off = np.array([3.0, 4.0, 5.0, -3.0, -4.0, -5.0])
        centre = np.concatenate([pr[1] for pr in probes])
        nn = np.concatenate([nrm[pr[0]] for pr in probes])
        inten = band.intensity(centre[:, None, :] + band_off[None, :, None] * nn[:, None, :])
        step_i = inten[:, :3].mean(1) - inten[:, 3:].mean(1)
        sizes = [len(pr[0]) for pr in probes]
        med_step = _segment_medians(step_i, sizes)
        med_val = _segment_medians(np.concatenate([pr[2] for pr in probes]), sizes)
        for c, ms, mv in zip(owners, med_step, med_val):
            out[c]["step_ratio"] = float(abs(ms) / max(mv, 1e-9))
    return out


def _segment_medians(x: np.ndarray, sizes) -> list:
    """``[np.median(seg) for seg in np.split(x, cumsum(sizes))]`` (the same values, in
    x's precision) from one sort of the segments padded to one array."""
    sizes = np.asarray(sizes, int)
    if not np.isfinite(x).all():
        return [np.median(seg) for seg in np.split(x, np.cumsum(sizes)[:-1])]
    n_max = int(sizes.max())
    rows = np.repeat(np.arange(len(sizes)), sizes)
    cols = np.arange(len(x)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    pad = np.full((len(sizes), n_max), np.inf, x.dtype)
    pad[rows, cols] = x
    pad.sort(1)
    r = np.arange(len(sizes))
    hi = pad[r, sizes // 2]
    lo = pad[r, (sizes - 1) // 2]
    # np.median: the mean of the middle one or two (in x's precision)
    med = np.where(sizes % 2 == 1, hi, (lo + hi) / x.dtype.type(2))
    return list(med)


def _sense_top(view, band, thr, phi, rho, s0, s1, p: "WallParams"):
    """:func:`_sense_top_on` on the candidate's line; where that finds no top edge, on
    the line the boundary's own ridge points support (:func:`_refined_bottom`; see
    ``WallParams.top_refine``), when that one's vote is better (its dict then
    carries that line's ``phi``, ``rho``)."""
    best = _flat_face(view, band, thr, phi, rho, s0, s1,
                      _sense_top_on(view, band, thr, phi, rho, s0, s1, p), p)
    if best is None or best["ok"] or not p.top_refine:
        return best
    line = _refined_bottom(view, band, thr, phi, rho, s0, s1, p)
    if line is not None:
        t = _flat_face(view, band, thr, line[0], line[1], s0, s1,
                       _sense_top_on(view, band, thr, line[0], line[1], s0, s1, p), p)
        if t is not None and (t["frac"] > best["frac"] or (t["ok"] and not best["ok"])):
            best = dict(t, phi=line[0], rho=line[1])
    return best


def _flat_face(view, band, thr, phi, rho, s0, s1, t, p: "WallParams"):
    """``t`` (a top-edge vote) with ``ok`` cleared when the face below it is not flat
    (``WallParams.min_top_prominence``); adds ``prominence`` (NaN: not measured)."""
    if t is None or not t["ok"] or p.min_top_prominence <= 0:
        return t
    prom = _face_prominence(view, band, phi, rho, t["h"], t["sign"], s0, s1) / thr
    t = dict(t, prominence=float(prom))
    if np.isfinite(prom) and prom < p.min_top_prominence:
        t["ok"] = False
    return t


def _face_prominence(view, band, phi, rho, h, sign, s0, s1, n: int = 40) -> float:
    """Median along [s0, s1] of the top edge's peak (the signed gradient across the
    line at height ``h``, the largest within ±1 px) less the mean signed gradient
    2-5 px below it on the face (toward the foot, gray levels per pixel).

    A baseboard's face is flat, so a true top stands above it by nearly its whole
    contrast; a ridge found in a smooth shading ramp (a bare wall seen edge-on) has as
    much gradient just below it as at it.  Samples whose face is narrower than 5 px
    (the 2-5 px would reach the foot's edge) are skipped; NaN when fewer than 8
    remain."""
    s = np.linspace(s0, s1, n)
    uvt, nt = _image_of(view, phi, rho, s, h)
    uvb, _ = _image_of(view, phi, rho, s, 0.0)
    down = np.sum((uvb - uvt) * nt, 1)             # px from the top to the foot, signed
    ok = np.isfinite(uvt).all(1) & np.isfinite(nt).all(1) & np.isfinite(down) & \
        (np.abs(down) >= 5.0)
    if ok.sum() < 8:
        return float("nan")
    uvt, nt, dn = uvt[ok], nt[ok], np.sign(down[ok])
    offs = np.array([-1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0])
    pts = uvt[:, None, :] + (offs[None, :] * dn[:, None])[..., None] * nt[:, None, :]
    a, _ = band.aligned(pts, np.broadcast_to(nt[:, None, :], pts.shape))
    a = sign * a
    peak = a[:, :5].max(1)
    face = a[:, 5:].mean(1)
    return float(np.median(peak - face))


def _refined_bottom(view, band, thr, phi, rho, s0, s1, p: "WallParams"):
    """(phi, rho) of the floor line fitted to the candidate's sub-pixel ridge points
    (the refinement's first round: :func:`_ridge_points` nearest the floor within
    ``search_px``, twice that to the floor side, every 2 px; :func:`_fit_bottom`), for
    the sign with more points; None with fewer than 10 or a fit that moves it by more
    than ``search_px`` at either end of [s0, s1]."""
    f = 0.5 * (view.camera.fx + view.camera.fy)
    best = None
    # both signs from one grid and one remap (the same values as one call each)
    for px in _ridge_points(view, band, thr, phi, rho, 0.0, s0, s1, (1.0, -1.0), p,
                            p.search_px, floor_most=True, floor_half=2 * p.search_px,
                            spacing=2.0, step=0.5):
        if len(px) >= 10 and (best is None or len(px) > len(best)):
            best = px
    if best is None:
        return None
    phi2, rho2, _, _, _ = _fit_bottom(view, _undistort(view.camera, best), f,
                                      p.loss_scale_px, phi, rho, s0, s1, sigmas=False)
    if not (np.isfinite(phi2) and np.isfinite(rho2) and rho2 > 0):
        return None
    ends = np.array([s0, s1], float)
    uv0 = view.project(_line_points(view, phi, rho, ends, 0.0))
    uv1 = view.project(_line_points(view, phi2, rho2, ends, 0.0))
    if not np.all(np.isfinite(uv0)) or not np.all(np.isfinite(uv1)) or \
            np.max(np.linalg.norm(uv1 - uv0, axis=1)) > p.search_px:
        return None
    return float(phi2), float(rho2)


def _sense_top_on(view, band, thr, phi, rho, s0, s1, p: "WallParams"):
    """Vote over baseboard heights on the extent [s0, s1] of the floor line (phi, rho).

    Each of up to 24 samples along the extent votes for the heights h at which the
    image has a ridge of the gradient across the hypothesised top line (within 1 px, one
    sign): a local maximum along h, not the flank of the bottom edge or of another
    blurred edge.  Heights whose line lies closer than ``min_separation_px`` to the
    bottom line in the image cannot be told from it and get no vote.  The height with
    the largest fraction of votes wins; ``ok`` when it reaches ``min_top_fraction``.
    Returns a dict (``h, ok, frac, sign, eligible``) or None if the line cannot be
    primed."""
    n_s = int(np.clip(abs(s1 - s0) / 0.01, 16, 24))
    s = np.linspace(s0, s1, n_s)
    h_hi = p.max_baseboard_height
    if band.kern is not None and view._pinhole is not None:
        return _sense_top_compiled(view, band, thr, phi, rho, s, p)
    # the line at height h is the floor line's points moved up: in the camera frame
    # q(h) = q(0) + h * (base z in the camera frame); one projection for all heights
    q0 = view.to_cam(_line_points(view, phi, rho, s, 0.0))                      # (S, 3)
    ez = view.R[2]                                                             # base z
    probe = view.project_cam(np.stack([q0 + 0.5 * h_hi * ez, q0 + (0.5 * h_hi + 1e-3) * ez]))
    _, nrm0 = _image_of(view, phi, rho, s, 0.0)
    rate = np.abs(np.sum((probe[1] - probe[0]) * nrm0, -1)) / 1e-3            # px per metre
    if not np.all(np.isfinite(rate)) or rate.max() <= 0:
        return None
    dh = float(np.clip(1.0 / rate.max(), 5e-4, p.height_step))
    hs = np.arange(0.0, h_hi + 0.5 * dh, dh)
    uv = view.project_cam(q0[None, :, :] + hs[:, None, None] * ez)            # (H, S, 2)
    # the top line runs nearly parallel to the bottom one in the image: its normals,
    # one per sample (S, 2), broadcast over the heights; where a pixel is not finite
    # it is moved outside the band, so that its gradient samples are 0
    n_ok = np.isfinite(nrm0).all(-1)
    finite = np.isfinite(uv).all(-1) & n_ok
    uv = np.where(finite[..., None], uv, -10.0)
    nrm = np.where(n_ok[:, None], nrm0, 0.0)
    a, m = band.aligned_grid(uv, nrm)
    w, hgt = view.camera.width, view.camera.height
    u_, v_ = uv[..., 0], uv[..., 1]
    inside = finite & (u_ >= 1) & (u_ <= w - 2) & (v_ >= 1) & (v_ <= hgt - 2)
    sep = np.abs((u_ - u_[:1]) * nrm[:, 0] + (v_ - v_[:1]) * nrm[:, 1])
    eligible = inside & (sep >= p.min_separation_px)
    cos_al = np.cos(np.radians(p.alignment_deg))
    k = np.maximum(np.floor(1.0 / np.maximum(rate * dh, 1e-9)), 1).astype(int)   # (S,)
    j = np.arange(len(hs))[:, None]
    lo = np.clip(j - k[None, :], 0, len(hs) - 1)
    hi = np.clip(j + k[None, :], 0, len(hs) - 1)
    cols = np.arange(n_s)[None, :]
    sel = np.flatnonzero(hs >= p.min_baseboard_height - 1e-12)
    kern = _kernels()
    if kern is not None:
        # the votes below in one compiled pass (the same values)
        fracs = kern.top_votes(np.ascontiguousarray(a), np.ascontiguousarray(m), eligible,
                               np.ascontiguousarray(lo), np.ascontiguousarray(hi),
                               float(thr), float(cos_al))
    else:
        strong = (np.abs(a) >= thr) & (np.abs(a) >= cos_al * m) & eligible
    best = None
    for si, sign in enumerate((1.0, -1.0)):
        if kern is not None:
            frac = fracs[si]
        else:
            v = sign * a
            # a ridge across the line (a local maximum along h), not the flank of the
            # bottom edge or of any other blurred edge
            ridge = strong & (v > 0)
            ridge[1:] &= v[1:] >= v[:-1]
            ridge[:-1] &= v[:-1] >= v[1:]
            c = np.concatenate([np.zeros((1, n_s)), np.cumsum(ridge, 0)], 0)
            tol = ((c[hi + 1, cols] - c[lo, cols]) > 0) & eligible
            frac = tol.mean(1)
        cand = _top_candidate(hs, frac, sel, sign, eligible, h_hi, dh, p)
        if best is None or cand["frac"] > best["frac"]:
            best = cand
    return best


def _top_candidate(hs, frac, sel, sign, eligible, h_hi, dh, p: "WallParams") -> dict:
    """The best-voted height of one sign's top-edge votes ``frac`` over heights ``hs``
    (among ``sel``), as :func:`_sense_top` returns it."""
    jj = int(sel[np.argmax(frac[sel])])
    # a vote peaking at the top of the range is a ridge running on past it (a shadow's
    # edge, a casing), not a baseboard's top
    at_limit = hs[jj] >= h_hi - 2.5 * dh
    return dict(h=float(hs[jj]), frac=float(frac[jj]), sign=sign,
                ok=bool(frac[jj] >= p.min_top_fraction and not at_limit),
                eligible=float(eligible[jj].mean()))


def _sense_top_compiled(view, band, thr, phi, rho, s, p: "WallParams"):
    """:func:`_sense_top` through the compiled kernels (a pinhole camera, an 8-bit
    band): the grid, the remap and the votes in three calls."""
    kern = band.kern
    cam = view.camera
    h_hi = p.max_baseboard_height
    hs, mp, nrm, eligible, lo, hi = kern.top_grid(
        view.C, np.ascontiguousarray(view.R), np.array(view._pinhole), _MIN_DEPTH,
        float(cam.width), float(cam.height), math.cos(phi), math.sin(phi), float(rho), s,
        float(h_hi), float(p.height_step), float(p.min_separation_px), band.y0, _REMAP_COLS)
    if hs.size == 0:
        return None
    dh = float(hs[1] - hs[0]) if hs.size > 1 else float(p.height_step)
    cos_al = float(np.cos(np.radians(p.alignment_deg)))
    fracs = kern.top_votes_from(band._remap_int(mp), nrm, len(hs), band.scale[0], eligible,
                                lo, hi, float(thr), cos_al)
    sel = np.flatnonzero(hs >= p.min_baseboard_height - 1e-12)
    best = None
    for si, sign in enumerate((1.0, -1.0)):
        cand = _top_candidate(hs, fracs[si], sel, sign, eligible, h_hi, dh, p)
        if best is None or cand["frac"] > best["frac"]:
            best = cand
    return best


def _texture_ratio(view, band, phi, rho, s0, s1, h_top, p: "WallParams",
                   min_texture: float = 0.0, heights=None):
    """(ratio, textured): median gradient magnitude on the candidate's vertical plane
    above the line (above the baseboard, 0.25–0.55 m) over that on the floor 0.1–0.4 m
    in front of it, and whether that floor is textured at all (its median at least
    twice the band's sensor noise, :attr:`_Band.sensor`).  The ratio is about 1 when
    the floor continues past the line (a seam, a card's edge, a shadow) and well below
    1 for a plain wall over a textured floor; over a floor as plain as the wall it
    tells nothing (``textured`` False)."""
    s = np.linspace(s0, s1, 24)
    base = max(0.25, (h_top if np.isfinite(h_top) else 0.0) + 0.05)
    hs = base + np.array([0.0, 0.1, 0.2, 0.3]) if heights is None else np.asarray(heights)
    wall = _line_points(view, phi, rho, s[None, :], hs[:, None])
    floor = _line_points(view, phi, rho - np.array([0.1, 0.2, 0.3, 0.4])[:, None], s[None, :],
                         0.0)
    uv = view.project(np.stack([wall, floor]))
    cam = view.camera
    ok = np.isfinite(uv).all(-1) & (uv[..., 0] >= 1) & (uv[..., 0] <= cam.width - 2) & \
        (uv[..., 1] >= max(1, band.y0)) & (uv[..., 1] <= min(cam.height - 2, band.y1 - 1))
    g = band.sample(np.where(ok[..., None], uv, -10.0))
    mag = np.hypot(g[..., 0], g[..., 1])
    if ok[0].sum() < 8 or ok[1].sum() < 8:
        return float("nan"), False
    above, below = float(np.median(mag[0][ok[0]])), float(np.median(mag[1][ok[1]]))
    return above / max(below, 1e-9), bool(below >= max(2.0 * band.sensor, min_texture))


def floor_past(image, camera: Camera, camera_in_base: Pose, plane: Pose, *,
               params: "WallParams | None" = None, half_length: float = 0.4):
    """Whether the floor visibly continues past the foot of a vertical plane.

    ``plane`` is a pose in base_link whose X axis is the plane's horizontal normal (a
    plate's pose).  Around the plate (``±half_length`` along the plane) the median
    gradient on the plane 3–15 cm above the floor (right behind the foot: where the
    floor would be seen continuing, a wall's baseboard stands) is compared with that on
    the floor 0.1–0.4 m in front of the foot, as the wall detector's texture test does
    (``WallParams.max_texture_ratio``); the floor counts as textured when that median
    is at least twice the sensor noise and twice ``min_gradient`` (a quantised plain
    floor has no measurable sensor noise).

    Returns
    -------
    bool or None
        True: the floor's texture continues above the foot -- no wall stands there (a
        plate "standing in the air" over floor texture); False: a plain surface stands
        on a textured floor; None: undetermined (the foot or the plane above it out of
        view, or a floor as plain as a wall).
    """
    p = params or WallParams()
    view = _View(camera, camera_in_base)
    rows = _band_rows(view, p)
    if rows is None:
        return None
    line = _plane_floor_line(view, plane)
    if line is None:
        return None
    phi, rho, n = line
    band = _Band(to_gray(image), rows[0], rows[1], p.blur_sigma)
    u = np.array([-n[1], n[0]])
    s_c = float((np.asarray(plane.xyz[:2], float) - (view.c2 - rho * n)) @ u)
    ratio, textured = _texture_ratio(view, band, phi, rho,
                                     s_c - half_length, s_c + half_length, float("nan"), p,
                                     min_texture=2.0 * p.min_gradient,
                                     heights=(0.03, 0.07, 0.11, 0.15))
    if not textured or not np.isfinite(ratio):
        return None
    return bool(ratio >= p.max_texture_ratio)


_OUTSIDE = -1e30      # gradient value of search offsets outside the allowed window


def _ridge_points(view, band, thr, phi, rho, h, s0, s1, sign, p: "WallParams",
                  half: float, floor_most: bool = False, floor_half: float | None = None,
                  spacing: float = 1.0, step: float = 0.25):
    """Sub-pixel ridge points (pixels) along the line (phi, rho, h) over [s0, s1].

    At samples ``spacing`` px apart the signed gradient across the line is searched
    (at ``step`` px) within
    ±``half`` px; the peak is refined by a parabola.  With ``floor_most`` the window
    reaches ``floor_half`` px to the floor side and the peak taken is the significant
    local maximum nearest the floor (the floor–baseboard boundary, not the brighter
    chamfer above it when both are in the window).  ``sign`` a tuple of signs: a list
    of each one's points, from one grid and one remap."""
    signs = sign if isinstance(sign, tuple) else None
    s, _, uv, nrm = _line_grid(view, phi, rho, h, p.max_range, spacing, 64, s_range=(s0, s1))
    if s.size == 0:
        return [np.zeros((0, 2)) for _ in signs] if signs else np.zeros((0, 2))
    floor_half = half if floor_half is None else max(half, floor_half)
    reach = floor_half if floor_most else half
    if floor_most:
        # which side of the line the floor is on (one side for the whole line: the
        # floor lies toward the camera)
        pick = np.linspace(0, len(s) - 1, 5).astype(int)
        uvf = view.project(_line_points(view, phi, rho - 0.01, s[pick], h))
        fs = np.sign(np.sum((uvf - uv[pick]) * nrm[pick], 1))
        mid = np.median(fs) if np.isnan(fs).any() else sorted(fs.tolist())[len(fs) // 2]
        side = float(np.sign(mid)) or 1.0              # (the median of 5: the middle one)
        lo, hi = (-half, floor_half) if side > 0 else (-floor_half, half)
        offs = np.arange(lo - step, hi + step + 1e-9, step)
    else:
        offs = np.arange(-reach, reach + 1e-9, step)
    a, g = band.across_grid(uv, nrm, offs)
    if signs:
        return [_ridge_select(a, g, uv, nrm, offs, sg, thr, p, half, floor_half, floor_most,
                              side if floor_most else 1.0) for sg in signs]
    return _ridge_select(a, g, uv, nrm, offs, sign, thr, p, half, floor_half, floor_most,
                         side if floor_most else 1.0)


def _ridge_select(a, g, uv, nrm, offs, sign, thr, p: "WallParams", half, floor_half,
                  floor_most, side):
    """:func:`_ridge_points`' peak selection of one sign on its grid's samples."""
    kern = _kernels()
    if kern is not None:
        # the peak selection below in one compiled pass (the same values)
        off, ok = kern.ridge_core(a, g, offs, float(sign), float(thr),
                                  float(np.cos(np.radians(p.alignment_deg))), floor_most,
                                  side if floor_most else 1.0, float(half), float(floor_half),
                                  float(p.floor_valley_ratio), float(p.floor_peak_ratio),
                                  _OUTSIDE)
        return (uv + off[:, None] * nrm)[ok]
    v = sign * a
    rows = np.arange(len(v))
    if floor_most:
        toward_floor = np.broadcast_to(side * offs[None, :], v.shape)
        allowed = (toward_floor <= floor_half + 1e-9) & (-toward_floor <= half + 1e-9)
        v = np.where(allowed, v, _OUTSIDE)
        vmax = v.max(1)
        # only peaks joined to the strongest one without a valley below
        # floor_valley_ratio of it: one edge structure (face and chamfer blurred
        # together), not a separate floor feature (a seam, a shadow) in front of it
        kg = np.argmax(v, 1)
        high = v >= (p.floor_valley_ratio * vmax)[:, None]
        pos = np.arange(len(offs))[None, :]
        low_left = np.where(~high & (pos < kg[:, None]), pos, -1).max(1)
        low_right = np.where(~high & (pos > kg[:, None]), pos, len(offs)).min(1)
        joined = (pos > low_left[:, None]) & (pos < low_right[:, None])
        inner = v[:, 1:-1]
        lm = (inner >= v[:, :-2]) & (inner > v[:, 2:]) & allowed[:, :-2] & allowed[:, 2:] & \
            joined[:, 1:-1] & (inner >= np.maximum(thr, p.floor_peak_ratio * vmax)[:, None])
        key = np.where(lm, toward_floor[:, 1:-1], -np.inf)
        k = np.argmax(key, 1) + 1
        interior = lm.any(1)
    else:
        k = np.argmax(v, axis=1)
        interior = (k > 0) & (k < len(offs) - 1)
    kk = np.clip(k, 1, len(offs) - 2)
    va, vb, vc = v[rows, kk - 1], v[rows, kk], v[rows, kk + 1]
    ok = interior & (va > _OUTSIDE) & (vc > _OUTSIDE)
    va, vc = np.where(ok, va, 0.0), np.where(ok, vc, 0.0)
    vb = np.where(ok, vb, 0.0)
    den = va - 2 * vb + vc
    frac = np.where(np.abs(den) > 1e-12, 0.5 * (va - vc) / np.where(den == 0, 1.0, den), 0.0)
    off = offs[kk] + np.clip(frac, -0.5, 0.5) * (offs[1] - offs[0])
    cos_al = np.cos(np.radians(p.alignment_deg))
    ok &= (vb >= thr) & (vb >= cos_al * _magnitude_at(g, rows, kk))
    return (uv + off[:, None] * nrm)[ok]


def _line_normalized(view, phi, rho, h, s0, s1) -> np.ndarray:
    """Unit-normal homogeneous line (3,) on the normalised image plane of the line
    (phi, rho, h), through the images of its points at s0 and s1."""
    n0, n1 = np.cos(phi), np.sin(phi)
    bx, by = view.c2[0] - rho * n0, view.c2[1] - rho * n1
    pts = np.array([[bx - s0 * n1, by + s0 * n0, h], [bx - s1 * n1, by + s1 * n0, h]])
    q = (pts - view.C) @ view.R
    a0, a1 = q[0, 0] / q[0, 2], q[0, 1] / q[0, 2]
    b0, b1 = q[1, 0] / q[1, 2], q[1, 1] / q[1, 2]
    line = np.array([a1 - b1, b0 - a0, a0 * b1 - a1 * b0])
    return line / max(np.hypot(line[0], line[1]), 1e-15)


def _floor_line_of(view, line) -> tuple[float, float] | None:
    """(phi, rho) of the floor line seen as the normalised image line ``line`` (3,): the
    plane through the camera centre and the line meets the floor in it."""
    N = view.R @ np.asarray(line, float)            # plane normal in base_link
    nxy = float(np.hypot(N[0], N[1]))
    if nxy < 1e-12:
        return None
    n2 = N[:2] / nxy
    rho = -N[2] * view.C[2] / nxy
    if rho < 0:
        n2, rho = -n2, -rho
    return float(np.arctan2(n2[1], n2[0])), float(rho)


def _fit_bottom(view, pts_n, f, c, phi0, rho0, s0, s1, iterations: int = 8,
                sigmas: bool = True):
    """Robust (soft-L1) total-least-squares line through undistorted normalised points
    (the residual is f times the point-to-line distance), mapped to the floor line
    (phi, rho).  Returns (phi, rho, sigmas (2,), rms px of inliers, n inliers); without
    ``sigmas`` only (phi, rho) are computed (the rest NaN, 0)."""
    kern = _kernels()
    w = np.ones(len(pts_n))
    line = None
    if kern is not None:
        # the loop below compiled (the same arithmetic, summed in order)
        line = kern.irls_line(np.ascontiguousarray(pts_n, dtype=float), float(f), float(c),
                              int(iterations))
    for _ in range(iterations if kern is None else 0):
        mu = (w @ pts_n) / w.sum()
        d = pts_n - mu
        cov = (d * w[:, None]).T @ d
        nv = _minor_axis(cov)
        r = f * (d @ nv)
        w_new = 1.0 / np.sqrt(1.0 + (r / c) ** 2)
        line = np.array([nv[0], nv[1], -nv @ mu])
        if np.max(np.abs(w_new - w)) < 1e-6:
            break
        w = w_new
    fl = _floor_line_of(view, line)
    if fl is None:
        return float("nan"), float("nan"), np.full(2, np.nan), float("nan"), 0
    phi, rho = fl
    # the line's own sign convention: keep phi close to the candidate's
    if abs(np.angle(np.exp(1j * (phi - phi0)))) > np.pi / 2:
        phi = phi + np.pi if phi < 0 else phi - np.pi
    if not sigmas:
        return phi, rho, np.full(2, np.nan), float("nan"), 0
    bx = np.c_[pts_n, np.ones(len(pts_n))]

    def res(x):
        return f * (bx @ _line_normalized(view, x[0], x[1], 0.0, s0, s1))

    x = np.array([phi, rho])
    r = res(x)
    inl = np.abs(r) <= 3 * c
    sig = np.full(2, np.nan)
    rms = float("nan")
    if inl.sum() > 2:
        J = np.empty((len(r), 2))
        for col in range(2):
            xe = x.copy()
            xe[col] += 1e-6
            J[:, col] = (res(xe) - r) / 1e-6
        Ji = J[inl]
        s2 = float(np.sum(r[inl] ** 2) / (inl.sum() - 2))
        try:
            sig = np.sqrt(np.maximum(np.diag(np.linalg.inv(Ji.T @ Ji)) * s2, 0))
        except np.linalg.LinAlgError:
            pass
        rms = float(np.sqrt(np.mean(r[inl] ** 2)))
    return phi, rho, sig, rms, int(inl.sum())


def _fit_height(view, top_px, phi, rho, h0, c, p: "WallParams"):
    """Robust height of the top edge from its ridge points: each point's ray meets the
    wall plane at one height; a soft-L1 weighted mean of those heights, the weights
    from the residual in pixels (height error times the local px per metre)."""
    r = view.rays_base(top_px)
    n = np.array([np.cos(phi), np.sin(phi)])
    den = -(r[:, :2] @ n)                       # the ray's approach speed to the plane
    ok = den > 1e-9
    if ok.sum() < 5:
        return h0, float("nan")
    t = rho / den[ok]                          # ray length to the plane
    hh = view.C[2] + t * r[ok, 2]
    k = view.camera.fx / np.maximum(t * np.abs(r[ok] @ view.R[:, 2]), 1e-9)   # px per metre
    h = float(np.median(hh))
    for _ in range(8):
        w = 1.0 / np.sqrt(1.0 + (((hh - h) * k) / c) ** 2) * k * k
        h = float(np.sum(w * hh) / np.sum(w))
    h = float(np.clip(h, p.min_baseboard_height, p.max_baseboard_height))
    inl = np.abs((hh - h) * k) <= 3 * c
    sig = float(np.std(hh[inl]) / np.sqrt(max(inl.sum(), 1))) if inl.sum() > 1 else float("nan")
    return h, sig


def _undistort(camera: Camera, px: np.ndarray) -> np.ndarray:
    r = camera.rays(px)
    return r[:, :2] / r[:, 2:3]


def _wall_pose(view, phi, rho, depth, s0, s1):
    """(pose, distance) of the wall whose floor line is (phi, rho), moved back by
    ``depth``; the origin below where the optical axis meets the plane, clamped."""
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    dist = rho + depth
    axis = view.R[:, 2]
    denom = float(n @ axis[:2])
    if denom < -1e-9:
        hit = view.c2 + (dist / -denom) * axis[:2]
        s_org = float(np.clip((hit - (view.c2 - dist * n)) @ u, s0, s1))
    else:
        s_org = 0.5 * (s0 + s1)
    origin = np.append(view.c2 - dist * n + s_org * u, 0.0)
    # Pose.from_euler(origin, yaw=yaw)'s quaternion, built directly (the same values;
    # scipy's Euler conversion costs ~0.3 ms and this runs once per hypothesis)
    half = 0.5 * math.atan2(n[1], n[0])
    return Pose(origin, [0.0, 0.0, math.sin(half), math.cos(half)]), float(dist)


#: Lines turned up to this much from a wall (and within its baseboard band at both ends
#: of its seen run) are its own baseboard lines: a short or low-resolution run's fitted
#: direction is uncertain by a few degrees (1.7-3.8° measured at 320x240), more than
#: the 1.5° that decides on its own
_SAME_WALL_MAX_TURN_DEG = 10.0


def _same_wall(a, b, view, p: "WallParams") -> bool:
    """Whether hypothesis b is the same wall as a: its floor line no farther behind a's
    than a baseboard top seen as a floor line (or within 3 cm in front) -- parallel
    within 1.5°, or turned up to ``_SAME_WALL_MAX_TURN_DEG`` and inside that band at
    both ends of a's seen run."""
    turn = abs(np.angle(np.exp(1j * (a["phi"] - b["phi"]))))
    if turn > np.radians(_SAME_WALL_MAX_TURN_DEG):
        return False
    H = view.C[2]
    behind = a["rho"] * p.max_baseboard_height / max(H - p.max_baseboard_height, 1e-3)
    if turn <= np.radians(1.5):
        return -0.03 <= b["rho"] - a["rho"] <= behind + 0.03 or \
            abs(b["rho"] - a["rho"]) <= 0.03
    run = a.get("bottom")
    if run is None:
        return False
    ends = _line_points(view, a["phi"], a["rho"], np.array([run["s0"], run["s1"]]))[:, :2]
    nb = np.array([np.cos(b["phi"]), np.sin(b["phi"])])
    d = b["rho"] - (np.asarray(view.c2[:2], float) - ends) @ nb   # b beyond a's ends (m)
    return bool(np.all((d >= -0.03) & (d <= behind + 0.03)))


def _corner_ends(view, band, thr, c, p: "WallParams") -> int:
    """How many ends of the candidate's seen extent (0, 1, 2) stand at a vertical edge
    on its plane (a corner, the wall's end, a door casing): the vertical line at that
    end from 5 cm to 60 cm above the floor is primed and the gradient across it
    (±2 px) sensed at 7 positions 2 px apart around the end; an end counts when 3/4
    of the line is supported at one of them."""
    b = c["bottom"]
    hs = np.linspace(0.05, 0.6, 24)
    ends = np.array([b["s0"], b["s1"]])
    # the run may stop a few pixels short of the corner: probe 7 positions 2 px apart
    # around each end
    e2 = _line_points(view, c["phi"], c["rho"], np.stack([ends, ends + 0.01]), 0.0)
    uv_e = view.project(e2)
    px_per_m = np.hypot(*(uv_e[1] - uv_e[0]).T) / 0.01
    ds = 2.0 / np.maximum(np.nan_to_num(px_per_m, nan=1e3), 1.0)
    s_probe = (ends[:, None] + np.arange(-3, 4)[None, :] * ds[:, None]).ravel()      # (14,)
    pts = _line_points(view, c["phi"], c["rho"], s_probe[:, None], hs[None, :])   # (14, 24, 3)
    up = pts.copy()
    up[..., 2] += 1e-3
    uv2 = view.project(np.stack([pts, up]))
    uv, d = uv2[0], uv2[1] - uv2[0]
    d = d / np.maximum(np.hypot(d[..., 0], d[..., 1]), 1e-12)[..., None]
    nrm = np.stack([-d[..., 1], d[..., 0]], -1)
    cam = view.camera
    ok = np.isfinite(uv).all(-1) & np.isfinite(nrm).all(-1)
    uv, nrm = np.where(ok[..., None], uv, -10.0), np.where(ok[..., None], nrm, 0.0)
    ok &= (uv[..., 0] >= 2) & (uv[..., 0] <= cam.width - 3) & (uv[..., 1] >= band.y0 + 2) \
        & (uv[..., 1] <= band.y1 - 3)
    offs = np.arange(-2.0, 2.5, 1.0)
    q = uv[..., None, :] + offs[:, None] * nrm[..., None, :]
    a, m = band.aligned(q, np.broadcast_to(nrm[..., None, :], q.shape))
    cos_al = np.cos(np.radians(p.alignment_deg))
    sup = ((np.abs(a) >= thr) & (np.abs(a) >= cos_al * m)).any(-1) & ok
    n_ok = ok.sum(1)
    hit = ((n_ok >= 6) & (sup.sum(1) >= 0.75 * np.maximum(n_ok, 1))).reshape(2, -1)
    return int(hit.any(1).sum())


def _continuity(view, band, thr, c, p: "WallParams") -> None:
    """The candidate's ``continuity`` (its run over 0.6 of its visible length, at most
    1; 1 when the run ends at a corner) and ``corners`` (:func:`_corner_ends`), in c."""
    b = c["bottom"]
    cont = min(1.0, b["run_px"] / max(0.6 * b["visible_px"], 1e-9))
    # a run that stops short of the line's visible length may end at a corner
    c["corners"] = _corner_ends(view, band, thr, c, p) if cont < 1.0 else 0
    c["continuity"] = 1.0 if c["corners"] else cont


def _foot_hidden(view, c, p: "WallParams") -> bool:
    """Whether the candidate, were it the top edge of the tallest baseboard, would have
    its foot (the wall's floor line, ``rho (H - h) / H``) below the image over most of
    its extent: then the foot's absence says nothing (the line may be a baseboard's
    top as well as a wall's foot)."""
    H = view.C[2]
    if H <= p.min_baseboard_height:
        return False
    b = c["bottom"]
    rho_w = c["rho"] * (H - min(p.max_baseboard_height, 0.5 * H)) / H
    uv = view.project(_line_points(view, c["phi"], rho_w, np.linspace(b["s0"], b["s1"], 16),
                                   0.0))
    cam = view.camera
    with np.errstate(invalid="ignore"):
        inside = np.isfinite(uv).all(1) & (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1) \
            & (uv[:, 1] >= 0) & (uv[:, 1] <= cam.height - 3)
    return bool(inside.mean() < 0.5)


def _score(c, p: "WallParams"):
    """Evidence terms, quality and ranking key of one sensed candidate (in place)."""
    b, t = c["bottom"], c["top"]
    top_frac = t["frac"] if t is not None else 0.0
    cont = c["continuity"]
    tr = c["texture_ratio"]
    tex = 1.0                         # uninformative: the floor as plain as the wall
    if c["textured_floor"] and np.isfinite(tr):
        # 1 up to half the floor's texture above the line, 0.25 from max_texture_ratio
        tex = float(np.clip(1.0 - 0.75 * (tr - 0.5) / max(p.max_texture_ratio - 0.5, 1e-6),
                            0.25, 1.0))
    c["quality"] = float(b["frac"] * cont * tex * (0.75 + 0.25 * top_frac))
    c["evidence"] = float(b["n_sup"] * cont * (1.0 + 2.0 * top_frac) * max(tex, 1e-3))
    c["terms"] = dict(bottom_fraction=b["frac"], continuity=cont, texture_ratio=tr,
                      top_fraction=top_frac, corners=c["corners"], supported_px=b["n_sup"],
                      run_m=abs(b["s1"] - b["s0"]), step_ratio=b["step_ratio"],
                      baseboard_height=t["h"] if t is not None else float("nan"))
    c["score"] = 0.5 * (b["frac"] + top_frac)


def _plane_floor_line(view: _View, plane: Pose):
    """(phi, rho, n) of the floor line under the vertical plane through ``plane`` whose
    normal is its X axis (normal angle toward the camera, distance from the camera's
    foot, the unit normal in the floor), or None when that axis is not horizontal."""
    R = plane.rotation.as_matrix()
    if np.linalg.norm(R[:2, 0]) < 1e-6 or not np.all(np.isfinite(plane.xyz)):
        return None
    n = R[:2, 0] / np.linalg.norm(R[:2, 0])
    rho = float(n @ (view.c2 - np.asarray(plane.xyz[:2], float)))
    if rho < 0:
        n, rho = -n, -rho
    return float(np.arctan2(n[1], n[0])), rho, n


def _near_candidates(view: _View, near, p: "WallParams"):
    """Candidate floor lines (phi, rho, 0) on a grid around the vertical plane ``near``
    (a pose whose X axis is the plane's horizontal normal, e.g. a plate's): the primed
    wall search of :func:`detect_wall` ``(near=...)``, ``±near_rho_m`` in 1 cm steps and
    ``±near_yaw_deg`` in 1° steps."""
    line = _plane_floor_line(view, near)
    if line is None:
        return []                      # not a vertical plane: no floor line under it
    phi0, rho0, _ = line
    rhos = rho0 + np.arange(-p.near_rho_m, p.near_rho_m + 1e-9, 0.01)
    phis = phi0 + np.radians(np.arange(-p.near_yaw_deg, p.near_yaw_deg + 1e-9, 1.0))
    return [(float(a), float(r), 0.0) for r in rhos if r >= p.min_distance for a in phis]


def _sweep_points(view: _View, phi: float, rhos, max_range: float) -> np.ndarray:
    """Pixels (len(rhos), 61, 2) of the floor lines (phi, rho) at 61 points 0.2 m apart
    along them (NaN where not in the image or beyond ``max_range``): where in the frame
    each swept line is seen, and how far apart neighbouring ones are."""
    rhos = np.asarray(rhos, float)
    s = np.linspace(-max_range, max_range, 61)
    pts = _line_points(view, phi, rhos[:, None], s[None, :], 0.0)
    uv = view.project(pts)
    cam = view.camera
    with np.errstate(invalid="ignore"):
        bad = ~((uv[..., 0] >= 0) & (uv[..., 0] <= cam.width - 1) & (uv[..., 1] >= 0)
                & (uv[..., 1] <= cam.height - 1)
                & (np.hypot(pts[..., 0] - view.c2[0], pts[..., 1] - view.c2[1]) <= max_range))
    uv[bad] = np.nan
    return uv


def _foot_candidates(view, band, thr, cands, p: "WallParams", with_peaks: bool = False):
    """The top-down foot search's new candidate lines (:mod:`._foot_search`), sensed
    with the detector's primed line search (runs only, ``foot.gap_px`` bridged); with
    ``with_peaks`` also every peak of the sweep (new or not)."""
    pf = replace(p, gap_px=p.foot.gap_px)
    new, peaks = _foot.foot_lines(
        cands, lambda lines: _sense_bottoms(view, band, thr, lines, pf,
                                            step=p.foot.step_px, step_ratio=False),
        lambda phi, rs: _sweep_points(view, phi, rs, p.max_range), p.max_range, p.foot)
    return (new, peaks) if with_peaks else new


def _hypotheses(image, camera, camera_in_base, p: "WallParams", t0: float, near=None,
                gray=None):
    """Sensed, scored, ranked wall candidates (dicts) and the state of the search, or a
    failure WallResult.  With ``near`` (a pose), the candidates are the floor lines of
    planes around it instead of the band's long edges."""
    if not isinstance(p, WallParams):
        raise InputError(f"expected WallParams, got {type(p).__name__}", field="params")
    if not isinstance(camera, Camera):
        raise InputError(f"expected a Camera, got {type(camera).__name__}", field="camera")
    if not isinstance(camera_in_base, Pose):
        raise InputError(f"expected a Pose, got {type(camera_in_base).__name__}",
                         field="camera_in_base")
    # (gray: the intensity channel sensed, by default the frame's gray level)
    gray = to_gray(image) if gray is None else gray
    if gray.shape != (camera.height, camera.width):
        raise InputError(f"image is {gray.shape[1]}x{gray.shape[0]} but the camera is "
                         f"{camera.width}x{camera.height}", field="image")
    view = _View(camera, camera_in_base)
    if view.C[2] <= 0:
        return _fail(f"the camera is not above the floor (z = {view.C[2]:.3f} m)", t0)
    rows, rows_cached = _band_rows_cached(view, camera_in_base, p)
    if rows is None:
        return _fail("the floor is not in view (the image lies above the horizon or "
                     "beyond max_range)", t0)
    band = _Band(gray, rows[0], rows[1], p.blur_sigma)
    thr = max(p.min_gradient, p.noise_factor * band.noise)
    cands = _near_candidates(view, near, p) if near is not None else \
        _candidates(*_candidate_edges(band, p), view, p)
    feet, peaks = _foot_candidates(view, band, thr, cands, p, with_peaks=True) \
        if cands and near is None and p.foot_search else ([], [])
    band.foot = dict(peaks=len(peaks), added=len(feet)) if p.foot_search and near is None \
        else None
    if not cands:
        return _fail("no floor–wall boundary below the horizon (no long edge on the floor)",
                     t0)
    bottoms = []
    sensed = list(zip(cands, _sense_bottoms(view, band, thr, cands, p), [False] * len(cands)))
    if feet:
        # the foot search's lines: their pieces between the furniture in front of them
        # are one run (foot.gap_px bridged)
        pf = replace(p, gap_px=p.foot.sense_gap_px) if p.foot.sense_gap_px > 0 else p
        sensed += zip(feet, _sense_bottoms(view, band, thr, feet, pf), [True] * len(feet))
        cands = cands + feet
    for (phi, rho, _support), b, foot in sensed:
        if b is None or b["run_px"] < p.min_run_px or b["frac"] < p.min_bottom_fraction \
                or abs(b["s1"] - b["s0"]) < p.min_run_m or b["step_ratio"] < p.min_step_ratio:
            continue
        bottoms.append(dict(phi=phi, rho=rho, bottom=b, foot=foot))
    if not bottoms:
        return _fail("no floor–wall boundary below the horizon (no candidate line is "
                     "supported along its length)", t0, len(cands))
    bottoms.sort(key=lambda x: -x["bottom"]["n_sup"])
    seen_lines = list(bottoms)  # every line whose run passed: floor seen there (order tests)
    if near is not None and len(bottoms) > 1:
        # the grid's neighbours of the boundary are supported too (±search_px): of the
        # best-supported, keep the one a ±1 px search supports most -- the line on it
        top = [c for c in bottoms if c["bottom"]["n_sup"] >= 0.9 * bottoms[0]["bottom"]["n_sup"]]
        narrow = _sense_bottoms(view, band, thr, [(c["phi"], c["rho"], 0.0) for c in top],
                                replace(p, search_px=1.0))
        bottoms = [top[int(np.argmax([b["n_sup"] if b else 0.0 for b in narrow]))]]
    # one line sensed from several candidates (two contours of one edge, edges split
    # by a ball): keep the best supported -- unless they are two edges (a wall looked
    # along: its baseboard's foot and the lines on its face are 2-3 cm apart on the
    # floor but distinct in the image, and the better-supported may be the top): then
    # keep the nearer
    kept = []
    for c in bottoms:
        dup = next((i for i, o in enumerate(kept)
                    if abs(np.angle(np.exp(1j * (c["phi"] - o["phi"])))) < np.radians(1.5)
                    and abs(c["rho"] - o["rho"]) < 0.03), None)
        if dup is None:
            kept.append(c)
        elif c["rho"] < kept[dup]["rho"] and _two_edges(view, band, thr, kept[dup], c, p):
            # two edges of one polarity: nothing of a wall lies nearer than its foot,
            # the nearer is the foot (the farther a line on its baseboard)
            kept[dup] = c
    bottoms = kept

    scored = []
    rejected = []           # (bottom-up candidates the occlusion evidence turned down)
    fgrad = chroma = None
    ordered = p.order_evidence and near is None
    n_ambiguous = 0
    for c in bottoms[:p.max_verify]:
        b = c["bottom"]
        if not ordered:
            _continuity(view, band, thr, c, p)
            done = [x["evidence"] for x in scored]
            if done and 3 * b["n_sup"] * c["continuity"] <= max(done):
                # cannot beat the best even with a perfect top edge (with the order
                # evidence every verified candidate is kept: a weaker farther one may
                # show the best to stand in front of the wall, and the alternatives are
                # ranked)
                break
        t = None
        if p.use_top_edge:
            t = _sense_top(view, band, thr, c["phi"], c["rho"], b["s0"], b["s1"], p)
            t = t if (t is not None and t["ok"]) else None
        # primed by a plate's plane (near=), a line in its window is that plate's wall
        # unless it is not supported: the ambiguity and texture tests, made for lines
        # found bottom-up, do not apply (the plate is re-found on the line after)
        relaxed = near is not None and p.near_relaxed
        if t is None and not relaxed and (p.require_top_edge or _foot_hidden(view, c, p)):
            # without a top edge above it, a line whose foot (were it a baseboard's
            # top) would lie below the image is as likely the top of a baseboard
            n_ambiguous += t is None and not p.require_top_edge
            continue
        c["top"] = t
        # the floor's texture above the line decides only where no top edge was seen
        # (and abstains on a plane seen far off square: p.texture_max_oblique_deg)
        c["texture_ratio"], c["textured_floor"] = (float("nan"), False) \
            if t is not None or _ord.oblique_deg(view, c) > p.texture_max_oblique_deg \
            else _texture_ratio(view, band, c["phi"], c["rho"], b["s0"], b["s1"],
                                float("nan"), p)
        floor_above = c["textured_floor"] and c["texture_ratio"] >= p.max_texture_ratio
        if t is None and not relaxed and \
                (floor_above or abs(b["s1"] - b["s0"]) < p.min_run_boundary_only_m):
            # floor texture on both sides (a seam, a card's edge, a shadow), or too short
            # a run to tell a wall's foot from a card's or a plank's edge on the floor
            continue
        if ordered:
            # (only the score reads it: not measured on the candidates dropped above)
            _continuity(view, band, thr, c, p)
        _score(c, p)
        if p.occlusion_evidence and not relaxed and \
                c["evidence"] > max((x["evidence"] for x in scored), default=-1.0):
            # occlusion: the floor's lines must not continue behind a wall's foot
            # (bpcsp.detectors._wall_evidence), with or without a top edge; made on a
            # candidate that would rank first (it costs a few ms), so the wall returned
            # has passed it and the alternatives ranked below it are not tested
            if fgrad is None:
                fgrad = _floor_gradient(gray, band, p)
            ev = _occlusion(view, fgrad, c, p)
            if ev["verdict"] is None and ordered:
                ev["verdict"] = _family_verdict(view, band, thr, c, p)
            if ev["verdict"] is None and ordered:
                ev["verdict"] = _crossing_verdict(view, fgrad, c, p)
            if ev["verdict"] is None and p.surface_evidence:
                if chroma is None:
                    chroma = _ord.Chroma(image)
                ev["verdict"] = _surface_verdict(view, chroma, c, band)
            if ev["verdict"] is not None:
                rejected.append(_rejected(view, c, ev["verdict"], p))
                continue
        if "occlusion" in c:
            c["terms"].update({k: c["occlusion"][k] for k in _ev.TERMS})
        scored.append(c)
    scored.sort(key=lambda c: -c["evidence"])
    if ordered and scored:
        if fgrad is None:
            fgrad = _floor_gradient(gray, band, p)
        scored = _order_hypotheses(view, band, thr, fgrad, scored, rejected, p, image,
                                   sensed=seen_lines)
    del scored[p.max_hypotheses:]
    if not scored and rejected:
        return _fail("no floor–wall boundary candidate is a wall: " + rejected[0]["reason"],
                     t0, len(cands), rejected=rejected)
    if not scored:
        if p.require_top_edge:
            reason = "no baseboard top edge above any floor–wall boundary candidate"
        elif n_ambiguous:
            reason = ("no floor–wall boundary candidate is unambiguous (without a top edge "
                      "above it, a line near the image's bottom may be a baseboard's top "
                      "whose foot is out of view)")
        else:
            reason = ("no floor–wall boundary candidate has a wall above it (floor "
                      "texture on both sides)")
        return _fail(reason, t0, len(cands))
    # confidence: quality times the separation from the strongest other wall
    for i, c in enumerate(scored):
        others = [o["evidence"] for j, o in enumerate(scored) if j != i
                  and not _same_wall(c, o, view, p) and not _same_wall(o, c, view, p)]
        e2 = max(others) if others else 0.0
        c["confidence"] = float(c["quality"] * (1.0 - 0.5 * min(1.0, e2 / c["evidence"])))
        c["reason"] = "boundary + baseboard" if c["top"] is not None else "boundary only"
    band.rows_cached = rows_cached
    band.rejected = rejected
    return view, band, thr, cands, scored


def _two_edges(view, band, thr, a, b, p: "WallParams") -> bool:
    """Whether candidates a and b (parallel within 1.5°, within 3 cm on the floor) are
    two edges, not one sensed twice (``WallParams.keep_apart_duplicates``): of one
    polarity (a band of intermediate intensity between them: a face between the floor
    and a lit cap), where their images lie more than ``2 search_px`` apart (at least
    a sixth of a's extent), farther apart at the near end than 1.5 times at the far one
    (as parallel floor lines are in perspective), and each
    is supported on its own line by a ±1 px search at ``min_bottom_fraction`` of the
    samples there.  A line fitted to one edge but tilted against it (supported within
    ``search_px`` where it crosses the edge, 10 px off it at the other end) is not."""
    if not p.keep_apart_duplicates or a["bottom"]["sign"] != b["bottom"]["sign"]:
        # (opposite polarities bound a stripe -- a lit cap, a seam --: one feature)
        return False
    ab = a["bottom"]
    ss = np.linspace(*sorted((ab["s0"], ab["s1"])), 48)
    ua, na = _image_of(view, a["phi"], a["rho"], ss, 0.0)
    # (the lines are parallel within 1.5°: the same s is the point beside)
    ub = view.project(_line_points(view, b["phi"], b["rho"], ss, 0.0))
    sep = np.abs(np.sum((ub - ua) * na, 1))
    apart = np.isfinite(sep) & (sep > 2 * p.search_px)
    if apart.sum() < 8:
        return False
    # parallel floor lines lie farther apart in the image toward the camera: two lines
    # closer together at their near end than at their far one are not parallel (one
    # edge, sensed by two tilted lines)
    pts = _line_points(view, a["phi"], a["rho"], ss[[0, -1]], 0.0)
    near = int(np.argmin(np.hypot(pts[:, 0] - view.c2[0], pts[:, 1] - view.c2[1])))
    s_near, s_far = (sep[0], sep[-1]) if near == 0 else (sep[-1], sep[0])
    if not (np.isfinite(s_near) and np.isfinite(s_far)) or s_near < 1.5 * s_far:
        return False
    cos_al = float(np.cos(np.radians(p.alignment_deg)))
    offs = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
    for c in (a, b):
        uv, nrm = _image_of(view, c["phi"], c["rho"], ss[apart], 0.0)
        ok = np.isfinite(uv).all(1) & np.isfinite(nrm).all(1)
        if ok.sum() < 8:
            return False
        pts = uv[ok][:, None, :] + offs[None, :, None] * nrm[ok][:, None, :]
        g = band.sample(pts)
        v = c["bottom"]["sign"] * (g[..., 0] * nrm[ok][:, None, 0] + g[..., 1] * nrm[ok][:, None, 1])
        k = np.argmax(v, 1)
        r = np.arange(len(k))
        sup = (v[r, k] >= thr) & (v[r, k] >= cos_al * np.hypot(g[r, k, 0], g[r, k, 1]))
        if sup.mean() < p.min_bottom_fraction:
            return False
    return True


def _image_offsets(view, c, rs):
    """Image positions (px along the line's image normal) of the floor lines parallel to
    candidate c at distances ``rs``, at the middle of c's seen extent."""
    b = c["bottom"]
    sm = 0.5 * (b["s0"] + b["s1"])
    uv = view.project(_line_points(view, c["phi"], np.asarray(rs, float), sm, 0.0))
    _, nrm = _image_of(view, c["phi"], c["rho"], np.array([sm]), 0.0)
    return uv @ nrm[0]


#: px between the samples along the parallel lines the family test primes (the
#: detector's own line search uses 3: the family test needs support, not extent)
_FAMILY_STEP_PX = 6.0


def _family_verdict(view, band, thr, c, p: "WallParams"):
    """None, or why the candidate is a floor line: the floor's seams parallel to it go
    on behind it (:func:`bpcsp.detectors._wall_order.family_behind`) -- at the spacing
    they have in front of it (at any angle of view), or as two or more long seams
    behind a plane seen within ``max_oblique_deg`` of square.  The measurements go to
    ``c["family"]``."""
    op = p.order
    H = float(view.C[2])
    fam = _ord.family_behind(
        c["phi"], c["rho"], H, min(p.max_baseboard_height, 0.5 * H),
        lambda cands: _sense_bottoms(view, band, thr, cands, p, step=_FAMILY_STEP_PX,
                                     step_ratio=False),
        p.min_run_px, p.min_run_m, p.max_range, op, p.min_distance,
        image_step=lambda rs: _image_offsets(view, c, rs))
    c["family"] = fam
    if fam["family_periodic"] and "family_grid_m" in fam:
        return (f"it is one of a regular family of parallel floor seams (three more "
                f"behind it, {100 * fam['family_grid_m']:.0f} cm apart)")
    if fam["family_periodic"]:
        return (f"it is one of a regular family of parallel floor seams "
                f"({100 * fam['family_front_m']:.0f} cm apart in front of it and behind)")
    if _ord.oblique_deg(view, c) <= op.max_oblique_deg and \
            fam["family_behind"] >= op.min_family:
        return (f"a repeating family of floor lines parallel to it continues behind it "
                f"({fam['family_behind']} lines, {100 * fam['family_spacing_m']:.0f} cm "
                f"apart)")
    return None


def _foot_below_verdict(view, band, thr, c, p: "WallParams"):
    """None, or why candidate c (no baseboard top verified above it) is the top edge of
    a baseboard: the floor lines where that baseboard's foot would be (``rho (H - h) /
    H`` for h from ``min_baseboard_height`` to ``max_baseboard_height``, every
    centimetre of floor, at least 2 ``search_px`` from c in the image) are sensed in
    one batch, and a step edge supported there over ``order.min_foot_below`` of c's run
    (run tests as any candidate's) is the foot.  Off on planes seen more than
    ``order.max_oblique_deg`` off square.  ``c["below"]``: the fraction found."""
    op = p.order
    c["below"] = 0.0
    H = float(view.C[2])
    if not op.min_foot_below > 0 or c["top"] is not None or H <= p.max_baseboard_height or \
            _ord.oblique_deg(view, c) > op.max_oblique_deg:
        return None
    lo = c["rho"] * (H - p.max_baseboard_height) / H
    hi = c["rho"] * (H - p.min_baseboard_height) / H
    rs = np.arange(lo, hi + 1e-9, 0.01)
    if rs.size == 0:
        return None
    off = np.abs(_image_offsets(view, c, rs) - _image_offsets(view, c, [c["rho"]])[0])
    rs = rs[np.isfinite(off) & (off >= 2 * p.search_px)]
    if rs.size == 0:
        return None
    b = c["bottom"]
    a0, a1 = sorted((b["s0"], b["s1"]))
    best, key = 0.0, (0.0, 0.0)
    for r, o in zip(rs, _sense_bottoms(view, band, thr, [(c["phi"], float(r), 0.0) for r in rs],
                                       p)):
        if o is None or o["run_px"] < p.min_run_px or o["frac"] < p.min_bottom_fraction \
                or o["step_ratio"] < p.min_step_ratio:
            continue
        o0, o1 = sorted((o["s0"], o["s1"]))
        f = max(0.0, min(a1, o1) - max(a0, o0)) / max(a1 - a0, 1e-9)
        best = max(best, f)
        if f >= op.min_foot_below and r > key[0]:
            # the first step edge below the line: the nearest to it on the floor
            key = (float(r), 0.0)
            c["below_line"] = dict(phi=c["phi"], rho=float(r), bottom=o, foot=False)
    c["below"] = float(best)
    c["terms"]["foot_below"] = float(best)
    if best >= op.min_foot_below:
        return (f"a step edge parallel to it is seen below it where a baseboard's foot "
                f"would be ({100 * best:.0f} % of its run): the top edge of a baseboard")
    return None


def _as_foot(view, band, thr, c, p: "WallParams") -> bool:
    """Verify and score candidate c (a line found top-down, ``phi, rho, bottom``) as the
    main search does a bottom-up one: its baseboard top must be verified above it (a
    foot found below a boundary-only line has that line as its top).  In place; False
    when it is no wall hypothesis."""
    b = c["bottom"]
    t = _sense_top(view, band, thr, c["phi"], c["rho"], b["s0"], b["s1"], p)
    if t is None or not t["ok"]:
        return False
    c["top"] = t
    c["texture_ratio"], c["textured_floor"] = float("nan"), False
    _continuity(view, band, thr, c, p)
    _score(c, p)
    return True


def _crossing_verdict(view, fgrad, c, p: "WallParams"):
    """None, or why candidate c is floor: straight segments along the floor's crossing
    lines seen just behind it (:mod:`bpcsp.detectors._wall_crossing`).  The
    measurements go to ``c["crossing"]`` and ``c["terms"]``."""
    if not p.crossing_evidence:
        return None
    b = c["bottom"]
    m = _cross.crossing_behind(view, fgrad, c["phi"], c["rho"], b["s0"], b["s1"],
                               p.min_gradient, p.crossing)
    c["crossing"] = m
    c["terms"].update({k: float(m[k]) for k in _cross.TERMS})
    return _cross.verdict(m, p.crossing)


def _top_of(view, x, y, tol_m: float = 0.03) -> bool:
    """Whether candidate ``y`` lies where candidate ``x``'s verified baseboard top does
    (parallel within 1.5°, its floor line within ``tol_m`` + 2 % of ``rho H / (H -
    h)``): the rule of :func:`_drop_baseboard_tops`."""
    t, H = x["top"], float(view.C[2])
    if t is None or not np.isfinite(t["h"]) or t["h"] >= H:
        return False
    r_top = x["rho"] * H / (H - t["h"])
    return abs(_wrap(y["phi"] - x["phi"])) < np.radians(1.5) and \
        abs(y["rho"] - r_top) <= tol_m + 0.02 * r_top


def _drop_baseboard_tops(view, scored, rejected, p: "WallParams", tol_m: float = 0.03,
                         check=None):
    """A candidate that lies where another one's verified baseboard top does (parallel
    within 1.5°, its floor line within ``tol_m`` of that top edge's, ``rho H / (H -
    h)``) is that wall's baseboard top seen as a floor line: it goes to ``rejected``.
    With ``check`` (:func:`_wall_verdict` of a candidate), a candidate that fails it
    drops only lines that fail it too: a grout line with the next one as its
    "baseboard top" must not turn down the true foot behind it (it is rejected itself
    when it ranks first)."""
    H = float(view.C[2])
    drop = set()
    for i, x in enumerate(scored):
        t = x["top"]
        if i in drop or t is None or not np.isfinite(t["h"]) or t["h"] >= H:
            continue
        r_top = x["rho"] * H / (H - t["h"])
        tops = [j for j, y in enumerate(scored)
                if y is not x and j not in drop
                and abs(_wrap(y["phi"] - x["phi"])) < np.radians(1.5)
                and abs(y["rho"] - r_top) <= tol_m + 0.02 * r_top]
        if tops and check is not None and check(x) is not None:
            # x is no wall itself: it turns down only the lines on it that are no wall
            # either (a grout line with the true foot as its "top" keeps the foot)
            tops = [j for j in tops if check(scored[j]) is not None]
        for j in tops:
            drop.add(j)
            rejected.append(_rejected(
                view, scored[j], f"it is the top edge of the baseboard of the wall "
                f"{x['rho']:.2f} m away ({100 * t['h']:.0f} cm up)", p))
    if p.edge_on_tops:
        _drop_unverified_tops(view, scored, rejected, drop, p, check)
    return [c for j, c in enumerate(scored) if j not in drop]


def _drop_unverified_tops(view, scored, rejected, drop, p: "WallParams", check=None):
    """Seen edge-on (more than ``texture_max_oblique_deg`` off square, where the texture
    test abstains), two boundary-only candidates parallel within 1.5° with opposite
    polarities, the farther where the nearer's baseboard top would lie (``rho H /
    (H - h)`` for h in the baseboard range), are the foot and the top of one baseboard
    whose top the vote missed (blur): the farther goes to ``rejected`` (indices into
    ``drop``), when the nearer passes the wall verdict ``check``."""
    H = float(view.C[2])
    if H <= p.max_baseboard_height:
        return
    for i, x in enumerate(scored):
        if i in drop or x["top"] is not None or \
                _ord.oblique_deg(view, x) <= p.texture_max_oblique_deg:
            continue
        lo = x["rho"] * H / (H - p.min_baseboard_height)
        hi = x["rho"] * H / (H - p.max_baseboard_height)
        tops = [j for j, y in enumerate(scored)
                if y is not x and j not in drop and y["top"] is None
                and y["bottom"]["sign"] != x["bottom"]["sign"]
                and abs(_wrap(y["phi"] - x["phi"])) < np.radians(1.5)
                and lo <= y["rho"] <= hi]
        if tops and check is not None and check(x) is not None:
            continue
        for j in tops:
            drop.add(j)
            h = H * (1.0 - x["rho"] / scored[j]["rho"])
            rejected.append(_rejected(
                view, scored[j], f"seen edge-on, it is the (unverified) top edge of the "
                f"baseboard of the wall {x['rho']:.2f} m away ({100 * h:.0f} cm up)", p))


def _surface_verdict(view, chroma, c, band) -> "str | None":
    """The reason candidate c is not a wall when the surface where its plane would be
    seen has the floor's colour (:func:`._wall_surface.surface_above`: floor on both
    sides), else None; the measurements go to ``c["terms"]``."""
    if not hasattr(band, "floor_rg"):
        band.floor_rg = _floor_chroma(view, chroma, band)
    c["surface"] = sf = _surf.surface_above(view, chroma, c, _line_points, band.floor_rg)
    c.setdefault("terms", {}).update({k: sf[k] for k in _surf.TERMS})
    if sf["floor_like"]:
        return (f"the surface where its wall would stand has the floor's colour (rg "
                f"distance {sf['above_to_front']:.3f} to the floor in front of it, the "
                f"floor {sf['floor_sat']:.3f} from gray): floor on both sides")
    return None


def _floor_chroma(view, chroma, band):
    """rg chromaticity of the floor nearest the camera: the band's bottom tenth of the
    frame (None for a gray frame)."""
    if not chroma.ok:
        return None
    cam = view.camera
    y0 = max(band.y0, int(0.88 * cam.height))
    ys, xs = np.mgrid[y0:cam.height - 1:4, 2:cam.width - 2:8]
    uv = np.stack([xs.ravel(), ys.ravel()], -1).astype(float)
    _, ok = view.floor_points(uv, view.C[2] * 20 + 10.0)
    return chroma.median(uv[ok])


def _floor_gradient(gray, band, p: "WallParams") -> "_ev.FloorGradient":
    """The frame's floor gradient for the wall evidence, its rows computed as they are
    read (the wall band's own blur and Sobel reused inside the band)."""
    return _ev.FloorGradient(gray, p.blur_sigma, sensor=band.sensor, band=band)


def _occlusion(view, fgrad, c, p: "WallParams") -> dict:
    """:func:`._wall_evidence.assess` of candidate c over its seen run and the line's
    visible stretch, kept in ``c["occlusion"]``."""
    b = c["bottom"]
    vis_s, _ = _line_samples(view, c["phi"], c["rho"], 0.0, p.max_range, 3.0)
    visible = (float(vis_s.min()), float(vis_s.max())) if vis_s.size else (b["s0"], b["s1"])
    c["occlusion"] = _ev.assess(view, fgrad, fgrad, c["phi"], c["rho"], b["s0"], b["s1"],
                                visible, c["corners"], p.gap_px, p.max_range)
    return c["occlusion"]


def _wall_verdict(view, band, thr, fgrad, c, p: "WallParams", chroma, floor_ref):
    """None when candidate c passes the occlusion evidence, the floor-seam family test
    and (``order_colour``) the colour of the surface in front of it, else the reason it
    is not a wall.  Each measurement is made once per candidate and its values go to
    ``c["terms"]``."""
    ev = c["occlusion"] if "occlusion" in c else _occlusion(view, fgrad, c, p)
    if ev["verdict"] is not None:
        return ev["verdict"]
    c["terms"].update({k: ev[k] for k in _ev.TERMS})
    if "family" not in c:
        v = _family_verdict(view, band, thr, c, p)
        if v is not None:
            c["terms"].update({k: float(c["family"][k]) for k in _ord.TERMS})
            ev["verdict"] = v
            return v
    if "family" in c:          # measured here or in the main loop: in the record either way
        c["terms"].update({k: float(c["family"][k]) for k in _ord.TERMS})
    if "crossing" not in c:
        v = _crossing_verdict(view, fgrad, c, p)
        if v is not None:
            ev["verdict"] = v
            return v
    if "below" not in c:
        v = _foot_below_verdict(view, band, thr, c, p)
        if v is not None:
            ev["verdict"] = v
            return v
    if p.surface_evidence and "surface" not in c:
        v = _surface_verdict(view, chroma, c, band)
        if v is not None:
            ev["verdict"] = v
            return v
    if p.order_colour and "front" not in c:
        c["front"] = fr = _ord.surface_of_front(view, chroma, c, _line_points, floor_ref)
        c["terms"].update(front_to_floor=fr["front_to_floor"],
                          front_to_wall=fr["front_to_wall"])
        if fr["on_wall"]:
            ev["verdict"] = (f"the surface just in front of it has its wall's colour, not "
                             f"the floor's (rg distance {fr['front_to_wall']:.3f} to the "
                             f"wall above, {fr['front_to_floor']:.3f} to the floor): a "
                             f"line on a wall")
            return ev["verdict"]
    return None


def _order_hypotheses(view, band, thr, fgrad, scored, rejected, p: "WallParams",
                      image=None, sensed=()):
    """Objects stand in front of walls: demote a ranked candidate that would hide a
    farther one seen beyond its own ends (``_wall_order.hidden_split``; or, with the
    colour tests, right behind it over floor-coloured ground); whichever candidate
    ranks first must pass :func:`_wall_verdict`.  Demoted and failing candidates go to
    ``rejected`` with the reason."""
    op = p.order
    chroma = _ord.Chroma(image if image is not None else band.gray)
    floor_ref = _floor_chroma(view, chroma, band)

    def check(c):
        return _wall_verdict(view, band, thr, fgrad, c, p, chroma, floor_ref)

    scored = _drop_baseboard_tops(view, list(scored), rejected, p, check=check)

    for _ in range(2 * len(scored) + 1):
        if not scored:
            break
        first = scored[0]
        v = check(first)
        if v is not None:
            rejected.append(_rejected(view, first, v, p))
            scored.pop(0)
            foot = first.get("below_line") if first.get("below", 0.0) >= \
                op.min_foot_below else None
            if foot is not None and _as_foot(view, band, thr, foot, p):
                # the baseboard's foot found below it is a hypothesis of its own: with
                # its top edge (the line rejected) verified, it is scored and ranked
                scored.append(foot)
                scored.sort(key=lambda c: -c["evidence"])
            continue
        witness = None
        for o in scored[1:] if _ord.oblique_deg(view, first) <= op.max_oblique_deg else ():
            if _same_wall(first, o, view, p) or _same_wall(o, first, view, p):
                continue
            if o.get("foot") and not p.foot.witness:
                continue       # a swept line is a wall hypothesis, not a floor witness
            beyond, inside = _ord.hidden_split(view, first, o)
            where = None
            if beyond >= op.min_covered:
                f, where = beyond, "beyond its own ends"
            elif inside >= op.min_covered and p.order_colour and \
                    _ord.floor_between(view, chroma, first, o, _line_points) is True:
                f, where = inside, "over floor-coloured ground behind it"
            if where is None:
                continue
            # the farther line need not be a wall: a floor edge seen where the nearer
            # "wall" would hide it shows that one to be bounded (it ranks next and
            # must pass check() to be returned)
            witness = (o, f, where)
            break
        if witness is None and _ord.oblique_deg(view, first) <= op.max_oblique_deg:
            # a farther floor line sensed above the candidate's own run (verified or
            # not): a wall there would hide it (_wall_order.seen_above)
            f, o = _ord.seen_above(view, first, sensed, float(view.C[2]),
                                   min(p.max_baseboard_height, 0.5 * float(view.C[2])),
                                   op.min_seen_above, op.max_seen_turn_deg)
            if o is not None:
                witness = (o, f, "above its own run")
        if witness is None:
            break
        o, f, where = witness
        first["terms"]["hidden_beyond"] = f
        rejected.append(_rejected(
            view, first, f"a farther floor line ({o['rho']:.2f} m) is seen where its wall "
            f"would hide it ({100 * f:.0f} % of that line's run, {where}): an "
            f"object or a shadow in front of the wall", p))
        scored.pop(0)
        scored.sort(key=lambda c: -c["evidence"])
    return scored


def _rejected(view, c, reason: str, p: "WallParams") -> dict:
    """The record of a candidate turned down by the occlusion evidence."""
    b = c["bottom"]
    pose, dist = _wall_pose(view, c["phi"], c["rho"], 0.0, *sorted((b["s0"], b["s1"])))
    ev = c.get("occlusion") or {}
    return {"distance_m": float(dist), "yaw_deg": float(np.degrees(pose.euler[0])),
            "supported_px": float(b["n_sup"]), "reason": reason,
            **{k: float(ev[k]) for k in _ev.TERMS if k in ev},
            **{k: float(c["crossing"][k]) for k in _cross.TERMS if "crossing" in c},
            **{k: float(c["surface"][k]) for k in _surf.TERMS if "surface" in c}}


def _abstention(view, best, p: "WallParams"):
    """(why no wall is bound, whether the hypotheses are kept) for the best candidate
    ``best``, or (None, False) when it is bound.  No wall: its foot seen over less floor
    than a piece of furniture is wide (``min_bound_run_m``: a box's front edge; its
    hypotheses are not kept -- what was seen may be furniture, and on held-out rooms
    they held a false outlet and no cover); boundary only, seen from the front, below
    ``min_confidence_boundary_only``; any best below ``min_confidence``."""
    run_m = abs(best["bottom"]["s1"] - best["bottom"]["s0"])
    head = "no floor–wall boundary candidate is clearly a wall (the best, "
    if run_m < p.min_bound_run_m:
        return (head + f"{best['reason']}, is seen over {run_m:.2f} m of floor < "
                f"{p.min_bound_run_m:g} m: a piece of furniture's edge is as long)", False)
    if best["top"] is None and best["confidence"] < p.min_confidence_boundary_only and \
            _ord.oblique_deg(view, best) <= p.order.max_oblique_deg:
        return (head + f"boundary only and seen from the front, has confidence "
                f"{best['confidence']:.2f} < {p.min_confidence_boundary_only:g})", True)
    if best["confidence"] < p.min_confidence:
        d_best = _wall_pose(view, best["phi"], best["rho"], 0.0,
                            *sorted((best["bottom"]["s0"], best["bottom"]["s1"])))[1]
        return (head + f"{best['reason']} at {d_best:.2f} m, has confidence "
                f"{best['confidence']:.2f} < {p.min_confidence:g})", True)
    return None, False


def _farther_verdict(view, band, thr, best, p: "WallParams", image):
    """Why ``best`` is not bound (a farther floor boundary seen above it over floor:
    :mod:`._farther_foot`), or None.  Tested on planes seen near square only."""
    fp = p.farther
    if _ord.oblique_deg(view, best) > fp.max_oblique_deg:
        return None
    b = best["bottom"]
    sm = 0.5 * (b["s0"] + b["s1"])

    def image_pos(phi, rs):
        uv = view.project(_line_points(view, phi, np.asarray(rs, float), sm, 0.0))
        _, nrm = _image_of(view, phi, best["rho"], np.array([sm]), 0.0)
        return uv @ nrm[0]

    lines = _far.farther_lines(best, float(view.C[2]), p.max_baseboard_height, image_pos, fp)
    if not lines:
        return None
    pf = replace(p, gap_px=fp.gap_px)
    sensed = _sense_bottoms(view, band, thr, lines, pf, step=3.0, step_ratio=False)
    chroma = _ord.Chroma(image if image is not None else band.gray)
    o, inside = _far.farther_witness(view, best, lines, sensed, chroma, _line_points,
                                     _ord.hidden_split, _ord.floor_between, fp)
    if o is None:
        return None
    d = _wall_pose(view, best["phi"], best["rho"], 0.0, *sorted((b["s0"], b["s1"])))[1]
    return (f"no floor–wall boundary candidate is clearly a wall (the best, at {d:.2f} m, "
            f"has a farther floor boundary {o['rho'] - best['rho']:.2f} m behind it seen "
            f"over floor where its wall would hide it ({100 * inside:.0f} % of its run): an "
            f"object or a shadow in front of the wall)")


def _edge_foot(view, band, thr, best, p: "WallParams"):
    """Seen edge-on, the foot below ``best`` when ``best`` is its baseboard's top
    (:mod:`._edge_foot`): the foot as a verified candidate (its top ``best``), False
    when a line is there but does not verify as a foot, None when there is none."""
    ep = p.edge
    if _ord.oblique_deg(view, best) <= ep.min_oblique_deg:
        return None

    def image_pos(rs):
        return _image_offsets(view, best, rs)

    lines = _edge.foot_lines(best, float(view.C[2]), image_pos, ep)
    if not lines:
        return None
    sensed = [o if o is not None and o["run_px"] >= p.min_run_px and
              o["frac"] >= p.min_bottom_fraction and o["step_ratio"] >= p.min_step_ratio
              else None for o in _sense_bottoms(view, band, thr, lines, p)]
    foot = _edge.foot_below(best, lines, sensed, ep)
    if foot is None:
        return None
    if not _as_foot(view, band, thr, foot, p):
        return False
    # the foot must hold the refinement's ridge points (its first round's search): a
    # faint one that does not would fail the refinement -- then keep the line bound
    fb = foot["bottom"]
    f0, f1 = sorted((fb["s0"], fb["s1"]))
    if len(_ridge_points(view, band, thr, foot["phi"], foot["rho"], 0.0, f0, f1, fb["sign"],
                         p, p.search_px, floor_most=True, floor_half=2 * p.search_px,
                         spacing=2.0, step=0.5)) < 10:
        return None
    foot["confidence"] = best["confidence"]
    foot["reason"] = "boundary + baseboard"
    foot["terms"]["edge_foot_below_m"] = float(best["rho"] - foot["rho"])
    return foot


def _bound_or_fail(out, p: "WallParams", t0: float, near, image=None):
    """None when the search's output ``out`` binds its best hypothesis, else the failure
    WallResult: no wall rather than a doubtful one (the search falls back to the
    unbound space, and where the doubt is the ranking's, all hypotheses -- best first,
    the best included -- stay for the target's own evidence to vote on)."""
    if isinstance(out, WallResult):
        return out
    view, band, thr, cands, scored = out
    best = scored[0]
    why, keep = _abstention(view, best, p) if near is None else (None, False)
    band.edge_foot = None
    if why is None and near is None and p.farther_evidence:
        why, keep = _farther_verdict(view, band, thr, best, p, image), True
    if why is None and near is None and p.edge_foot:
        foot = _edge_foot(view, band, thr, best, p)
        if foot is False:
            why, keep = ("no floor–wall boundary candidate is clearly a wall (the best, seen "
                         "edge-on, has a parallel line where its baseboard's foot would be, "
                         "not verified as a foot)"), True
        elif foot is not None:
            band.edge_foot = foot
    if why is None:
        return None
    return _fail(why, t0, len(cands), rejected=list(getattr(band, "rejected", ())),
                 alternatives=[_as_hypothesis(view, c, p) for c in scored] if keep else ())


def _colour_hypotheses(image, camera, camera_in_base, p: "WallParams", t0: float) -> list:
    """The search's outputs on the frame's two chroma channels
    (:func:`._colour_boundary.chroma_channels`; none for a gray frame or a band of one
    colour): a foot whose luminance step vanishes is seen there."""
    view = _View(camera, camera_in_base)
    if view.C[2] <= 0:
        return []
    rows, _ = _band_rows_cached(view, camera_in_base, p)
    if rows is None:
        return []
    outs = []
    for ch in _colour.chroma_channels(image, rows[0], rows[1], p.colour_gain,
                                      p.colour_min_eta, p.colour_min_layered):
        o = _hypotheses(image, camera, camera_in_base, p, t0, gray=ch)
        if not isinstance(o, WallResult):
            o[1].channel = "colour"
            outs.append(o)
    return outs


def _as_hypothesis(view, c, p: "WallParams") -> WallHypothesis:
    b = c["bottom"]
    depth = p.baseboard_depth if c["top"] is not None else 0.0
    s0, s1 = sorted((b["s0"], b["s1"]))
    pose, dist = _wall_pose(view, c["phi"], c["rho"], depth, s0, s1)
    return WallHypothesis(pose=pose, distance=dist, confidence=c["confidence"],
                          quality=c["quality"], evidence=c["evidence"], reason=c["reason"],
                          terms=dict(c["terms"]))


_DEFAULT_PARAMS: list = []


def _default_params() -> "WallParams":
    """One ``WallParams()`` per process (frozen; its checks cost ~0.2 ms per frame)."""
    if not _DEFAULT_PARAMS:
        _DEFAULT_PARAMS.append(WallParams())
    return _DEFAULT_PARAMS[0]


def detect_walls(image, camera: Camera, camera_in_base: Pose, *,
                 params: "WallParams | None" = None) -> list:
    """All wall hypotheses in ``image``, best first (empty when there is none).

    The first is the wall :func:`detect_wall` refines and returns; the others have the
    pose of their candidate line (see :class:`WallHypothesis`).  Same arguments as
    :func:`detect_wall`.
    """
    t0 = time.perf_counter()
    p = params or _default_params()
    out = _hypotheses(image, camera, camera_in_base, p, t0)
    if isinstance(out, WallResult):
        return []
    view, _, _, _, scored = out
    return [_as_hypothesis(view, c, p) for c in scored]


def detect_wall(image, camera: Camera, camera_in_base: Pose, *,
                params: "WallParams | None" = None, near: Pose | None = None) -> WallResult:
    """Detect the wall whose floor–wall boundary is seen in ``image``.

    Parameters
    ----------
    image : ndarray
        Gray or BGR image (8/16-bit or float in [0, 1]) of ``camera``'s size.
    camera : Camera
        Intrinsics (distortion is handled: lines are fitted on the undistorted plane).
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link; the floor is base_link's z = 0.
    params : WallParams, optional
    near : Pose, optional
        Prime the search with a plane: a pose (in base_link) whose X axis is the
        plane's horizontal normal, e.g. a plate found on the unbound pose space.  Only
        floor lines within ``params.near_rho_m`` and ``params.near_yaw_deg`` of its foot
        are sensed (top-down, in one batch), instead of the band's long edges; the
        evidence, scoring and refinement are the same.  This is how a target votes for
        the wall it lies on when the bottom-up candidates missed it (issue 16).

    Returns
    -------
    WallResult
        Truthy with the best wall hypothesis's pose in base_link (refined), its
        ``confidence``, ``reason`` ("boundary only" / "boundary + baseboard") and the
        other hypotheses as ``alternatives``; falsy with a ``reason`` when the floor is
        not in view or no floor line below the horizon qualifies.  Never raises for an
        image without a wall; raises :class:`~bpcsp.errors.InputError` for malformed
        input.
    """
    t0 = time.perf_counter()
    p = params or _default_params()
    out = _hypotheses(image, camera, camera_in_base, p, t0, near=near)
    fail = _bound_or_fail(out, p, t0, near, image)
    if near is None and p.colour_retry and (fail is not None or out[4][0]["top"] is None):
        # no wall, or one without a baseboard top, in the gray frame: the foot may be
        # seen in colour only (bpcsp.detectors._colour_boundary; a baseboard's top
        # seen in gray is then taken for the foot).  Without a wall, the most
        # confident wall bound on the chroma channels; with a boundary-only one, a
        # wall of the chroma channels whose verified baseboard top is that line
        gray_best = None if fail is not None else out[4][0]
        for alt in _colour_hypotheses(image, camera, camera_in_base, p, t0):
            if _bound_or_fail(alt, p, t0, near, image) is not None:
                continue
            a = alt[4][0]
            if gray_best is None:
                if fail is not None or a["confidence"] > out[4][0]["confidence"]:
                    out, fail = alt, None
            elif _top_of(out[0], a, gray_best) and (out[4][0] is gray_best or
                                                   a["confidence"] > out[4][0]["confidence"]):
                out = alt
    if fail is not None:
        return fail
    view, band, thr, cands, scored = out
    best = scored[0]
    foot = getattr(band, "edge_foot", None)
    if foot is not None:
        best = foot          # seen edge-on: the foot below its baseboard's top (_edge_foot)

    # refinement: sub-pixel ridge points, robust line fits
    phi, rho = best["phi"], best["rho"]
    b, t = best["bottom"], best["top"]
    s0, s1 = sorted((b["s0"], b["s1"]))
    h = t["h"] if t is not None else float("nan")
    f = 0.5 * (camera.fx + camera.fy)
    half, floor_half = p.search_px, 2 * p.search_px
    sig = np.full(2, np.nan)
    rms, n_in = float("nan"), 0
    bot_px = top_px = np.zeros((0, 2))
    n_rounds = max(1, p.refine_iterations)
    for it in range(n_rounds):
        last = it == n_rounds - 1
        # earlier rounds only move the line: sparser samples, coarser steps
        bot_px = _ridge_points(view, band, thr, phi, rho, 0.0, s0, s1, b["sign"], p, half,
                               floor_most=True, floor_half=floor_half,
                               spacing=1.0 if last else 2.0, step=0.25 if last else 0.5)
        if len(bot_px) < 10:
            break
        phi2, rho2, sig, rms, n_in = _fit_bottom(view, _undistort(camera, bot_px), f,
                                                 p.loss_scale_px, phi, rho, s0, s1)
        if not np.isfinite(phi2) or not np.isfinite(rho2) or rho2 <= 0:
            return _fail("the line fit did not converge", t0, len(cands))
        phi, rho = phi2, rho2
        half = floor_half = p.refine_search_px
    if len(bot_px) < 10:
        return _fail("too few ridge points on the floor–wall boundary", t0, len(cands))
    h_sig = float("nan")
    if t is not None:
        # the top edge's height on the refined plane (the plane from the bottom alone)
        for _ in range(1):
            top_px = _ridge_points(view, band, thr, phi, rho, h, s0, s1, t["sign"], p,
                                   p.refine_search_px, spacing=2.0)
            if len(top_px) < 5:
                break
            h, h_sig = _fit_height(view, top_px, phi, rho, h, p.loss_scale_px, p)

    depth = p.baseboard_depth if t is not None else 0.0
    pose, dist = _wall_pose(view, phi, rho, depth, s0, s1)
    n = np.array([np.cos(phi), np.sin(phi)])
    ends = _line_points(view, phi, rho, np.array([s0, s1]), 0.0)
    ends_wall = ends - np.append(depth * n, 0.0)
    top_line = view.project(_line_points(view, phi, rho, np.array([s0, s1]), h)) \
        if t is not None else None
    # resolution limit: where the baseboard's face is only a few pixels wide in the
    # image (a high camera looking along the wall) the floor-side edge blurs into the
    # top edge and the line found may sit anywhere between them; mistaking one for
    # the other moves the floor line by rho * h / (H - h).  Report it in the sigma.
    face_px = float("nan")
    merged = False
    dist_sigma = float(sig[1])
    if t is not None:
        ss = np.linspace(s0, s1, 16)
        ub, nb = _image_of(view, phi, rho, ss, 0.0)
        ut = view.project(_line_points(view, phi, rho, ss, h))
        face_px = float(np.nanmedian(np.abs(np.sum((ut - ub) * nb, 1))))
        if face_px < p.merge_px:
            merged = True
            ambiguity = rho * h / max(view.C[2] - h, 1e-6)
            dist_sigma = float(np.hypot(dist_sigma, 0.5 * ambiguity))
    own = WallHypothesis(pose=pose, distance=dist, confidence=best["confidence"],
                         quality=best["quality"], evidence=best["evidence"],
                         reason=best["reason"], terms=dict(best["terms"]))
    alts = tuple(_as_hypothesis(view, c, p) for c in scored[1:])
    return WallResult(
        pose=pose, score=float(best["score"]), reason=best["reason"],
        confidence=float(best["confidence"]), alternatives=alts, distance=float(dist),
        baseboard_height=float(h) if t is not None else float("nan"),
        bottom_line_px=view.project(ends), top_line_px=top_line, extent_base=ends_wall,
        yaw_sigma=float(sig[0]), distance_sigma=dist_sigma, rms_px=rms,
        n_points=int(len(bot_px) + len(top_px)), n_candidates=len(cands),
        timing_ms=(time.perf_counter() - t0) * 1e3,
        details=dict(n_verified=len(scored), threshold=thr, n_inliers=n_in,
                     bottom_fraction=b["frac"], top_fraction=t["frac"] if t else 0.0,
                     top_eligible=t["eligible"] if t else 0.0, face_px=face_px,
                     merged=merged, height_sigma=h_sig, band_rows=(band.y0, band.y1),
                     band_rows_cached=band.rows_cached,
                     rejected=list(getattr(band, "rejected", ())),
                     hypothesis=own,
                     **({"foot_search": band.foot} if getattr(band, "foot", None) else {})))

