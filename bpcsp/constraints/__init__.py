"""Constraints on target poses: residual objects, the post-validator, pose spaces."""

from ._checks import (CheckResult, Constraint, ConstraintSet, FacesCamera, HeightAbove,
                      RangeLimit, Upright, thesis_outlet_constraints)

__all__ = ["Constraint", "Upright", "HeightAbove", "RangeLimit", "FacesCamera",
           "ConstraintSet", "CheckResult", "thesis_outlet_constraints"]
