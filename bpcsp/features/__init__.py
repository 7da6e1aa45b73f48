"""Image features: grayscale, the gradient sampler, oriented edges (image features and
bp_features), their similarity and matching; top-down primed edge sensing and
inner-feature verification."""

from ._edges import (EdgeParams, OrientedEdges, edges_from_projection, extract_oriented_edges,
                     gradient_magnitude, refine_segments, segment_coverage)
from ._extent import edge_extensions
from ._gray import to_gray
from ._inner import InnerParams, InnerResult, feature_boundaries, verify_inner_features
from ._order import median, order_statistics
from ._sampling import sample_image
from ._sensing import (FrameGradient, SensingParams, SensingResult, polarity_towards,
                       segments_from_projection, sense_edges, silhouette_segments)

__all__ = ["OrientedEdges", "EdgeParams", "extract_oriented_edges", "edges_from_projection",
           "gradient_magnitude", "refine_segments", "segment_coverage", "to_gray", "sample_image",
           "FrameGradient", "SensingParams", "SensingResult", "sense_edges", "polarity_towards",
           "segments_from_projection", "silhouette_segments",
           "InnerParams", "InnerResult", "verify_inner_features", "feature_boundaries",
           "edge_extensions", "median", "order_statistics"]
