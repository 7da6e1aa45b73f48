"""What sense() returns: a :class:`Detection` per found object, a :class:`SenseResult`
per call."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..features import OrientedEdges
from ..geometry import Pose
from ..io import detection_record, rejected_record

__all__ = ["Detection", "SenseResult"]


@dataclass(eq=False)
class Detection:
    """One found object.

    Attributes
    ----------
    entity : str
    pose_base : Pose
        Model frame in base_link.
    pose_cam : Pose
        Model frame in camera_optical_frame.
    score : float
        Wave-2 strength at the final pose (thesis 4.3.5), 0..1.
    strength : float
        Wave-2 strength of the winning fit.
    corners_px : (P, 2) ndarray
        Model points projected at the final pose.
    fitted_px : (P, 2) ndarray
        The winning fit's outline (scaled and translated back-projection).
    support : ndarray of int
        Image features supporting the detection.
    backprojection : int
        Index of the back-projection the fit came from.
    refine_rms_px : float
        RMS point-to-line residual of the refinement at its optimum, pixels (NaN when
        not refined): the image noise scale of the pose's covariance (streams).
    valid : bool
    reason : str
        Why it was rejected ('' when valid).
    pose_checked : Pose or None
        The pose the final constraint check judged (z from a z-free refinement where
        z is held in the output).
    edges_seen : int
        Model edges covered by image edges at the final pose.
    outline_px : (Q, 2) ndarray or None
        The outline the camera sees at the final pose (the model's bevel silhouette and
        outline band, :func:`bpcsp.engine.visible_outline`), its edges' ends in order;
        None when it is ``corners_px``.
    covariance : (6, 6) ndarray or None
        The pose's covariance in base_link, translation then roll, pitch, yaw
        (:func:`bpcsp.engine.detection_covariance`); None when not computed.
    backprojection_px : (P, 2) ndarray or None
        That back-projection's image points (the hierarchical search primes several
        spaces -- the wall's line, alternatives, the unbound space -- so ``backprojection``
        alone does not say which set it indexes); None when the fit had none.
    """

    entity: str
    pose_base: Pose
    pose_cam: Pose
    score: float
    strength: float
    corners_px: np.ndarray
    fitted_px: np.ndarray
    support: np.ndarray
    backprojection: int
    refine_rms_px: float = float("nan")
    valid: bool = True
    reason: str = ""
    pose_checked: Pose | None = None
    edges_seen: int = 0
    outline_px: np.ndarray | None = None
    covariance: np.ndarray | None = None
    backprojection_px: np.ndarray | None = None

    @property
    def n_features(self) -> int:
        return int(len(self.support))

    def to_dict(self, *, parent: str | None = None) -> dict:
        """The detection record (:mod:`bpcsp.io`, DESIGN.md section 6); ``parent``
        names the wall it was found on."""
        return detection_record(self.entity, self.pose_base, score=self.score,
                                corners_px=self.corners_px, n_features=self.n_features,
                                parent=parent, covariance=self.covariance)


@dataclass(eq=False)
class SenseResult:
    """Detections of one sense() call and the record of every step."""

    detections: list
    rejected: list
    counts: dict
    times_ms: dict
    image_features: OrientedEdges
    refinements: list = field(default_factory=list)
    #: the wall the detections were searched on (hierarchical search), None if unbound
    wall: object = None
    #: the entity id of that wall in the scene graph (a detection's ``parent``)
    parent: str | None = None

    def __iter__(self):
        return iter(self.detections)

    def __len__(self):
        return len(self.detections)

    def reject(self, verdicts) -> None:
        """Move detections to the rejected ones: ``verdicts`` maps each detection to
        reject to its reason; the ``accepted`` / ``rejected`` counts follow."""
        for d, reason in verdicts.items():
            d.valid, d.reason = False, reason
            self.rejected.append(d)
        self.detections = [d for d in self.detections if d not in verdicts]
        self.counts["accepted"] = len(self.detections)
        self.counts["rejected"] = len(self.rejected)

    def record(self) -> dict:
        """Every step's counts and times, the rejected candidates (records with their
        reason) and the refinements."""
        return {"counts": dict(self.counts), "times_ms": {k: round(v, 3) for k, v in
                                                          self.times_ms.items()},
                "rejected": [rejected_record(r) for r in self.rejected],
                "refinements": self.refinements}
