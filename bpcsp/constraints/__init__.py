"""Constraints on target poses: the ontology, the scene graph, pose spaces and sampling.

Relations from ``ontology/*.yaml`` become constraint objects with vectorised residuals;
the :class:`SceneGraph` holds instances and bound poses; :class:`PoseSpace` derives a
target's free components and their convex domain (cvxpy), samples it at an image-space
density and post-validates poses (``check``).
"""

from ._checks import (CheckResult, Constraint, ConstraintSet, FacesCamera, HeightAbove,
                      RangeLimit, Upright, thesis_outlet_constraints)
from ._ontology import EntityKind, Ontology, Relation, load_ontology
from ._pose_space import InView, OnPlane, PoseSpace, build_pose_space, visibility_halfspaces
from ._scene_graph import SceneGraph
from ._wall_mounted import WallMounted

__all__ = ["Constraint", "Upright", "HeightAbove", "RangeLimit", "FacesCamera", "OnPlane",
           "InView", "ConstraintSet", "CheckResult", "thesis_outlet_constraints", "Ontology",
           "EntityKind", "Relation", "load_ontology", "SceneGraph", "PoseSpace", "build_pose_space",
           "visibility_halfspaces", "WallMounted"]
