"""Image features: grayscale, oriented edges (image features and bp_features), their
similarity and matching."""

from ._edges import (EdgeParams, OrientedEdges, edges_from_projection, extract_oriented_edges,
                     gradient_magnitude, refine_segments)
from ._gray import to_gray

__all__ = ["OrientedEdges", "EdgeParams", "extract_oriented_edges", "edges_from_projection",
           "gradient_magnitude", "refine_segments", "to_gray"]
