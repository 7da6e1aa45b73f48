"""SenseParams: every tolerance and threshold of sense()."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..features import EdgeParams
from ..features._matching import WAVE1, WAVE2, Tolerances

__all__ = ["SenseParams"]


@dataclass(frozen=True)
class SenseParams:
    """Every tolerance and threshold of sense(); defaults are the thesis's values
    where it gives one (4.3.2-4.3.7), ours (documented) where it does not.

    Attributes
    ----------
    wave1, wave2 : Tolerances
        Matching tolerances: thesis wave 1 (0.20, 0.50, 10°), wave 2 (0.008, 0.08, 10°).
    max_matches_per_feature : int or None
        k of the thesis's k-NN pre-selection in wave 1 (ours: 10, its example).
    pairing : {"second-order", "exhaustive"}
        Thesis 4.3.3 heuristic (L*N - 1 pairs examined per back-projection) or all
        C(L,2)*N^2 pairs.
    pair_angle_deg : float
        Angle-similarity filter of match pairs (thesis: 10°).
    pair_scale_tol : float
        Scale-similarity filter: allowed relative difference of the two matches'
        length ratios (ours: 0.15; the thesis gives no figure).
    min_translation : float
        Translations shorter than this (image widths) have no meaningful direction
        and pass the angle filter (ours).
    min_pair_separation_px : float
        Below this midpoint separation (in the back-projection) the two-midpoint scale
        is ill-conditioned and the length ratios give the scale (DESIGN.md 8.1).
    min_matched_features : int
        Wave 2 must match at least this many features (thesis: 2).
    pose_method : {"manifold", "pnp"}
        "manifold": fit (x, y, z, yaw) of an upright model to the fitted outline
        (DESIGN.md 8.3); "pnp": the thesis's free solvePnP on the fitted points.
    max_fit_rms_px : float
        A fitted outline that no upright pose reproduces within this RMS (and 4% of
        its size) is rejected as not an upright object.
    validate_before_clustering : bool
        DESIGN.md 8.4 (True) or the thesis's order (False).
    refine : bool
        Constrained pose refinement against the image edges (issue 3, item 7).
    refine_free : tuple of str
        Components refined; the others are held (z at the nominal height).
    max_height_leverage : float or None
        Unbound, hold z at the nominal height only while range / |camera height -
        nominal height| is at most this; beyond it the z-free refinement's pose (the
        outline's scale fixes the range) is the output.  None (the default): always
        held.  Measured at 14: a switch at 48 in seen from a camera raised to 1.1 m
        (leverage 16-24) has its median range error 38 -> 20 mm and one false switch
        fewer in 48 images; but the thermostat example at 60 in (tests/
        test_example_thermostat.py) goes 8.4 -> 18 mm, and at 8 the rooms lost two
        outlets.  Which is better depends on how well the model's outline predicts the
        image at that range, not on the leverage alone, so it is off.
    refine_alternatives : int
        Besides a cluster's strongest fit, refine up to this many of its fits whose
        yaw differs by more than 10° and keep the one that passes with the best score.
    height_relax : float
        Before refinement, value ± tolerance constraints (height) are checked with the
        tolerance widened by this factor on the z of the fitted outline; the strict
        check runs after refinement on a z-free fit to the image edges.
    nms_distance : float
        Detections closer than this (metres) are one object; the stronger is kept
        (ours: 0.15 m, closer than two wall plates can sit side by side).
    min_score : float
        Final score (wave-2 strength at the refined pose, one image edge per model
        edge) below which a detection is dropped (ours: 0.1, i.e. the final outline
        must still lie on image edges; 0 keeps the thesis's behaviour).
    min_edge_coverage, min_edges_seen : float, int
        At the final pose, a model edge counts as seen when image edges cover this
        fraction of it, and at least ``min_edges_seen`` edges must be seen.  Ours: one.
        Two would remove hypotheses resting on a single long line (the end of a wall
        covers one edge of a plate on it) but also the taped white covers of which
        only the shadowed bottom edge shows: on the protocol's challenge scenario at
        45° it costs 12 of 19 true positives.  ``min_edges_seen_on_wall`` (ours: one)
        applies on a bound wall.  Two was tried there (a hypothesis on the line has
        one free component, so one image line crossing the wall line "explains" it);
        with the height check on a z-free refinement it removed no false positive on
        the decoy and challenge scenarios, but it cost 17 of 40 taped covers at 45°.
    score_dist_px : float
        Image edges within this distance of a projected model edge cover it (final
        score and ``min_edge_coverage``).  Ours: 2.5 px.  A plate 6 mm thick with a
        bevelled rim shows its outline as up to three parallel edges: where the rim
        meets the wall (the model's outline), where it meets the flat face (a bevel's
        width inside) and the shadow line below; at the protocol's ranges those lie
        1-2.5 px apart, and on a white cover often only the face edge shows.  With
        1.5 px a cover held at the right place on a bound wall scored 0.
    feature_roi, roi_margin_px : bool, float
        Step 1 looks for image edges only where the primed model can be: the bounding
        box of every back-projection's outline, widened by ``roi_margin_px`` plus half
        the largest outline (a fit may move its back-projection that far and stay in
        the pose space).  An edge outside it can support no detection; with a wall
        bound the box is a band along the wall.  It also keeps only image edges whose
        direction some bp_feature has (within the wave tolerances, the 8 degrees the
        sub-pixel fit may turn an edge and ``orientation_margin_deg`` for the pose
        refinement): on a bound wall the outline's edges run in a few directions.
        False: the whole image, every direction (thesis).
    line_pairing : {"both", "first-order", "pairs"}
        How fits are made on a bound wall, where the pose space is a line and each
        back-projection's scale is known: "first-order" makes one fit per wave-1
        match (a translation), "pairs" pairs matches exhaustively (few
        back-projections, so C(L,2)*N^2 is affordable) with the scale filter
        ``line_pair_scale_tol`` (ours: 0.3, as occlusion shortens edges), "both"
        (ours) takes the union.  Second-order lists of a line's few back-projections
        rarely put two weak edges of a taped cover next to each other.
    border_px : float
        A detection's whole outline must lie this far inside the image: a plate cut by
        the image border has too little outline to be localised (ours).
    min_area_px : float
        Smallest projected outline area accepted (ours: 40 px², e.g. 2 px x 20 px);
        an edge-on or distant outline of a pixel's width is any two parallel lines.
    inner_features : bool
        After the final tests, the inner features the model declares (receptacle faces,
        screws, a toggle) are measured top-down where each detection's pose puts them
        (:func:`bpcsp.features.verify_inner_features`); a detection whose measurable
        features are mostly missing while its face shows structure (some required
        feature's boundary supported at least ``inner_structure_support``) is rejected
        with the count in its reason; a featureless face (a plate under tape, a blank
        plate) is undetermined and passes.  A model without inner features is not
        affected.  Off by default: measured on the 600 protocol images it cost 1.2 points
        of TP with the wall first (79.0% against 80.2%) and 1.8 without it, and on 24
        room images it removed true covers (TP 21% against 29%) and no false positive.
        The Detector checks them instead, on a grid of poses around each fit
        (``HierarchyParams.plate_check``, bpcsp/detectors/_plate_check.py).
    edges : EdgeParams
        Image feature extraction.
    """

    wave1: Tolerances = WAVE1
    wave2: Tolerances = WAVE2
    max_matches_per_feature: int | None = 10
    pairing: str = "second-order"
    pair_angle_deg: float = 10.0
    pair_scale_tol: float = 0.15
    min_translation: float = 0.005
    min_pair_separation_px: float = 6.0
    min_matched_features: int = 2
    pose_method: str = "manifold"
    max_fit_rms_px: float = 1.5
    validate_before_clustering: bool = True
    refine: bool = True
    refine_free: tuple = ("x", "y", "yaw")
    max_height_leverage: float | None = None
    height_relax: float = 2.0
    refine_alternatives: int = 2
    nms_distance: float = 0.15
    min_score: float = 0.1
    border_px: float = 1.0
    min_edge_coverage: float = 0.3
    min_edges_seen: int = 1
    min_edges_seen_on_wall: int = 1
    line_pairing: str = "both"
    line_pair_scale_tol: float = 0.3
    min_area_px: float = 40.0
    score_dist_px: float = 2.5
    feature_roi: bool = True
    roi_margin_px: float = 24.0
    orientation_margin_deg: float = 5.0
    inner_features: bool = False
    inner_structure_support: float = 0.5
    edges: EdgeParams = field(default_factory=EdgeParams)

    def __post_init__(self):
        for name, allowed in (("pairing", ("second-order", "exhaustive")),
                              ("line_pairing", ("both", "first-order", "pairs")),
                              ("pose_method", ("manifold", "pnp"))):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"{name}: expected one of {', '.join(map(repr, allowed))}, "
                                 f"got {value!r}")
        bad = set(self.refine_free) - {"x", "y", "z", "yaw"}
        if bad:
            raise ValueError(f"refine_free: unknown components {sorted(bad)}")

    def with_(self, **changes) -> "SenseParams":
        return replace(self, **changes)
