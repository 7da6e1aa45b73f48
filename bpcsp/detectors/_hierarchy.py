"""The hierarchical search's parameters: what the wall-first search tries, in what
order, and what a candidate must show to be kept (:class:`bpcsp.detectors.Detector`).

One dataclass, not thirty attributes set in the detector's constructor: a caller
changes a rule with ``dataclasses.replace(Detector.hierarchy, rule=value)`` or passes
``Detector(..., hierarchy=HierarchyParams(...))``; each field's comment says what it
does, its default and what that default was measured on.  The fields, by stage:

- wall hypotheses searched after the best one: ``max_alternatives``,
  ``alternatives_last``, ``min_alternative_confidence``, ``max_best_confidence``,
  ``min_alternative_offset_m``, ``min_unbound_hypothesis_score``,
  ``max_alternative_along_m``;
- sensing on a bound wall's line: ``topdown_rescue``, ``line_sensing``;
- the checks after every fit: ``min_joint_evidence``, ``max_continuing_edges``,
  ``occluder_inner_seen``, ``occluder_reach``, ``plate_check``, ``wall_mounted``, ``report_covariance``;
- the unbound candidates' own-wall vote (fallback ``own-wall``):
  ``reject_behind_wall``, ``keep_unconfirmed``, ``min_seen_unconfirmed_score``,
  ``unconfirmed_inner_seen``, ``min_sockets_for_own_wall``, ``parallel_yaw_deg``,
  ``min_parallel_score``, ``min_parallel_offset_m``, ``max_relaxed_view_deg``,
  ``mirror_below_confidence``, ``mirror_view_deg``;
- what an outlet no wall holds must still show (:mod:`._unbound_rules`):
  ``min_unbound_score``, ``min_confident_own_wall``, ``front_of_better_m``, ``behind_weaker_m``, ``min_turn_deg``,
  ``max_corner_deg``;
- the wall reported: ``drop_contradicted_wall``, ``report_unheld_wall``;
- the floor out of view (a raised camera): ``wall_lines``, ``max_rejected_votes``,
  ``max_unsupported_view_deg``, ``min_unsupported_leverage``,
  ``min_unsupported_score``, ``square_on_yaw_sigma_deg``;
- re-ranging a wall by the plate's outline: ``scale_sigma_px``, ``rerange_sigmas``,
  ``rerange_keep_confidence``, ``max_rerange_view_deg``.

Where a field says "None: never", None switches that step off.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass

from ._line_sensing import LineSensingParams
from ._plate_check import PlateCheckParams
from ._wall_lines import WallLineParams
from ..constraints import WallMounted
from ..errors import require_number

__all__ = ["HierarchyParams"]


@dataclass(frozen=True)
class HierarchyParams:
    """Parameters of the hierarchical (wall-first) search; see the module docstring."""

    #: wall hypotheses besides the best searched when the target is not on it (0: on
    #: the quick protocol set the second hypothesis put a taped cover on the room's
    #: far wall, one false positive, and found nothing the best missed)
    max_alternatives: int | None = 0
    #: when neither the best wall nor the unbound search's votes hold the target,
    #: the wall detector's other hypotheses searched, at most this many (2), each
    #: of confidence at least min_alternative_confidence (0.2)
    #: (:meth:`_on_alternatives`).  0: never
    alternatives_last: int | None = 2
    min_alternative_confidence: float | None = 0.2
    #: ... only when the best wall is not clearly best (its confidence below 0.8:
    #: on 48 held-out room images a hypothesis 5 cm behind a true wall of
    #: confidence 0.94 held a false outlet), and not one parallel to it (within 1
    #: degree) and within 3 cm (the same wall; a true wall 6 cm from a best one of
    #: confidence 0.73 held the outlet on 48 other held-out images)
    max_best_confidence: float | None = 0.8
    min_alternative_offset_m: float | None = 0.03
    #: where the wall detector bound no wall because none of its hypotheses was
    #: confident enough (``WallParams.min_confidence``,
    #: ``min_confidence_boundary_only``), they are all searched last the same way, the
    #: best first; a target found on one needs at least this score (0.6).  Measured on
    #: the merged tree: fits on such hypotheses scored 0.35-0.48 where they were false
    #: (a line on the wall above its foot, 23-35 cm behind it; held-out rooms seed 48)
    #: and 0.64-1.0 where they were the cover (rooms 96, held-out rooms seeds 51 and
    #: 52, switch 48).  None: no bar
    min_unbound_hypothesis_score: float | None = 0.6
    #: a target found on one of those hypotheses (either kind; in the search of
    #: the hypotheses left after ``max_alternatives``,
    #: ``Detector._on_alternatives``) seen so edge on that
    #: the hypothesis' distance sigma (2 cm) times tan(view angle) -- how far along
    #: the wall that error moves it -- exceeds this is rejected: at 85 degrees a
    #: hypothesis 3-4 cm off the true wall put the true cover 0.35-0.73 m along it.
    #: Off (None) by default: measured at 0.1 m on the held-out rooms seeds 23, 52,
    #: 137, 211 it removed 2 false outlets (seeds 23, 137) and lost 2 true ones 6
    #: and 10 cm off (seeds 52, 137; the cover on a wrong hypothesis), and on a
    #: fresh set (seed 4241) changed nothing; a hypothesis turned 23-85 degrees to
    #: the true wall sees its false plate near square on and is not this rule's.
    #: None: no bar
    max_alternative_along_m: float | None = None
    #: on a bound wall, when the bottom-up features give nothing, measure the image
    #: where the line's back-projections predict edges (top-down primed sensing,
    #: DESIGN.md 10) and sense again on what was measured
    topdown_rescue: bool = True
    #: a detection on a bound wall needs its score times the wall's confidence at
    #: least this (0.1): the hierarchy's joint evidence.  On 96 room images and the
    #: 600 protocol images 0.1 rejected 5 false outlets (weak fits on weak walls, a
    #: box's face or the floor in front of the wall) and 1 true one.
    min_joint_evidence: float | None = 0.1
    #: with fallback "own-wall", reject a candidate standing behind the wall found
    #: when its own wall is not found
    reject_behind_wall: bool = True
    #: with fallback "own-wall" and a wall found in the frame, keep a candidate that
    #: is not on it, whose own wall is not found and that is not behind it (False:
    #: in cluttered rooms such candidates are mostly furniture; on 96 room images,
    #: measured before the top-down line sensor: FP 29% of images kept, 9% rejected)
    keep_unconfirmed: bool = False
    #: ... except a candidate scoring at least this (0.8) with at least
    #: :attr:`unconfirmed_inner_seen` of its key inner features (the sockets) seen
    #: near its fit (all of them when fewer are measurable; :meth:`_plate_seen`);
    #: the checks for a candidate with no wall in the frame (the floor past its
    #: foot) still apply.  None: never
    min_seen_unconfirmed_score: float | None = 0.8
    #: ... (1: one socket of two; :class:`PlateCheckParams` ``min_seen`` is 1 too,
    #: so any candidate check_plates passed where the sockets are measurable)
    unconfirmed_inner_seen: int | None = 1
    #: a candidate of the unbound search whose own wall is found under it but the
    #: line search there does not find it again is kept when all its key inner
    #: features, at least this many (2: both sockets), are seen near its fit
    #: (:meth:`_all_sockets_seen`).  Measured on 324 room images (seeds 3, 22,
    #: 23, 44, 45): 17 such candidates, 9 within 6 cm of the cover (7 with both
    #: sockets seen), 8 elsewhere (1 with both).  None: always rejected.
    min_sockets_for_own_wall: int | None = 2
    #: with a wall in the frame the candidate is not on, its own wall is also
    #: sought at the frame wall's yaw (the candidate turned to it) when the
    #: candidate's yaw differs from it by more than 3 and less than 40 degrees
    #: (:meth:`_parallel_wall`); both walls are searched and the plate's best score
    #: votes between them.  None: never
    parallel_yaw_deg: tuple[float, float] | None = (3.0, 40.0)
    #: ... where the candidate's own wall (at its own yaw) holds nothing, the frame
    #: wall's yaw alone must give a score at least this (0.5: a weak fit 19 cm before
    #: a true wall of confidence 0.95 on 48 held-out room images scored 0.21)
    min_parallel_score: float | None = 0.5
    #: ... and a wall found there within this (0.03 m) of the frame wall and parallel
    #: to it (within 1 degree) is the frame wall again, not searched (the value of
    #: :attr:`min_alternative_offset_m`, its own parameter)
    min_parallel_offset_m: float | None = 0.03
    #: a plate found on the first wall, seen obliquely (20-70 degrees from its
    #: normal) on a wall of confidence below 0.5, is searched again on the wall
    #: its normal mirrored about the line of sight primes (:meth:`_mirrored`).
    #: None: never
    mirror_below_confidence: float | None = 0.5
    mirror_view_deg: tuple[float, float] | None = (20.0, 70.0)
    #: an outlet of the search's final result that no wall holds (the unbound
    #: space's, kept by the own-wall vote with no wall under it) needs at least this
    #: score (:mod:`._unbound_rules`).  None: no bar
    min_unbound_score: float | None = 0.3
    #: ... so also one the own-wall vote placed on the wall its own plane primed,
    #: unless that wall's confidence is at least this (0.8: its foot found with the
    #: baseboard, evidence the candidate did not put there; held-out rooms seed 137:
    #: a cover of score 0.20 on its own wall of confidence 1.0, false fits of
    #: 0.23-0.25 on own walls of 0.46-0.5, an unrefined boundary and horizontal
    #: lines).  None: own walls never
    min_confident_own_wall: float | None = 0.8
    #: ... and, of two turned at least min_turn_deg (30 degrees) to each other, the
    #: weaker is rejected where one stands more than front_of_better_m (0.25 m) in
    #: front of the other's wall and either the other is more than behind_weaker_m
    #: (0.1 m) behind its plane (its wall would hide that plate) or, the weaker
    #: being the one in front, their walls would meet at a corner more than
    #: max_corner_deg (20 degrees) off square (a
    #: chair leg's sliver 0.33 m in front of a cover, turned 140 degrees to it).
    #: None in any of the four: never
    front_of_better_m: float | None = 0.25
    behind_weaker_m: float | None = 0.1
    min_turn_deg: float | None = 30.0
    max_corner_deg: float | None = 20.0
    #: the frame's wall is not reported (the result's ``wall`` None,
    #: ``counts["unheld_wall"]`` says why) when the target was found off it, in the
    #: unbound space: the plate's own evidence is against a wall that held nothing
    #: (issue 16 item 2: a wall no object lies on is not made the default)
    drop_contradicted_wall: bool = True
    #: ... and, False, neither when nothing was found at all (True: a wall the wall
    #: stage bound and no target contradicts is reported)
    report_unheld_wall: bool = True
    #: a candidate seen at more than this angle from its normal (70 degrees) primes
    #: the wall detector with its tests on (``WallParams.near_relaxed`` False): edge
    #: on, its plane is poorly determined (96 room images: relaxed votes at 85
    #: degrees found no outlet and added two false ones; at 0 and 45 degrees they
    #: found six outlets more)
    max_relaxed_view_deg: float | None = 70.0
    #: a detection with more outline edges than this (1) continuing past its
    #: corners is a longer structure's -- a table leg and its shadow, a casing, a
    #: box (features.edge_extensions, extensions half an edge long supported on 80%).
    #: Measured on 96 room, 600 protocol and 84 wall-variant images: 10 of 24 false
    #: detections and 4 of 633 true ones have two or more.  None: no check.
    max_continuing_edges: int | None = 1
    #: ... unless at least this many of the model's key inner features (1: one
    #: socket of two; all of them when fewer are measurable) are seen near the fit
    #: (:func:`._plate_check.inner_features_seen`): a chair's slat or rail in front
    #: of a cover continues its edges (issue 16, item 5).  With
    #: :class:`PlateCheckParams` ``min_seen`` 1 this exempts every fit check_plates
    #: then passes where the sockets are measurable: the outline rule in effect
    #: applies only where they are not (edge on, beyond ``edge_on_deg``; a model
    #: without inner features; none measurable).  0 / None: the outline alone
    #: decides.
    occluder_inner_seen: int | None = 1
    #: ... and on a bound wall, where they are not seen near the fit, looked for
    #: along the wall within this share of the plate's width either way (0.5; the
    #: fit moved to where they show, then checked as any fit,
    #: :func:`._plate_check.sockets_along_wall`): the longer structure's edge stands
    #: in for the plate's own and pulls the fit (a cover at a chair's cast-shadow
    #: boundary fitted 3.8 cm off).  None / 0: not looked for.
    occluder_reach: float | None = 0.5
    #: after every fit, the model's inner features measured near it (the sockets,
    #: edge on their dark slits; :func:`._plate_check.check_plates`): a data-jack
    #: or blank plate, a box face or a leg is not a cover.  None: no check.
    plate_check: PlateCheckParams | None = field(default_factory=PlateCheckParams)
    #: after every fit, the wall the plate implies checked against the frame
    #: (:class:`bpcsp.constraints.WallMounted`: not behind the wall seen, not in
    #: the air over floor texture).  None: no check.
    wall_mounted: WallMounted | None = field(default_factory=WallMounted)
    #: on a bound wall, the main sensor: every back-projection of the line measured
    #: top-down and the pose refined along the line from the measured offsets
    #: (:func:`._line_sensing.sense_line_top_down`); None senses bottom-up first
    #: (min_support 0.6, the params' default 0.65: in rooms a chair leg or a
    #: table's shadow across a cover on the true wall left 3 of 4 edges measured
    #: and 0.63-0.64 of the outline; 96 room images TP 52.1 -> 54.2, FP unchanged,
    #: 600 protocol and 84 wall-variant images unchanged; 0.55 gained nothing more)
    line_sensing: LineSensingParams | None = field(
        default_factory=lambda: LineSensingParams(min_support=0.6))
    #: each detection's pose covariance in its record (6x6, translation then roll,
    #: pitch, yaw; :func:`bpcsp.engine.detection_covariance`)
    report_covariance: bool = True
    #: with fallback "own-wall", a candidate whose wall's foot is out of view (a
    #: camera raised to a switch) takes its wall's yaw from the frame's horizontal
    #: wall lines (the ceiling line); None: never
    wall_lines: WallLineParams | None = field(default_factory=WallLineParams)
    #: when nothing passed and the foot is out of view, this many rejected fits
    #: (best score first) each put a wall from lines through themselves to search on
    #: (a faint switch at 45 degrees: its only fit a sliver on one side, rejected)
    max_rejected_votes: int | None = 2
    #: a candidate kept with no wall (no foot in view, none from wall lines it is
    #: found on) and seen more than this (70 degrees) from its normal is rejected: edge on, the
    #: outline's scale hardly constrains its range, and the held height does not
    #: either when the camera is near the target's height (a raised camera's
    #: switch: 1 m of range per 5 cm of height at 2 m).  What it was on the switch
    #: family's raised views (48 held-out images, seed 31): three 85-degree fits
    #: 1.1-1.7 m off in range and a sliver beside a plate seen square on.
    max_unsupported_view_deg: float | None = 70.0
    #: ... only where the held height fixes the range poorly: range / |camera height
    #: - target height| above this (5; an outlet at 12 in seen from 0.5 m up at 2 m:
    #: 10, a close-up whose foot leaves the frame, at 0.5 m: 2.5; a raised camera's
    #: switch: 15-25)
    min_unsupported_leverage: float | None = 5.0
    #: ... and one whose score is below this (0.3; the plate's own evidence is all
    #: there is: a true switch seen with the floor out of view scored 0.49 or more on
    #: 96 raised views, a fit on a shadow 0.16)
    min_unsupported_score: float | None = 0.3
    #: a fit rejected as edge on with no wall in view puts a wall square on to the
    #: camera through itself, searched like a wall from lines; its yaw uncertainty
    #: (15 degrees: the yaw of a 2.75 in plate seen square on from 2 m, from its
    #: outline alone) goes in the record.  None: never
    square_on_yaw_sigma_deg: float | None = 15.0
    #: a plate found on a guessed wall (from lines, square on) moves the wall to
    #: where its outline's scale puts it, weighted against the guess: the scale's
    #: sigma is this many pixels of the plate's image height (1.0)
    scale_sigma_px: float | None = 1.0
    #: a plate found on a wall from the frame (or its own-wall vote) whose outline,
    #: refined with its distance from the wall free, puts it more than this many
    #: sigmas (3; the wall's distance sigma and the outline scale's combined) off
    #: the wall moves the wall there and is searched again on the moved line
    #: (:meth:`_rerange_bound`).  2: a table's or box's edge bound 30-56 cm behind
    #: or in front of the true wall held a fit on another plate (a data jack, a
    #: shadow) whose outline was 2-3 sigma off it; at 2 it is re-ranged and the
    #: vote finds the cover on the true wall (held-out rooms seeds 22 and 23: one
    #: false outlet each fewer, one cover each more; protocol 600, quick 60 and the
    #: rooms 96 unchanged against 3).  None: never
    rerange_sigmas: float | None = 2.0
    #: ... but a wall from the frame at least this confident (0.9) is not moved when
    #: the wall detector, primed where the outline puts the plate, finds no wall
    #: there: on walls 84 a white cover on a dark wall bound with confidence 0.99
    #: was moved 8 cm by its outline and the cover put 8 cm off (the table's and
    #: box's fronts above were bound with 0.35-0.65).  None: always moved
    rerange_keep_confidence: float | None = 0.9
    #: ... not for a plate seen more than this (70 degrees) from its normal: edge
    #: on, the outline's scale says little of its range (the value of
    #: :attr:`max_relaxed_view_deg`, its own parameter)
    max_rerange_view_deg: float | None = 70.0


    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None or isinstance(v, bool) or is_dataclass(v):
                continue                        # a switch, or a stage's own params
            if isinstance(v, tuple):
                for i, x in enumerate(v):
                    require_number(x, f"{f.name}[{i}]", allow_zero=True)
            else:
                require_number(v, f.name, allow_zero=True)
