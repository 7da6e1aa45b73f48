"""What the wall detector returns: a :class:`WallHypothesis` per candidate it ranked and
the :class:`WallResult` of :func:`bpcsp.detectors.wall.detect_wall` (the best, refined)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry import Pose
from ..io import wall_record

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
