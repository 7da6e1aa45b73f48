"""The back-projective priming engine: prime() and sense() (thesis chapter 4)."""

from ._manifold import (params_from_poses, poses_from_params, project_params, refine_on_edges,
                        solve_upright)
from ._prime import BackProjections, prime, thesis_pose_samples
from ._sense import Detection, NoValidator, SenseParams, SenseResult, sense

__all__ = ["prime", "sense", "BackProjections", "SenseParams", "SenseResult", "Detection",
           "NoValidator", "thesis_pose_samples", "solve_upright", "refine_on_edges",
           "params_from_poses", "poses_from_params", "project_params"]
