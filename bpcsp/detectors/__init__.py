"""Detectors: the priming Detector (one target, one camera pose), the wall detector,
and the bottom-up baseline (thesis 5.6)."""

from ._hierarchy import HierarchyParams
from ._line_sensing import LINE_STAGES
from ._wall_order import OrderParams
from ._wall_pyramid import default_params as default_wall_params
from .baseline import BaselineParams, detect_baseline
from .priming import BATCH_METHODS, FALLBACKS, METHODS, Detector, Target, get_target
from .wall import WallHypothesis, WallParams, WallResult, detect_wall, detect_walls, floor_past

__all__ = ["Detector", "Target", "get_target", "METHODS", "BATCH_METHODS", "FALLBACKS",
           "HierarchyParams", "detect_wall", "detect_walls", "floor_past", "WallParams",
           "WallResult", "WallHypothesis", "detect_baseline", "BaselineParams", "LINE_STAGES",
           "OrderParams", "default_wall_params"]
